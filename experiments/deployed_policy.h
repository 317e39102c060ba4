// The deployment API: a trained actor loaded from a run folder (or one checkpoint folder) into an
// object that maps graphs to actions, with no trainer, algorithm, env registry or Python. Embed it
// in a controller: build the GraphBatch of the robots' current scene (an env class of envs/ does
// that for simulated scenes, e.g. envs/lidar/lidar_envs.h), call act() once per control step.
//
//   auto policy = smarl::experiments::DeployedPolicy::load("runs/quickstart/dgppo/seed0_...");
//   policy.reset();                           // a new episode: the recurrent state restarts
//   torch::Tensor u = policy.act(graph);      // [B,N,A] in (-1, 1), the env's action scale
//
// The actions are the deterministic tanh(μ) that `smarl eval` evaluates. The recurrent state (when
// the actor has an RNN) is kept per scene between calls; a call with another number of scenes or
// agents than the previous one needs reset() first.
#pragma once

#include <cstdint>
#include <optional>
#include <string>

#include <torch/torch.h>

#include "core/config.h"
#include "core/graph.h"
#include "models/policy.h"
#include "models/policy_description.h"

namespace smarl::experiments {

struct DeployedPolicyOptions {
  int64_t checkpoint = -1;  // a run folder's checkpoint iteration; -1: the latest intact one
};

class DeployedPolicy {
 public:
  // `path`: a run folder (its checkpoint `options.checkpoint`, or the newest one that matches its
  // manifest) or a checkpoint folder itself. Throws CheckpointError for a folder that is neither,
  // a damaged checkpoint (experiments/checkpoint_manifest.h) or one without policy.json.
  static DeployedPolicy load(const std::string& path, const DeployedPolicyOptions& options = {});

  // graph: B scenes of N agents with the trained node and edge feature sizes -> actions [B,N,A]
  // (no gradients). Throws core::Error for a graph of the wrong feature sizes or invalid indices,
  // or a B or N that differs from the previous call's without reset().
  torch::Tensor act(const core::GraphBatch& graph);
  // Starts new episodes: the next act() begins from the zero recurrent state.
  void reset();

  const models::PolicyDescription& description() const { return description_; }
  const std::string& checkpoint_dir() const { return checkpoint_dir_; }
  // The run's env id and config (resolved_config.json) when loaded from a run folder or a
  // checkpoint inside one, else nullopt.
  const std::optional<std::string>& env_id() const { return env_id_; }
  const core::Json& env_config() const { return env_config_; }

 private:
  DeployedPolicy() = default;

  models::PolicyDescription description_;
  models::TanhGaussianPolicy actor_{nullptr};
  torch::Tensor state_;  // [B,N,L,C,W] or undefined after reset()
  std::string checkpoint_dir_;
  std::optional<std::string> env_id_;
  core::Json env_config_ = nullptr;
};

}  // namespace smarl::experiments
