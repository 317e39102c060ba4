#include "envs/contact/planar_dynamics_world.h"

#include <BulletCollision/CollisionDispatch/btSimulationIslandManager.h>
#include <BulletDynamics/ConstraintSolver/btConstraintSolver.h>
#include <BulletDynamics/Dynamics/btRigidBody.h>

#include "envs/contact/compound_pair_algorithm.h"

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
    body.proceedToTransform(predicted);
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
