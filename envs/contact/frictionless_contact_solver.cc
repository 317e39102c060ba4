#include "envs/contact/frictionless_contact_solver.h"

#include <BulletCollision/NarrowPhaseCollision/btPersistentManifold.h>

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
    btScalar relaxation;
    setupContactConstraint(row, id_a, id_b, cp, info, relaxation, rel_pos_a, rel_pos_b);
    row.m_frictionIndex = -1;  // no friction row: solveGroupCacheFriendlyFinish below knows
    ++normal_only_contacts_;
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

btScalar FrictionlessContactSolver::solveGroupCacheFriendlyIterations(
    btCollisionObject** bodies, int num_bodies, btPersistentManifold** manifolds, int num_manifolds,
    btTypedConstraint** constraints, int num_constraints, const btContactSolverInfo& info,
    btIDebugDraw* debug_drawer) {
  const btScalar result = btSequentialImpulseConstraintSolver::solveGroupCacheFriendlyIterations(
      bodies, num_bodies, manifolds, num_manifolds, constraints, num_constraints, info,
      debug_drawer);
  sweeps_ += m_analyticsData.m_numIterationsUsed;  // written by Bullet's loop as it stops
  return result;
}

}  // namespace smarl::envs::contact
