#include "envs/contact/planar_dynamics_world.h"

#include <BulletDynamics/Dynamics/btRigidBody.h>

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

void PlanarDynamicsWorld::predictUnconstraintMotion(btScalar dt) {
  for (int i = 0; i < m_nonStaticRigidBodies.size(); ++i) {
    btRigidBody& body = *m_nonStaticRigidBodies[i];
    if (body.isStaticOrKinematicObject()) continue;
    body.applyDamping(dt);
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

}  // namespace smarl::envs::contact
