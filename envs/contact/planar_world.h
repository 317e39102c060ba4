// A planar rigid-body world on Bullet: a btDiscreteDynamicsWorld with no gravity whose bodies move
// in the z = 0 plane (linear factor (1, 1, 0); angular factor (0, 0, 1) or 0), stepped with a fixed
// step stepSimulation(dt, 0). One world belongs to one env instance and is reused across episodes.
//
// Settings: simulation islands are not split and static bodies' AABBs are computed when they are
// added or set, not at every step (see the constructor in planar_world.cc).
//
// Determinism: restart() removes every body, resets the broadphase (its tree, proxy ids and pair
// cache) and the constraint solver, and re-adds the bodies in creation order, so contact manifolds,
// warm-start impulses and pair orders never leak from one episode into the next: a restarted world
// steps bitwise like a newly built one. Bodies never deactivate.
//
// Memory: all of a world's Bullet objects lie in its own WorldArena (world_arena.h), ~50 kB, and
// a world can prefetch another while it steps (set_prefetched_while_stepping).
#pragma once

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include <Eigen/Core>

namespace smarl::envs::contact {

class WorldArena;  // world_arena.h

enum class Motion {
  kStatic,       // never moves (arena walls)
  kTranslating,  // moves in the plane, never turns
  kFree,         // moves in the plane and turns about z
  kPinned,       // turns about z around its fixed centre: a hinge to the world
};

struct BodyMaterial {
  float mass = 1.0f;  // ignored for kStatic
  float linear_damping = 0.0f;
  float angular_damping = 0.0f;
  float friction = 0.0f;
  float restitution = 0.0f;
  float inertia = 0.0f;  // about z; 0 means Bullet's value for the shape
};

struct BodyState {
  Eigen::Vector2f position = Eigen::Vector2f::Zero();
  float angle = 0.0f;  // about z, radians
  Eigen::Vector2f velocity = Eigen::Vector2f::Zero();
  float angular_velocity = 0.0f;
};

// How a PlanarWorld steps. kPlanar: PlanarDynamicsWorld and FrictionlessContactSolver, which
// skip the work a planar frictionless world without CCD never needs; kStock: Bullet's own
// btDiscreteDynamicsWorld and btSequentialImpulseConstraintSolver with the world settings kPlanar
// uses (simulation islands not split, static AABBs not recomputed at every step). The two step the
// same trajectory bit for bit (tests/envs/planar_world_test.cc); kStock is there for that test and
// bench bullet. kBulletDefaults: Bullet's own classes with Bullet's default settings, which solve
// the same contacts in another order (islands sorted, pairs in another order): a trajectory that
// differs from kPlanar's at the solver's tolerance (the test bounds it), for that comparison only.
enum class BulletPipeline { kPlanar, kStock, kBulletDefaults };

// When the contact solver stops in a step (Bullet's btContactSolverInfo): after `iterations`
// sweeps over the contact rows, or after the first sweep in which no row's velocity changed by
// more than sqrt(residual_threshold) m/s (Bullet's m_leastSquaresResidualThreshold, compared with
// the sweep's largest squared change). The defaults are Bullet's: 10 sweeps, and 0, which stops
// early only after a sweep that changed nothing.
struct SolverStopping {
  int iterations = 10;
  float residual_threshold = 0.0f;
};

class PlanarWorld {
 public:
  explicit PlanarWorld(BulletPipeline pipeline = BulletPipeline::kPlanar);
  ~PlanarWorld();
  PlanarWorld(const PlanarWorld&) = delete;
  PlanarWorld& operator=(const PlanarWorld&) = delete;

  // Adders return the body's index (0, 1, ... in creation order). Shapes extend +-0.1 along z.
  int add_disc(float radius, Motion motion, const BodyMaterial& material);
  int add_box(const Eigen::Vector2f& half_extents, Motion motion, const BodyMaterial& material);
  // A square frame of 4 walls around an interior of inner_half x inner_half (half sizes).
  int add_hollow_box(const Eigen::Vector2f& inner_half, float thickness, Motion motion,
                     const BodyMaterial& material);
  // The 4 static walls of the arena [-half, half]^2, `thickness` thick, outside it.
  void add_arena_walls(float half, float thickness);

  int num_bodies() const;
  // Contact points solved with their normal row only (no friction row) since construction: every
  // contact of a frictionless pair with kPlanar, 0 with kStock.
  int64_t normal_only_contact_rows() const;
  // Projected Gauss-Seidel sweeps the contact solver made over the contact rows since
  // construction, all steps together (the split-impulse pass's sweeps not counted): with kPlanar,
  // 0 with kStock. PlanarDynamicsWorld solves once a step; a step that falls back to Bullet's
  // island passes (planar_dynamics_world.h) also counts the one sweep of Bullet's empty batch.
  int64_t solver_sweeps() const;
  // Solves since construction whose sweeps ran as FrictionlessContactSolver's own loop over the
  // contact rows (kPlanar, a solve with contact rows only; 0 with kStock).
  int64_t own_sweep_solves() const;

  // Applies from the next step on; kBulletDefaults keeps Bullet's defaults and refuses others.
  void set_solver_stopping(const SolverStopping& stopping);

  // Restores a fresh world (see the header comment); every body keeps its last set state.
  void restart();
  void set_state(int body, const BodyState& state);
  BodyState state(int body) const;

  // A force at the body's centre for the next step() only.
  void apply_force(int body, const Eigen::Vector2f& force);
  // After every step, |omega| of `body` is clamped to max_speed.
  void set_max_angular_speed(int body, float max_speed);
  // One fixed Bullet step: stepSimulation(dt, 0).
  void step(float dt);
  // One env step: `substeps` fixed steps of duration / substeps, each with force
  // force_scale · (u[2i], u[2i+1]) on bodies[i] (u: [bodies.size() × 2] actions).
  void step_with_forces(const std::vector<int>& bodies, const float* u, float force_scale,
                        float duration, int substeps);

  // The contact force on body a from body b during the last step (sum of the solver's normal
  // impulses over dt).
  Eigen::Vector2f contact_force(int a, int b) const;

  // Bytes of the world's arena handed out so far.
  std::size_t memory_bytes() const;
  // Issues cache prefetches for part `part` of `parts` of the world's arena. Not to be called while
  // another thread steps this world or prefetches it (WorldArena::prefetch keeps a cache).
  void prefetch(int part, int parts) const;
  // While this world steps (step_with_forces), it prefetches `next`, a part before each substep,
  // so that `next`'s first step reads its objects from the cache: a batch that steps more worlds
  // than the caches hold names the world it steps next (nullptr: none). No effect on results.
  void set_prefetched_while_stepping(const PlanarWorld* next) { next_ = next; }

 private:
  struct Impl;
  std::unique_ptr<WorldArena> arena_;  // before impl_: outlives every Bullet object in it
  std::unique_ptr<Impl> impl_;
  const PlanarWorld* next_ = nullptr;
};

}  // namespace smarl::envs::contact
