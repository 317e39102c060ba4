// Bullet's sequential-impulse solver without the friction rows of frictionless contacts.
//
// Bullet adds a friction row for every contact point, whatever the friction coefficient, and solves
// it in every iteration. With a combined friction (and rolling and spinning friction) of 0 the
// row's impulse limits are [-0, 0], so its impulse stays 0 and it never changes a velocity: the row
// costs its setup and its iterations and does nothing. Every body of the contact envs has friction
// 0 (spec §15), so half of the solver's rows were such no-ops (perf: friction setup ~8% of a
// Transport substep). This solver writes only the normal row of a contact whose pair has no
// friction of any kind and lets Bullet convert every other contact as before, so the bodies move
// the same bit for bit (tests/envs/planar_world_test.cc: without friction, with friction, and
// with both kinds of pair in one solve).
//
// Its sweeps over the rows: when a solve has contact rows only (no joints, no friction rows, no
// random order) and Bullet's scalar row solver is the active one (every build without Bullet's
// SSE paths, such as Linux's), each sweep runs as a plain loop over the rows with that row
// solver's arithmetic written inline, instead of an indirect call per row; the same operations in
// the same order, so the same impulses bit for bit (perf: the row calls were
// ~10% of a ReverseTransport substep). Otherwise Bullet's own sweeps.
#pragma once

#include <cstdint>

#include <BulletDynamics/ConstraintSolver/btSequentialImpulseConstraintSolver.h>

namespace smarl::envs::contact {

class FrictionlessContactSolver : public btSequentialImpulseConstraintSolver {
 public:
  // Contacts converted with their normal row only since construction (a counter for tests).
  int64_t normal_only_contacts() const { return normal_only_contacts_; }
  // Sweeps over the rows (Bullet's solver iterations) in every solve since construction.
  int64_t sweeps() const { return sweeps_; }
  // Solves since construction whose sweeps ran as this class's own loop (sweep_contact_rows).
  int64_t own_sweep_solves() const { return own_sweep_solves_; }

 protected:
  void convertContacts(btPersistentManifold** manifolds, int num_manifolds,
                       const btContactSolverInfo& info) override;
  btScalar solveGroupCacheFriendlyFinish(btCollisionObject** bodies, int num_bodies,
                                         const btContactSolverInfo& info) override;
  // Bullet's iterations, counted.
  btScalar solveGroupCacheFriendlyIterations(btCollisionObject** bodies, int num_bodies,
                                             btPersistentManifold** manifolds, int num_manifolds,
                                             btTypedConstraint** constraints, int num_constraints,
                                             const btContactSolverInfo& info,
                                             btIDebugDraw* debug_drawer) override;

 private:
  // The normal rows of one manifold, as Bullet's convertContact writes them.
  void convert_normal_rows(btPersistentManifold& manifold, const btContactSolverInfo& info);
  // Bullet's setupContactConstraint for such a row, the same expressions in the same order, with
  // 1 / dt formed once per manifold by the caller (inv_time_step) instead of once per row.
  void setup_normal_row(btSolverConstraint& row, int id_a, int id_b, btManifoldPoint& cp,
                        const btContactSolverInfo& info, btScalar inv_time_step,
                        const btVector3& rel_pos1, const btVector3& rel_pos2);
  // Whether this solve's sweeps can take sweep_contact_rows (see the header comment).
  bool contact_rows_only(int num_constraints, const btContactSolverInfo& info);
  // One sweep over the contact rows, as Bullet's solveSingleIteration makes it for such a solve:
  // the largest squared residual.
  btScalar sweep_contact_rows();

  int64_t normal_only_contacts_ = 0;
  int64_t sweeps_ = 0;
  int64_t own_sweep_solves_ = 0;
};

}  // namespace smarl::envs::contact
