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
// body takes Bullet's own predictive and integration passes.
// - Simulation islands, when the world does not split them (setSplitIslands(false), which
//   PlanarWorld sets): Bullet then hands every body and every manifold, in the dispatcher's order,
//   to one solveGroup call, and the union-find and sleeping bookkeeping before it changes nothing
//   while no body can sleep (every moving body DISABLE_DEACTIVATION), none is kinematic and there
//   are no joints; those passes were ~7% of a Transport substep (perf). Otherwise Bullet's own.
// - Damping: Bullet's applyDamping raises (1 - damping) to the power dt for every body at every
//   substep (powf and applyDamping ~2.6% of a Transport substep); the factors are kept per body
//   while its damping and dt stay the same. Bodies must have Bullet's additional damping off
//   (btRigidBody keeps that flag hidden; PlanarWorld never turns it on).
// - Moving bodies keep the inertia tensor they hold while their basis stays the identity (Bullet
//   recomputes it at every substep), and spheres' and boxes' AABBs are formed without Bullet's
//   virtual calls: the same values, bit for bit (the .cc says why), for Bullet's own sphere and
//   box classes (shape_aabb.h).
// - Each collision-detection pass runs as a CompoundPairAlgorithm::CollisionPass, so a compound's
//   pairs share its children's frames (compound_pair_algorithm.h).
#pragma once

#include <vector>

#include <BulletDynamics/Dynamics/btDiscreteDynamicsWorld.h>

#include "envs/contact/world_arena.h"

namespace smarl::envs::contact {

class PlanarDynamicsWorld : public btDiscreteDynamicsWorld {
 public:
  PlanarDynamicsWorld(btDispatcher* dispatcher, btBroadphaseInterface* broadphase,
                      btConstraintSolver* solver, btCollisionConfiguration* configuration);
  void solveConstraints(btContactSolverInfo& info) override;  // public in Bullet's world too
  void performDiscreteCollisionDetection() override;
  void updateAabbs() override;

 protected:
  void predictUnconstraintMotion(btScalar dt) override;
  void createPredictiveContacts(btScalar dt) override;
  void integrateTransforms(btScalar dt) override;
  void calculateSimulationIslands() override;

 private:
  bool any_swept() const;
  // One solve of everything, without islands, steps the same as Bullet's island passes.
  bool islands_change_nothing() const;
  // Bullet's applyDamping with the powers kept: body is m_nonStaticRigidBodies[i].
  void apply_damping(int i, btRigidBody& body, btScalar dt);

  struct DampingFactors {
    btScalar linear_damping = -1, angular_damping = -1, dt = -1;  // the key
    btScalar linear = 1, angular = 1;                             // the powers
  };
  std::vector<DampingFactors, ArenaAllocator<DampingFactors>>
      damping_;  // per m_nonStaticRigidBodies entry
};

}  // namespace smarl::envs::contact
