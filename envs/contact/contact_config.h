// Configuration of the contact env family (Transport, ReverseTransport, Wheel). The reference
// (spec/envs.md §8-10) uses VMAS's soft-penalty contact law; we simulate real rigid-body contact in
// Bullet, so the physical constants below are ours. Their defaults translate the reference's:
//   damping   VMAS multiplies v by (1 - drag) once per 0.1 s; Bullet's continuous damping d scales
//             v by (1 - d)^dt, so 1 - d = (1 - drag)^10: drag 0.25 -> 0.944, the bar's 0.015 ->
//             0.140;
//   step      one env step is frame_skip x 0.1 s of physics (0.4 s Transport/ReverseTransport, 0.3
//   s
//             Wheel), cut into `substeps` fixed Bullet steps (0.02 s each by default);
//   friction  0 and restitution 0, as the reference (which has neither).
#pragma once

#include "core/config.h"

namespace smarl::envs::contact {

// Shared by the three envs.
struct ContactPhysics {
  double agent_mass = 1.0;
  double agent_damping = 0.944;  // linear, continuous (Bullet's btRigidBody damping)
  double friction = 0.0;         // every body
  double restitution = 0.0;      // every body
  // Rigid contact keeps touching bodies at (nearly) zero gap, where the reference's soft contact
  // let them overlap; two bodies closer than this gap count as colliding in the costs.
  double collision_gap = 0.005;
  // The contact solver's stopping (PlanarWorld's SolverStopping): at most Bullet's 10 projected
  // Gauss-Seidel sweeps a substep, and none after a sweep that changed no contact's velocity by
  // more than 1e-5 m/s (squared, 1e-10; Bullet's default 0 stops only after a sweep that changed
  // nothing). Why this threshold, and what it saves: docs/envs.md#contact-envs.
  int solver_iterations = 10;
  double solver_residual_threshold = 1e-10;

  template <class V>
  void visit(V& v) {
    v("agent_mass", agent_mass, core::Range<double>{1e-3, 1e3});
    v("agent_damping", agent_damping, core::Range<double>{0.0, 1.0});
    v("friction", friction, core::Range<double>{0.0, 10.0});
    v("restitution", restitution, core::Range<double>{0.0, 1.0});
    v("collision_gap", collision_gap, core::Range<double>{0.0, 0.1});
    v("solver_iterations", solver_iterations, core::Range<int>{1, 1000});
    v("solver_residual_threshold", solver_residual_threshold, core::Range<double>{0.0, 1.0});
  }
};

// Agents inside a hollow 0.6 x 0.6 box push it to a goal; the box centre must avoid 3 discs
// (spec §9).
struct ReverseTransportConfig {
  int num_agents = 3;
  double box_mass = 10.0;
  double box_damping = 0.944;
  double wall_thickness = 0.02;  // the box's walls, outside its 0.6 x 0.6 interior
  double step_time = 0.4;        // physical seconds per env step (4 x 0.1 s)
  int substeps = 20;             // Bullet steps per env step
  int max_steps = 128;
  ContactPhysics physics;

  template <class V>
  void visit(V& v) {
    v("num_agents", num_agents, core::Range<int>{2, 8});  // the 0.24 start box holds ~13
    v("box_mass", box_mass, core::Range<double>{1e-3, 1e4});
    v("box_damping", box_damping, core::Range<double>{0.0, 1.0});
    v("wall_thickness", wall_thickness, core::Range<double>{0.005, 0.2});
    v("step_time", step_time, core::Range<double>{1e-3, 10.0});
    v("substeps", substeps, core::Range<int>{1, 1000});
    v("max_steps", max_steps, core::Range<int>{1, 1000000});
    v("physics", physics);
  }
};

// Agents outside a solid box push it to a goal; agents and the box must avoid disc obstacles and
// agents each other (the paper's MuJoCo Transport, which the public reference lacks; our design).
struct TransportConfig {
  int num_agents = 3;
  int num_obstacles = 3;
  double box_size = 0.3;  // side of the square box
  double box_mass = 5.0;
  double box_damping = 0.944;          // linear
  double box_angular_damping = 0.944;  // the box turns when pushed off-centre
  double obstacle_radius = 0.1;
  double step_time = 0.4;
  int substeps = 20;
  int max_steps = 128;
  ContactPhysics physics;

  template <class V>
  void visit(V& v) {
    v("num_agents", num_agents, core::Range<int>{1, 12});
    v("num_obstacles", num_obstacles, core::Range<int>{0, 8});
    v("box_size", box_size, core::Range<double>{0.05, 0.6});
    v("box_mass", box_mass, core::Range<double>{1e-3, 1e4});
    v("box_damping", box_damping, core::Range<double>{0.0, 1.0});
    v("box_angular_damping", box_angular_damping, core::Range<double>{0.0, 1.0});
    v("obstacle_radius", obstacle_radius, core::Range<double>{0.01, 0.3});
    v("step_time", step_time, core::Range<double>{1e-3, 10.0});
    v("substeps", substeps, core::Range<int>{1, 1000});
    v("max_steps", max_steps, core::Range<int>{1, 1000000});
    v("physics", physics);
  }
};

// Agents push a bar hinged at the origin to a goal angle; its positive half must avoid a sector
// (spec §10; the reference asserts 3 agents).
struct WheelConfig {
  int num_agents = 3;
  double bar_mass = 15.0;  // inertia m l^2 / 12 = 5 about the hinge
  double bar_damping = 0.140;
  double bar_width = 0.05;
  double max_angular_speed = 0.6;  // |omega| clamp after every Bullet step
  double step_time = 0.3;          // 3 x 0.1 s
  int substeps = 15;
  int max_steps = 128;
  ContactPhysics physics;

  template <class V>
  void visit(V& v) {
    v("num_agents", num_agents, core::Range<int>{3, 3});
    v("bar_mass", bar_mass, core::Range<double>{1e-3, 1e4});
    v("bar_damping", bar_damping, core::Range<double>{0.0, 1.0});
    v("bar_width", bar_width, core::Range<double>{0.01, 0.2});
    v("max_angular_speed", max_angular_speed, core::Range<double>{1e-3, 100.0});
    v("step_time", step_time, core::Range<double>{1e-3, 10.0});
    v("substeps", substeps, core::Range<int>{1, 1000});
    v("max_steps", max_steps, core::Range<int>{1, 1000000});
    v("physics", physics);
  }
};

}  // namespace smarl::envs::contact
