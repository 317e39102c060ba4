// The interface every algorithm implements (DESIGN §6). The trainer owns the envs and the loop;
// an algorithm owns its networks, optimisers and random streams.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "algos/rollout.h"
#include "core/config.h"
#include "core/metrics.h"
#include "envs/vec_env.h"

namespace smarl::algos {

// What an algorithm is built for.
struct AlgoContext {
  envs::EnvSpec env;             // dimensions of the env it acts in
  int64_t total_iterations = 1;  // for schedules (the reference's train_steps)
  uint64_t seed = 0;             // the run's root seed
  torch::Device device = torch::kCPU;
  // Envs per training rollout (train.num_envs), so that a batch layout that cannot work is an
  // error when the algorithm is built; 0 (evaluation only) skips that check.
  int64_t num_envs = 0;
};

class Algorithm {
 public:
  virtual ~Algorithm() = default;

  // One iteration's training data: one stochastic episode per env of `env`, reset from `seeds`.
  virtual Rollout collect(envs::VecEnv& env, const std::vector<uint64_t>& seeds) = 0;

  // Updates the networks from `rollout`. `env` (the training env) serves algorithms that need
  // further rollouts (DGPPO's deterministic one); `iteration` drives the schedules.
  virtual core::MetricsRow update(const Rollout& rollout, int64_t iteration, envs::VecEnv& env) = 0;

  // The evaluation policy for N agents: deterministic tanh(μ), or sampled from `generator`.
  virtual PolicyFn eval_policy(bool stochastic, torch::Generator generator) = 0;
  // The actor state before step 0 for B envs of N agents.
  virtual torch::Tensor initial_state(int64_t num_envs, int64_t num_agents) const = 0;

  // Every trained parameter of every network, in a fixed order.
  virtual std::vector<torch::Tensor> parameters() const = 0;

  // Networks, optimiser states and random streams, into / from a folder.
  virtual void save(const std::string& dir) const = 0;
  virtual void load(const std::string& dir) = 0;
};

}  // namespace smarl::algos
