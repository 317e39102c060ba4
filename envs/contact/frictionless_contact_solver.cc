#include "envs/contact/frictionless_contact_solver.h"

#include <algorithm>

#include <BulletCollision/NarrowPhaseCollision/btPersistentManifold.h>
#include <BulletDynamics/Dynamics/btRigidBody.h>

namespace smarl::envs::contact {

namespace {
// The friction row is a no-op only when its limits are 0 and nothing else depends on it: no
// friction of any kind on the pair, one friction direction, friction after the normal rows rather
// than interleaved with them, and no random row order (the shuffle of the friction rows draws from
// the generator that also orders the normal rows).
bool frictionless(const btPersistentManifold& manifold, const btContactSolverInfo& info) {
  if (info.m_solverMode &
      (SOLVER_USE_2_FRICTION_DIRECTIONS | SOLVER_INTERLEAVE_CONTACT_AND_FRICTION_CONSTRAINTS |
       SOLVER_RANDMIZE_ORDER)) {
    return false;
  }
  for (int j = 0; j < manifold.getNumContacts(); ++j) {
    const btManifoldPoint& cp = manifold.getContactPoint(j);
    // The combined values Bullet's rows would use (a contact callback may have changed them).
    if (cp.m_combinedFriction != 0 || cp.m_combinedRollingFriction != 0 ||
        cp.m_combinedSpinningFriction != 0 ||
        (cp.m_contactPointFlags & BT_CONTACT_FLAG_LATERAL_FRICTION_INITIALIZED)) {
      return false;
    }
  }
  return true;
}
}  // namespace

void FrictionlessContactSolver::convertContacts(btPersistentManifold** manifolds, int num_manifolds,
                                                const btContactSolverInfo& info) {
  for (int i = 0; i < num_manifolds; ++i) {
    if (frictionless(*manifolds[i], info)) {
      convert_normal_rows(*manifolds[i], info);
    } else {
      convertContact(manifolds[i], info);
    }
  }
}

void FrictionlessContactSolver::convert_normal_rows(btPersistentManifold& manifold,
                                                    const btContactSolverInfo& info) {
  auto* object_a = const_cast<btCollisionObject*>(manifold.getBody0());
  auto* object_b = const_cast<btCollisionObject*>(manifold.getBody1());
  const int id_a = getOrInitSolverBody(*object_a, info.m_timeStep);
  const int id_b = getOrInitSolverBody(*object_b, info.m_timeStep);
  const btSolverBody& body_a = m_tmpSolverBodyPool[id_a];
  const btSolverBody& body_b = m_tmpSolverBodyPool[id_b];
  // Two static bodies get no response (as in Bullet's convertContact).
  if (body_a.m_invMass.fuzzyZero() && body_b.m_invMass.fuzzyZero()) return;
  const btScalar inv_time_step = btScalar(1) / info.m_timeStep;  // as setupContactConstraint's
  for (int j = 0; j < manifold.getNumContacts(); ++j) {
    btManifoldPoint& cp = manifold.getContactPoint(j);
    if (cp.getDistance() > manifold.getContactProcessingThreshold()) continue;
    btSolverConstraint& row = m_tmpSolverContactConstraintPool.expandNonInitializing();
    row.m_solverBodyIdA = id_a;
    row.m_solverBodyIdB = id_b;
    row.m_originalContactPoint = &cp;
    const btVector3 rel_pos_a =
        cp.getPositionWorldOnA() - object_a->getWorldTransform().getOrigin();
    const btVector3 rel_pos_b =
        cp.getPositionWorldOnB() - object_b->getWorldTransform().getOrigin();
    setup_normal_row(row, id_a, id_b, cp, info, inv_time_step, rel_pos_a, rel_pos_b);
    row.m_frictionIndex = -1;  // no friction row: solveGroupCacheFriendlyFinish below knows
    ++normal_only_contacts_;
  }
}

// btSequentialImpulseConstraintSolver::setupContactConstraint, statement for statement (its
// contact CFM / ERP and stiffness-damping branches included), so the row and the warm-start
// impulses are the same bits; only 1 / dt comes from the caller. perf: setupContactConstraint was
// ~9% of a ReverseTransport substep, much of it waiting on its two divides.
void FrictionlessContactSolver::setup_normal_row(btSolverConstraint& row, int id_a, int id_b,
                                                 btManifoldPoint& cp,
                                                 const btContactSolverInfo& info,
                                                 btScalar inv_time_step, const btVector3& rel_pos1,
                                                 const btVector3& rel_pos2) {
  btSolverBody* body_a = &m_tmpSolverBodyPool[id_a];
  btSolverBody* body_b = &m_tmpSolverBodyPool[id_b];
  btRigidBody* rb0 = body_a->m_originalBody;
  btRigidBody* rb1 = body_b->m_originalBody;
  const btScalar relaxation = info.m_sor;
  btScalar cfm = info.m_globalCfm;
  btScalar erp = info.m_erp2;
  if ((cp.m_contactPointFlags & BT_CONTACT_FLAG_HAS_CONTACT_CFM) ||
      (cp.m_contactPointFlags & BT_CONTACT_FLAG_HAS_CONTACT_ERP)) {
    if (cp.m_contactPointFlags & BT_CONTACT_FLAG_HAS_CONTACT_CFM) cfm = cp.m_contactCFM;
    if (cp.m_contactPointFlags & BT_CONTACT_FLAG_HAS_CONTACT_ERP) erp = cp.m_contactERP;
  } else if (cp.m_contactPointFlags & BT_CONTACT_FLAG_CONTACT_STIFFNESS_DAMPING) {
    btScalar denom =
        info.m_timeStep * cp.m_combinedContactStiffness1 + cp.m_combinedContactDamping1;
    if (denom < SIMD_EPSILON) denom = SIMD_EPSILON;
    cfm = btScalar(1) / denom;
    erp = (info.m_timeStep * cp.m_combinedContactStiffness1) / denom;
  }
  cfm *= inv_time_step;

  const btVector3 torque_axis0 = rel_pos1.cross(cp.m_normalWorldOnB);
  row.m_angularComponentA =
      rb0 ? rb0->getInvInertiaTensorWorld() * torque_axis0 * rb0->getAngularFactor()
          : btVector3(0, 0, 0);
  const btVector3 torque_axis1 = rel_pos2.cross(cp.m_normalWorldOnB);
  row.m_angularComponentB =
      rb1 ? rb1->getInvInertiaTensorWorld() * -torque_axis1 * rb1->getAngularFactor()
          : btVector3(0, 0, 0);
  {
    btVector3 vec;
    btScalar denom0 = 0.f;
    btScalar denom1 = 0.f;
    if (rb0) {
      vec = (row.m_angularComponentA).cross(rel_pos1);
      denom0 = rb0->getInvMass() + cp.m_normalWorldOnB.dot(vec);
    }
    if (rb1) {
      vec = (-row.m_angularComponentB).cross(rel_pos2);
      denom1 = rb1->getInvMass() + cp.m_normalWorldOnB.dot(vec);
    }
    row.m_jacDiagABInv = relaxation / (denom0 + denom1 + cfm);
  }
  if (rb0) {
    row.m_contactNormal1 = cp.m_normalWorldOnB;
    row.m_relpos1CrossNormal = torque_axis0;
  } else {
    row.m_contactNormal1.setZero();
    row.m_relpos1CrossNormal.setZero();
  }
  if (rb1) {
    row.m_contactNormal2 = -cp.m_normalWorldOnB;
    row.m_relpos2CrossNormal = -torque_axis1;
  } else {
    row.m_contactNormal2.setZero();
    row.m_relpos2CrossNormal.setZero();
  }

  btScalar restitution = 0.f;
  const btScalar penetration = cp.getDistance() + info.m_linearSlop;
  {
    const btVector3 vel1 = rb0 ? rb0->getVelocityInLocalPoint(rel_pos1) : btVector3(0, 0, 0);
    const btVector3 vel2 = rb1 ? rb1->getVelocityInLocalPoint(rel_pos2) : btVector3(0, 0, 0);
    const btVector3 vel = vel1 - vel2;
    const btScalar rel_vel = cp.m_normalWorldOnB.dot(vel);
    row.m_friction = cp.m_combinedFriction;
    restitution =
        restitutionCurve(rel_vel, cp.m_combinedRestitution, info.m_restitutionVelocityThreshold);
    if (restitution <= btScalar(0.)) restitution = 0.f;
  }

  if (info.m_solverMode & SOLVER_USE_WARMSTARTING) {
    row.m_appliedImpulse = cp.m_appliedImpulse * info.m_warmstartingFactor;
    if (rb0) {
      body_a->internalApplyImpulse(row.m_contactNormal1 * body_a->internalGetInvMass(),
                                   row.m_angularComponentA, row.m_appliedImpulse);
    }
    if (rb1) {
      body_b->internalApplyImpulse(-row.m_contactNormal2 * body_b->internalGetInvMass(),
                                   -row.m_angularComponentB, -(btScalar)row.m_appliedImpulse);
    }
  } else {
    row.m_appliedImpulse = 0.f;
  }
  row.m_appliedPushImpulse = 0.f;
  {
    const btVector3 external_force_a =
        body_a->m_originalBody ? body_a->m_externalForceImpulse : btVector3(0, 0, 0);
    const btVector3 external_torque_a =
        body_a->m_originalBody ? body_a->m_externalTorqueImpulse : btVector3(0, 0, 0);
    const btVector3 external_force_b =
        body_b->m_originalBody ? body_b->m_externalForceImpulse : btVector3(0, 0, 0);
    const btVector3 external_torque_b =
        body_b->m_originalBody ? body_b->m_externalTorqueImpulse : btVector3(0, 0, 0);
    const btScalar vel1_dot_n =
        row.m_contactNormal1.dot(body_a->m_linearVelocity + external_force_a) +
        row.m_relpos1CrossNormal.dot(body_a->m_angularVelocity + external_torque_a);
    const btScalar vel2_dot_n =
        row.m_contactNormal2.dot(body_b->m_linearVelocity + external_force_b) +
        row.m_relpos2CrossNormal.dot(body_b->m_angularVelocity + external_torque_b);
    const btScalar rel_vel = vel1_dot_n + vel2_dot_n;
    btScalar positional_error = 0.f;
    btScalar velocity_error = restitution - rel_vel;
    if (penetration > 0) {
      positional_error = 0;
      velocity_error -= penetration * inv_time_step;
    } else {
      positional_error = -penetration * erp * inv_time_step;
    }
    const btScalar penetration_impulse = positional_error * row.m_jacDiagABInv;
    const btScalar velocity_impulse = velocity_error * row.m_jacDiagABInv;
    if (!info.m_splitImpulse || (penetration > info.m_splitImpulsePenetrationThreshold)) {
      row.m_rhs = penetration_impulse + velocity_impulse;
      row.m_rhsPenetration = 0.f;
    } else {
      row.m_rhs = velocity_impulse;
      row.m_rhsPenetration = penetration_impulse;
    }
    row.m_cfm = cfm * row.m_jacDiagABInv;
    row.m_lowerLimit = 0;
    row.m_upperLimit = 1e10f;
  }
}

// Bullet's finish, except that a contact without a friction row writes a lateral impulse of +0
// (its no-op row would have written +0 or -0; nothing reads it but Bullet's friction-anchor test,
// which squares it). The point's lateral friction directions stay as they were (never read for a
// frictionless pair).
btScalar FrictionlessContactSolver::solveGroupCacheFriendlyFinish(btCollisionObject** bodies,
                                                                  int num_bodies,
                                                                  const btContactSolverInfo& info) {
  (void)bodies;
  (void)num_bodies;
  if (info.m_solverMode & SOLVER_USE_WARMSTARTING) {
    for (int j = 0; j < m_tmpSolverContactConstraintPool.size(); ++j) {
      const btSolverConstraint& row = m_tmpSolverContactConstraintPool[j];
      auto* cp = static_cast<btManifoldPoint*>(row.m_originalContactPoint);
      cp->m_appliedImpulse = row.m_appliedImpulse;
      cp->m_appliedImpulseLateral1 =
          row.m_frictionIndex < 0
              ? btScalar(0)
              : m_tmpSolverContactFrictionConstraintPool[row.m_frictionIndex].m_appliedImpulse;
      if (info.m_solverMode & SOLVER_USE_2_FRICTION_DIRECTIONS) {  // never normal-only rows
        cp->m_appliedImpulseLateral2 =
            m_tmpSolverContactFrictionConstraintPool[row.m_frictionIndex + 1].m_appliedImpulse;
      }
    }
  }
  writeBackJoints(0, m_tmpSolverNonContactConstraintPool.size(), info);
  writeBackBodies(0, m_tmpSolverBodyPool.size(), info);
  m_tmpSolverContactConstraintPool.resizeNoInitialize(0);
  m_tmpSolverNonContactConstraintPool.resizeNoInitialize(0);
  m_tmpSolverContactFrictionConstraintPool.resizeNoInitialize(0);
  m_tmpSolverContactRollingFrictionConstraintPool.resizeNoInitialize(0);
  m_tmpSolverBodyPool.resizeNoInitialize(0);
  return 0;
}

bool FrictionlessContactSolver::contact_rows_only(int num_constraints,
                                                  const btContactSolverInfo& info) {
  return num_constraints == 0 && m_tmpSolverNonContactConstraintPool.size() == 0 &&
         m_tmpSolverContactFrictionConstraintPool.size() == 0 &&
         m_tmpSolverContactRollingFrictionConstraintPool.size() == 0 &&
         !(info.m_solverMode &
           (SOLVER_RANDMIZE_ORDER | SOLVER_INTERLEAVE_CONTACT_AND_FRICTION_CONSTRAINTS)) &&
         m_maxOverrideNumSolverIterations <= info.m_numIterations &&
         m_resolveSingleConstraintRowLowerLimit == getScalarConstraintRowSolverLowerLimit();
}

namespace {
// Bullet's scalar row solver for a contact row (gResolveSingleConstraintRowLowerLimit_scalar_
// reference in btSequentialImpulseConstraintSolver.cpp): the same expressions in the same order.
// Returns the row's residual.
inline btScalar solve_contact_row(btSolverBody& a, btSolverBody& b, const btSolverConstraint& c) {
  btScalar delta = c.m_rhs - btScalar(c.m_appliedImpulse) * c.m_cfm;
  const btScalar delta_vel_a = c.m_contactNormal1.dot(a.internalGetDeltaLinearVelocity()) +
                               c.m_relpos1CrossNormal.dot(a.internalGetDeltaAngularVelocity());
  const btScalar delta_vel_b = c.m_contactNormal2.dot(b.internalGetDeltaLinearVelocity()) +
                               c.m_relpos2CrossNormal.dot(b.internalGetDeltaAngularVelocity());
  delta -= delta_vel_a * c.m_jacDiagABInv;
  delta -= delta_vel_b * c.m_jacDiagABInv;
  const btScalar applied = c.m_appliedImpulse;
  const btScalar sum = applied + delta;
  // A branch, as Bullet's: well predicted here, where a select put the clamp on every row's
  // critical path (a bitwise select measured 0.93x).
  if (sum < c.m_lowerLimit) {
    delta = c.m_lowerLimit - applied;
    c.m_appliedImpulse = c.m_lowerLimit;
  } else {
    c.m_appliedImpulse = sum;
  }
  a.internalApplyImpulse(c.m_contactNormal1 * a.internalGetInvMass(), c.m_angularComponentA, delta);
  b.internalApplyImpulse(c.m_contactNormal2 * b.internalGetInvMass(), c.m_angularComponentB, delta);
  return delta * (1. / c.m_jacDiagABInv);  // in double, as Bullet's
}
}  // namespace

btScalar FrictionlessContactSolver::sweep_contact_rows() {
  btScalar residual = 0;
  btSolverBody* bodies = &m_tmpSolverBodyPool[0];
  for (int j = 0; j < m_tmpSolverContactConstraintPool.size(); ++j) {
    const btSolverConstraint& row = m_tmpSolverContactConstraintPool[j];  // order j: not shuffled
    const btScalar r =
        solve_contact_row(bodies[row.m_solverBodyIdA], bodies[row.m_solverBodyIdB], row);
    residual = btMax(residual, r * r);
  }
  return residual;
}

// Bullet's iterations (btSequentialImpulseConstraintSolver::solveGroupCacheFriendlyIterations),
// with sweep_contact_rows for solveSingleIteration where it applies, and counted.
btScalar FrictionlessContactSolver::solveGroupCacheFriendlyIterations(
    btCollisionObject** bodies, int num_bodies, btPersistentManifold** manifolds, int num_manifolds,
    btTypedConstraint** constraints, int num_constraints, const btContactSolverInfo& info,
    btIDebugDraw* debug_drawer) {
  if (!contact_rows_only(num_constraints, info) || m_tmpSolverContactConstraintPool.size() == 0) {
    const btScalar result = btSequentialImpulseConstraintSolver::solveGroupCacheFriendlyIterations(
        bodies, num_bodies, manifolds, num_manifolds, constraints, num_constraints, info,
        debug_drawer);
    sweeps_ += m_analyticsData.m_numIterationsUsed;  // written by Bullet's loop as it stops
    return result;
  }
  ++own_sweep_solves_;
  solveGroupCacheFriendlySplitImpulseIterations(bodies, num_bodies, manifolds, num_manifolds,
                                                constraints, num_constraints, info, debug_drawer);
  const int max_iterations = std::max(m_maxOverrideNumSolverIterations, info.m_numIterations);
  for (int iteration = 0; iteration < max_iterations; ++iteration) {
    m_leastSquaresResidual = sweep_contact_rows();
    if (m_leastSquaresResidual <= info.m_leastSquaresResidualThreshold ||
        iteration >= max_iterations - 1) {
      m_analyticsData.m_numSolverCalls++;
      m_analyticsData.m_numIterationsUsed = iteration + 1;
      m_analyticsData.m_islandId = num_bodies > 0 ? bodies[0]->getCompanionId() : -2;
      m_analyticsData.m_numBodies = num_bodies;
      m_analyticsData.m_numContactManifolds = num_manifolds;
      m_analyticsData.m_remainingLeastSquaresResidual = m_leastSquaresResidual;
      break;
    }
  }
  sweeps_ += m_analyticsData.m_numIterationsUsed;
  return 0;
}

}  // namespace smarl::envs::contact
