#include "envs/contact/planar_dynamics_world.h"

#include <cstring>

#include <BulletCollision/BroadphaseCollision/btBroadphaseInterface.h>
#include <BulletCollision/CollisionDispatch/btSimulationIslandManager.h>
#include <BulletCollision/CollisionShapes/btBoxShape.h>
#include <BulletCollision/CollisionShapes/btSphereShape.h>
#include <BulletDynamics/ConstraintSolver/btConstraintSolver.h>
#include <BulletDynamics/Dynamics/btRigidBody.h>
#include <LinearMath/btAabbUtil2.h>

#include "envs/contact/compound_pair_algorithm.h"
#include "envs/contact/shape_aabb.h"

namespace smarl::envs::contact {

namespace {
bool is_identity(const btMatrix3x3& m) {
  return m[0][0] == 1 && m[1][1] == 1 && m[2][2] == 1 && m[0][1] == 0 && m[0][2] == 0 &&
         m[1][0] == 0 && m[1][2] == 0 && m[2][0] == 0 && m[2][1] == 0;
}

// Bullet's predictIntegratedTransform, with the non-turning case written out: for angular velocity
// 0 its exponential map gives the unit quaternion, the identity basis times the identity stays the
// identity, and the origin is the same origin + linvel * dt.
void integrate(btRigidBody& body, btScalar dt, btTransform& out) {
  const btTransform& now = body.getWorldTransform();
  const btVector3& w = body.getAngularVelocity();
  if (w.x() == 0 && w.y() == 0 && w.z() == 0 && is_identity(now.getBasis())) {
    out.setOrigin(now.getOrigin() + body.getLinearVelocity() * dt);
    out.setBasis(btMatrix3x3::getIdentity());
  } else {
    body.predictIntegratedTransform(dt, out);
  }
}

bool same_rows(const btMatrix3x3& a, const btMatrix3x3& b) {
  for (int r = 0; r < 3; ++r) {
    if (std::memcmp(&a[r][0], &b[r][0], 3 * sizeof(btScalar)) != 0) return false;
  }
  return true;
}

// Bullet's proceedToTransform (setCenterOfMassTransform) for a dynamic body. Its last step,
// updateInertiaTensor, writes R diag(1/I) R^T: for a new basis R that is bit for bit the identity
// (integrate's non-turning case) that is diag(1/I) with +0 off the diagonal, exactly, so it is
// skipped when the body already holds those bits (perf: updateInertiaTensor was 1.3% of a
// ReverseTransport substep). The members are written through references, as Bullet's own code
// does (the setters would also bump the object's update revision, which Bullet never reads).
void proceed(btRigidBody& body, const btTransform& next) {
  const btVector3& inverse_inertia = body.getInvInertiaDiagLocal();
  const btMatrix3x3 diagonal(inverse_inertia.x(), 0, 0, 0, inverse_inertia.y(), 0, 0, 0,
                             inverse_inertia.z());
  if (!same_rows(next.getBasis(), btMatrix3x3::getIdentity()) ||
      !same_rows(body.getInvInertiaTensorWorld(), diagonal)) {
    body.proceedToTransform(next);
    return;
  }
  body.getInterpolationWorldTransform() = next;
  const_cast<btVector3&>(body.getInterpolationLinearVelocity()) = body.getLinearVelocity();
  const_cast<btVector3&>(body.getInterpolationAngularVelocity()) = body.getAngularVelocity();
  body.getWorldTransform() = next;
}

}  // namespace

// A body with a CCD motion threshold may need Bullet's sweeps.
bool PlanarDynamicsWorld::any_swept() const {
  if (!getDispatchInfo().m_useContinuous) return false;
  for (int i = 0; i < m_nonStaticRigidBodies.size(); ++i) {
    if (m_nonStaticRigidBodies[i]->getCcdSquareMotionThreshold() != 0) return true;
  }
  return false;
}

PlanarDynamicsWorld::PlanarDynamicsWorld(btDispatcher* dispatcher,
                                         btBroadphaseInterface* broadphase,
                                         btConstraintSolver* solver,
                                         btCollisionConfiguration* configuration)
    : btDiscreteDynamicsWorld(dispatcher, broadphase, solver, configuration) {}

void PlanarDynamicsWorld::apply_damping(int i, btRigidBody& body, btScalar dt) {
  if (static_cast<int>(damping_.size()) <= i) damping_.resize(i + 1);
  DampingFactors& f = damping_[i];
  const btScalar linear = body.getLinearDamping(), angular = body.getAngularDamping();
  if (f.linear_damping != linear || f.angular_damping != angular || f.dt != dt) {
    f = {linear, angular, dt, btPow(btScalar(1) - linear, dt), btPow(btScalar(1) - angular, dt)};
  }
  body.setLinearVelocity(body.getLinearVelocity() * f.linear);
  body.setAngularVelocity(body.getAngularVelocity() * f.angular);
}

void PlanarDynamicsWorld::predictUnconstraintMotion(btScalar dt) {
  for (int i = 0; i < m_nonStaticRigidBodies.size(); ++i) {
    btRigidBody& body = *m_nonStaticRigidBodies[i];
    if (body.isStaticOrKinematicObject()) continue;
    apply_damping(i, body, dt);
    integrate(body, dt, body.getInterpolationWorldTransform());
  }
}

void PlanarDynamicsWorld::createPredictiveContacts(btScalar dt) {
  if (any_swept()) {
    btDiscreteDynamicsWorld::createPredictiveContacts(dt);
    return;
  }
  releasePredictiveContacts();
  for (int i = 0; i < m_nonStaticRigidBodies.size(); ++i)
    m_nonStaticRigidBodies[i]->setHitFraction(1);
}

void PlanarDynamicsWorld::integrateTransforms(btScalar dt) {
  // Without sweeps there are no predictive manifolds, so Bullet's speculative restitution (off by
  // default) has nothing to act on either.
  if (any_swept()) {
    btDiscreteDynamicsWorld::integrateTransforms(dt);  // with CCD motion clamping
    return;
  }
  btTransform predicted;
  for (int i = 0; i < m_nonStaticRigidBodies.size(); ++i) {
    btRigidBody& body = *m_nonStaticRigidBodies[i];
    body.setHitFraction(1);
    if (!body.isActive() || body.isStaticOrKinematicObject()) continue;
    integrate(body, dt, predicted);
    proceed(body, predicted);
  }
}

// Bullet's updateAabbs (btCollisionWorld::updateAabbs and updateSingleAabb) with the AABBs of
// spheres and boxes formed inline (shape_aabb.h); other shapes and the overflow report take
// Bullet's own updateSingleAabb. Perf: updateSingleAabb and the shapes' getAabb were ~4% of a
// ReverseTransport substep.
void PlanarDynamicsWorld::updateAabbs() {
  const btVector3 threshold(gContactBreakingThreshold, gContactBreakingThreshold,
                            gContactBreakingThreshold);
  const bool continuous = getDispatchInfo().m_useContinuous;
  for (int i = 0; i < m_collisionObjects.size(); ++i) {
    btCollisionObject* object = m_collisionObjects[i];
    if (!m_forceUpdateAllAabbs && !object->isActive()) continue;
    const btCollisionShape& shape = *object->getCollisionShape();
    btVector3 min, max;
    if (!shape_aabb(shape, object->getWorldTransform(), min, max)) {
      updateSingleAabb(object);
      continue;
    }
    min -= threshold;
    max += threshold;
    if (continuous && object->getInternalType() == btCollisionObject::CO_RIGID_BODY &&
        !object->isStaticOrKinematicObject()) {
      btVector3 min2(0, 0, 0), max2(0, 0, 0);  // always written: the same shape as above
      shape_aabb(shape, object->getInterpolationWorldTransform(), min2, max2);
      min2 -= threshold;
      max2 += threshold;
      min.setMin(min2);
      max.setMax(max2);
    }
    if (!object->isStaticObject() && !((max - min).length2() < btScalar(1e12))) {
      updateSingleAabb(object);  // Bullet's overflow report
      continue;
    }
    m_broadphasePairCache->setAabb(object->getBroadphaseHandle(), min, max, m_dispatcher1);
  }
}

bool PlanarDynamicsWorld::islands_change_nothing() const {
  if (m_islandManager->getSplitIslands() || m_constraints.size() != 0 ||
      m_predictiveManifolds.size() != 0) {
    return false;
  }
  for (int i = 0; i < m_nonStaticRigidBodies.size(); ++i) {
    const btRigidBody& body = *m_nonStaticRigidBodies[i];
    if (body.isKinematicObject() || body.getActivationState() != DISABLE_DEACTIVATION) return false;
  }
  return true;
}

// Bullet's pass numbers the moving bodies for the union-find, resets every object's companion id
// (the solver resets those of the bodies it is given, here every object) and hit fraction (1 for
// every body: createPredictiveContacts above, and never changed without sweeps).
void PlanarDynamicsWorld::calculateSimulationIslands() {
  if (!islands_change_nothing()) btDiscreteDynamicsWorld::calculateSimulationIslands();
}

// Bullet's pass, with the compounds' child frames shared by their pairs while it runs.
void PlanarDynamicsWorld::performDiscreteCollisionDetection() {
  const CompoundPairAlgorithm::CollisionPass pass;
  btDiscreteDynamicsWorld::performDiscreteCollisionDetection();
}

// What btDiscreteDynamicsWorld::solveConstraints does with unsplit islands and no joints: one
// solveGroup of every collision object and every manifold in the dispatcher's order. (Bullet
// then solves its empty batch once more, which touches no body.)
void PlanarDynamicsWorld::solveConstraints(btContactSolverInfo& info) {
  if (!islands_change_nothing()) {
    btDiscreteDynamicsWorld::solveConstraints(info);
    return;
  }
  btDispatcher* dispatcher = getDispatcher();
  const int num_objects = getNumCollisionObjects();
  const int num_manifolds = dispatcher->getNumManifolds();
  m_constraintSolver->prepareSolve(num_objects, num_manifolds);
  if (num_objects > 0) {
    m_constraintSolver->solveGroup(&m_collisionObjects[0], num_objects,
                                   dispatcher->getInternalManifoldPointer(), num_manifolds, nullptr,
                                   0, info, m_debugDrawer, dispatcher);
  }
  m_constraintSolver->allSolved(info, m_debugDrawer);
}

}  // namespace smarl::envs::contact
