// The interface every algorithm implements (DESIGN §6). The trainer owns the envs and the loop;
// an algorithm owns its networks, optimisers and random streams.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "algos/rollout.h"
#include "core/config.h"
#include "core/distributed.h"
#include "core/metrics.h"
#include "envs/vec_env.h"
#include "models/policy_description.h"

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
  // The ranks of a data-parallel run (null: one process). Every NetworkOptimizer gets it, so
  // gradients are averaged; any other statistic that drives a decision or a non-gradient update
  // (a Lagrange multiplier, CRPO's constraint estimate) must be averaged with it too.
  std::shared_ptr<core::Communicator> communicator = nullptr;

  int rank() const { return communicator ? communicator->rank() : 0; }
  // The purpose of a per-rank random stream (action noise, fresh initial states): `purpose` itself
  // on rank 0 and in a one-process run, "<purpose>/rank<k>" on rank k.
  std::string rank_purpose(const std::string& purpose) const {
    return rank() == 0 ? purpose : purpose + "/rank" + std::to_string(rank());
  }
};

class Algorithm {
 public:
  virtual ~Algorithm() = default;

  // One iteration's training data: one stochastic episode per env of `env`, reset from `seeds`.
  virtual Rollout collect(envs::VecEnv& env, const std::vector<uint64_t>& seeds) = 0;

  // Called by the trainer at the start of every iteration (before collect), for schedules that
  // act on the whole iteration (learning rates).
  virtual void begin_iteration(int64_t /*iteration*/) {}

  // Updates the networks from `rollout`. `env` (the training env) serves algorithms that need
  // further rollouts (DGPPO's deterministic one); `iteration` drives the schedules.
  virtual core::MetricsRow update(const Rollout& rollout, int64_t iteration, envs::VecEnv& env) = 0;
  // Rollouts of the training rollout's size that each update collects beyond it (DGPPO's
  // deterministic one: 1): the trainer logs them as extra_env_steps, apart from env_steps, so that
  // a comparison states every algorithm's samples.
  virtual int64_t extra_rollouts_per_update() const { return 0; }

  // The evaluation policy for N agents: deterministic tanh(μ), or sampled from `generator`.
  virtual PolicyFn eval_policy(bool stochastic, torch::Generator generator) = 0;
  // The actor state before step 0 for B envs of N agents.
  virtual torch::Tensor initial_state(int64_t num_envs, int64_t num_agents) const = 0;

  // Every trained parameter of every network, in a fixed order.
  virtual std::vector<torch::Tensor> parameters() const = 0;

  // What rebuilds the actor for deployment (policy.json, experiments/deployed_policy.h), or
  // nullopt for an algorithm whose actor is not smarl's TanhGaussianPolicy.
  virtual std::optional<models::PolicyDescription> actor_description() const {
    return std::nullopt;
  }

  // Networks, optimiser states and random streams, into / from a folder.
  virtual void save(const std::string& dir) const = 0;
  virtual void load(const std::string& dir) = 0;
};

}  // namespace smarl::algos
