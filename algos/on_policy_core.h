// The machinery every on-policy algorithm shares (spec/algos.md §3.0): the actor and the global
// value Vl with their optimisers, batched stochastic collection, the full-episode Vl scan, the
// env-row minibatch split, and the chunked Vl and PPO policy updates. Algorithms compose it and
// add only what makes them different (DGPPO: Vh and the CBF advantage).
#pragma once

#include <cstdint>
#include <memory>
#include <string>
#include <vector>

#include <torch/torch.h>

#include "algos/algorithm.h"
#include "algos/dec_ocp_gae.h"
#include "algos/minibatch_steps.h"
#include "algos/network_optimizer.h"
#include "algos/on_policy_config.h"
#include "algos/ppo_loss.h"
#include "core/metrics.h"
#include "core/rng.h"
#include "models/global_value_net.h"
#include "models/policy.h"
#include "models/policy_description.h"

namespace smarl::algos {

// The performance half of every algorithm's advantage (spec §3.2 steps 1-4).
struct CostAdvantage {
  torch::Tensor vl;          // [B,T+1] Vl(x_0..x_T), full-episode recurrence
  torch::Tensor ql;          // [B,T] λ-return targets of Vl
  torch::Tensor normalized;  // [B,T] Â_l = Ql − Vl normalised per env row over time; larger = worse
};

class OnPolicyCore {
 public:
  OnPolicyCore(const OnPolicyConfig& config, const AlgoContext& context);

  const OnPolicyConfig& config() const { return config_; }
  const AlgoContext& context() const { return context_; }
  // A network's optimiser: Adam at `lr` with the run's clipping norm and ranks, on the recipe's
  // schedule (begin_iteration). Every optimiser of an algorithm is made here. The core keeps a
  // pointer; the caller owns it and keeps it alive as long as the core.
  std::unique_ptr<NetworkOptimizer> make_optimizer(std::vector<torch::Tensor> parameters,
                                                   double lr);
  // Sets every optimiser's learning rate for `iteration` (of context().total_iterations).
  void begin_iteration(int64_t iteration);
  // The current learning rate of every optimiser made by make_optimizer, in the order made.
  std::vector<double> learning_rates() const;
  // In place: the mean over the ranks of a data-parallel run (nothing in a one-process run).
  void average_over_ranks(const std::vector<torch::Tensor>& tensors) const;
  models::TanhGaussianPolicy& actor() { return actor_; }
  const models::PolicyDescription& actor_description() const { return actor_description_; }
  models::GlobalValueNet& vl() { return vl_; }
  torch::Device device() const { return context_.device; }

  // The models' config for the actor's RNN (shared by the value nets).
  models::RnnConfig rnn_config() const;
  models::GraphDims graph_dims() const;

  // Stochastic episodes (pre-step actor states stored).
  Rollout collect(envs::VecEnv& env, const std::vector<uint64_t>& seeds);
  // Deterministic episodes tanh(μ) (post-step states stored, as the reference's test_rollout).
  Rollout collect_deterministic(envs::VecEnv& env, const std::vector<uint64_t>& seeds);
  PolicyFn eval_policy(bool stochastic, torch::Generator generator);
  torch::Tensor initial_state(int64_t num_envs, int64_t num_agents) const;

  // Vl(x_0..x_T) from a zero state over the whole episode: [B,T+1] (batch-major).
  torch::Tensor scan_vl(const Rollout& rollout);

  GaeConfig gae_config() const { return GaeConfig{config_.gamma, config_.gae_lambda}; }
  // Vl scan, λ-returns of `stage_cost` [B,T] and the normalised Â_l (no gradients).
  CostAdvantage cost_advantage(const Rollout& rollout, const torch::Tensor& stage_cost);
  // log π(a_t) [B,T,N] of the stored actions under the current policy, the recurrence run over the
  // whole episode from a zero state (the Lagrange multiplier's ratio, spec §3.3); no gradients.
  torch::Tensor full_episode_log_probs(const Rollout& rollout);

  // Groups of env indices for one epoch: a permutation of 0..B-1 split into B / (batch_size / T)
  // equal groups of whole episodes (spec §6.16); B must be a multiple of batch_size / T.
  std::vector<torch::Tensor> minibatches(int64_t num_envs, int64_t steps);
  // The checks of minibatches() and chunk_len() alone (ConfigError naming the key); the
  // constructor runs them when the context gives num_envs.
  void check_batch_layout(int64_t num_envs, int64_t steps) const;

  // One gradient step of ½·mean (Vl − target)² with the chunked zero-state recurrence; target
  // [B_mb,T]. Logs Vl/{loss, grad_norm, has_nan, max_target, min_target}.
  void update_vl(const Rollout& minibatch, const torch::Tensor& target, core::MetricsRow& row);
  // The clipped PPO step; advantage [B_mb,T,N], larger = better. Logs policy/*.
  void update_policy(const Rollout& minibatch, const torch::Tensor& advantage,
                     core::MetricsRow& row);
  // The same two updates up to their backward pass, stepped with the minibatch's other networks
  // by steps.step(row) (algos/minibatch_steps.h), which logs the same keys.
  void add_vl_update(const Rollout& minibatch, const torch::Tensor& target, MinibatchSteps& steps);
  void add_policy_update(const Rollout& minibatch, const torch::Tensor& advantage,
                         MinibatchSteps& steps);

  // Chunk length of the recurrent re-evaluation: T split into T // rnn_step equal chunks (an
  // error when they are unequal, where the reference crashes).
  int64_t chunk_len(int64_t steps) const;

  // The actor's then Vl's parameters.
  std::vector<torch::Tensor> parameters() const;
  void save(const std::string& dir) const;
  void load(const std::string& dir);

  // Stops the run (core::Error) after too many consecutive non-finite updates.
  void check_non_finite_streak() const;

 private:
  OnPolicyConfig config_;
  AlgoContext context_;
  models::PolicyDescription actor_description_;  // written as policy.json into checkpoints
  models::TanhGaussianPolicy actor_{nullptr};
  models::GlobalValueNet vl_{nullptr};
  std::unique_ptr<NetworkOptimizer> actor_optimizer_, vl_optimizer_;
  std::vector<NetworkOptimizer*> optimizers_;  // every one made by make_optimizer
  // The stochastic actions of training rollout n (and the resampled entropy noise of the update
  // after it) come from a generator seeded with derive_seed(action_base_, "actions[/rank<k>]", n):
  // a pure function of the rollout's number, so every rank of a resumed run continues its own
  // stream bitwise, with only (base, n) in the checkpoint (action_stream.json).
  torch::Generator action_generator_;
  uint64_t action_base_ = 0;       // the run's seed (or, resumed from an older checkpoint, drawn from it)
  uint64_t training_rollouts_ = 0;  // collect() calls so far
  core::Rng minibatch_rng_;         // env permutations of the epochs
};

// Throws CheckpointError naming the first of `files` missing from checkpoint folder `dir`.
void require_checkpoint_files(const std::string& dir, const std::vector<std::string>& files);

// The CheckpointError for LibTorch's failure `e` to load a file of checkpoint `dir`: a file it
// cannot read as an archive at all (truncated, corrupted) is "damaged or incomplete"; a readable
// one that does not fit the networks "does not match this configuration".
core::CheckpointError checkpoint_load_error(const std::string& dir, const c10::Error& e);

// Copies a GraphBatch of a rollout to `device` (a no-op on the CPU).
core::GraphBatch on_device(const core::GraphBatch& graph, const torch::Device& device);

}  // namespace smarl::algos
