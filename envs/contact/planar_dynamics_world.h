// btDiscreteDynamicsWorld without the work a planar world with no continuous collision detection
// never needs, stepping the same trajectory:
// - createPredictiveContacts: Bullet predicts every body's transform a second time per step to look
//   for fast bodies to sweep; with no CCD motion threshold on any body (none is set here) nothing
//   is swept, so only the predictive manifolds' release and the hit fractions remain.
// - A body that does not turn (angular velocity 0, basis the identity: every agent disc and every
//   translating box) integrates as origin + v·dt with the identity basis, which is what Bullet's
//   exponential-map integrator returns for it, without its quaternion round trip (perf: the
//   integrator was ~10% of a Transport substep, called three times per body per substep).
// A turning body takes Bullet's own integrator; once any body has a CCD motion threshold, every
// body takes Bullet's own predictive and integration passes. Kept as in Bullet: the update
// of every static AABB at every step (setForceUpdateAllAabbs(true)); it moves the static proxies
// into the broadphase's dynamic tree each step, and without it the pairs come in another order,
// the solver visits the contacts in another order and the trajectory changes in its last bits
// (1.3e-4 after 83 ReverseTransport steps).
#pragma once

#include <BulletDynamics/Dynamics/btDiscreteDynamicsWorld.h>

namespace smarl::envs::contact {

class PlanarDynamicsWorld : public btDiscreteDynamicsWorld {
 public:
  PlanarDynamicsWorld(btDispatcher* dispatcher, btBroadphaseInterface* broadphase,
                      btConstraintSolver* solver, btCollisionConfiguration* configuration);

 protected:
  void predictUnconstraintMotion(btScalar dt) override;
  void createPredictiveContacts(btScalar dt) override;
  void integrateTransforms(btScalar dt) override;

 private:
  bool any_swept() const;
};

}  // namespace smarl::envs::contact
