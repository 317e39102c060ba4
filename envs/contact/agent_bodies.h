// The agents of every contact task: discs that translate without turning, with the mass, damping,
// friction and restitution of ContactPhysics; and its solver settings for the task's world.
#pragma once

#include <vector>

#include <Eigen/Core>

#include "envs/contact/contact_config.h"
#include "envs/contact/planar_world.h"

namespace smarl::envs::contact {

inline BodyMaterial agent_material(const ContactPhysics& physics) {
  BodyMaterial m;
  m.mass = static_cast<float>(physics.agent_mass);
  m.linear_damping = static_cast<float>(physics.agent_damping);
  m.friction = static_cast<float>(physics.friction);
  m.restitution = static_cast<float>(physics.restitution);
  return m;
}

inline SolverStopping solver_stopping(const ContactPhysics& physics) {
  return {physics.solver_iterations, static_cast<float>(physics.solver_residual_threshold)};
}

// Adds `count` agent discs of `radius` to `world`; returns their body indices, agent 0 first.
inline std::vector<int> add_agent_discs(PlanarWorld& world, const ContactPhysics& physics,
                                        int count, float radius) {
  std::vector<int> bodies;
  const BodyMaterial material = agent_material(physics);
  for (int i = 0; i < count; ++i) {
    bodies.push_back(world.add_disc(radius, Motion::kTranslating, material));
  }
  return bodies;
}

// Puts agent i's disc (bodies[i]) at positions[i] with velocities[i]; the three lists: [N].
inline void set_agent_states(PlanarWorld& world, const std::vector<int>& bodies,
                             const std::vector<Eigen::Vector2f>& positions,
                             const std::vector<Eigen::Vector2f>& velocities) {
  for (size_t i = 0; i < bodies.size(); ++i) {
    BodyState a;
    a.position = positions[i];
    a.velocity = velocities[i];
    world.set_state(bodies[i], a);
  }
}

// Appends every agent's position and velocity, agent 0 first, to the two lists.
inline void append_agent_states(const PlanarWorld& world, const std::vector<int>& bodies,
                                std::vector<Eigen::Vector2f>* positions,
                                std::vector<Eigen::Vector2f>* velocities) {
  for (int body : bodies) {
    const BodyState a = world.state(body);
    positions->push_back(a.position);
    velocities->push_back(a.velocity);
  }
}

}  // namespace smarl::envs::contact
