// The agents of every contact task: discs that translate without turning, with the mass, damping,
// friction and restitution of ContactPhysics.
#pragma once

#include <vector>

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

}  // namespace smarl::envs::contact
