// The six MPE envs under the reference's names (spec/envs.md §7.2-7.7). Each is the batched engine
// (mpe_vec_env.h) with its task: goals, reward points and reset (mpe_envs.cc). Every constructor
// throws core::ConfigError when the configuration cannot be sampled (too many agents for the
// sampling area, an empty landmark or obstacle box).
#pragma once

#include "envs/env_registry.h"
#include "envs/mpe/mpe_config.h"
#include "envs/mpe/mpe_vec_env.h"

namespace smarl::envs::mpe {

// Goal i assigned to agent i, reward on the distance to the own goal; random disc obstacles.
class MpeTarget : public MpeVecEnv {
 public:
  MpeTarget(const MpeConfig& config, const EnvBuildOptions& options);
};

// N unassigned goals, coverage reward (each goal's nearest agent).
class MpeSpread : public MpeVecEnv {
 public:
  MpeSpread(const MpeConfig& config, const EnvBuildOptions& options);
};

// One landmark seen by every agent; coverage of N points evenly spaced on the circle of radius
// formation_radius around it, the first at angle 0.
class MpeFormation : public MpeVecEnv {
 public:
  MpeFormation(const MpeFormationConfig& config, const EnvBuildOptions& options);
};

// Two landmarks seen by every agent; coverage of N points on the segment between them: the
// interior points L0 + m (L1 - L0) / (N + 1), m = 1..N, for N <= 3, else N evenly spaced points
// including both ends. N > 3 needs area_size >= 0.3 (N - 2) (spec Q08).
class MpeLine : public MpeVecEnv {
 public:
  MpeLine(const MpeConfig& config, const EnvBuildOptions& options);
};

// Agents start in a strip along the bottom, goals lie in a strip along the top, and two fixed discs
// of radius (A - corridor_width) / 4 leave a gap of corridor_width in the middle; coverage reward.
class MpeCorridor : public MpeVecEnv {
 public:
  MpeCorridor(const MpeCorridorConfig& config, const EnvBuildOptions& options);
};

// As Corridor with one disc of random x in the middle, plus a third cost: every agent must keep
// its nearest neighbour within connect_radius (one value shared by all agents).
class MpeConnectSpread : public MpeVecEnv {
 public:
  MpeConnectSpread(const MpeConnectSpreadConfig& config, const EnvBuildOptions& options);
};

}  // namespace smarl::envs::mpe
