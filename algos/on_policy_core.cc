#include "algos/on_policy_core.h"

#include <ATen/CPUGeneratorImpl.h>
#include <ATen/record_function.h>

#include <algorithm>
#include <filesystem>
#include <fstream>

#include "algos/advantage.h"
#include "core/atomic_file.h"
#include "core/errors.h"

namespace smarl::algos {

namespace {
torch::Tensor batch_major(const torch::Tensor& time_major) { return time_major.transpose(0, 1); }

void load_generator(torch::Generator& generator, const std::string& path) {
  torch::Tensor state;
  torch::load(state, path);
  generator.set_state(state);
}
}  // namespace

core::CheckpointError checkpoint_load_error(const std::string& dir, const c10::Error& e) {
  const std::string what = e.msg().substr(0, 200);
  // LibTorch's archive reader: a zip it cannot parse (a cut or overwritten file).
  if (what.find("PytorchStreamReader") != std::string::npos) {
    return core::CheckpointError(dir +
                                 ": checkpoint is damaged or incomplete (a file cannot be "
                                 "read as a LibTorch archive: " +
                                 what + ")");
  }
  return core::CheckpointError(dir + ": checkpoint does not match this configuration: " + what);
}

void require_checkpoint_files(const std::string& dir, const std::vector<std::string>& files) {
  for (const auto& name : files) {
    if (!std::filesystem::exists(dir + "/" + name)) {
      throw core::CheckpointError(dir + ": checkpoint has no " + name);
    }
  }
}

core::GraphBatch on_device(const core::GraphBatch& graph, const torch::Device& device) {
  return graph.nodes.device() == device ? graph : graph.to(device);
}

OnPolicyCore::OnPolicyCore(const OnPolicyConfig& config, const AlgoContext& context)
    : config_(config),
      context_(context),
      action_generator_(core::make_torch_generator(
          core::derive_seed(context.seed, context.rank_purpose("actions")))),
      action_base_(context.seed),
      minibatch_rng_(core::derive_seed(context.seed, "minibatch")) {
  if (context.num_envs > 0) check_batch_layout(context.num_envs, context.env.max_steps);
  // Network initialisation draws from LibTorch's default generator: seed it from the run.
  torch::manual_seed(core::derive_seed(context.seed, "init"));
  models::PolicyConfig actor_config;
  actor_config.gnn = models::GnnConfig::with_layers(config.actor_gnn_layers);
  actor_config.rnn = rnn_config();
  actor_config.entropy_noise = config.entropy_noise;
  actor_config.entropy_noise_seed =
      static_cast<int64_t>(core::derive_seed(context.seed, "entropy_noise") >> 2);
  actor_config.equivariant = config.equivariant_actor;
  if (config.equivariant_actor && !context.env.point_reflection) {
    throw core::ConfigError("algo.equivariant_actor",
                            "env " + context.env.id + " declares no point reflection symmetry");
  }
  actor_description_ = models::PolicyDescription{
      actor_config,
      models::PolicyDims{graph_dims(), context.env.action_dim, context.env.point_reflection}};
  actor_ = models::TanhGaussianPolicy(actor_description_.config, actor_description_.dims);
  models::GlobalValueConfig vl_config;
  vl_config.gnn = models::GnnConfig::with_layers(config.Vl_gnn_layers);
  vl_config.rnn = rnn_config();
  vl_ = models::GlobalValueNet(vl_config, graph_dims());
  actor_->to(context.device);
  vl_->to(context.device);
  actor_optimizer_ = make_optimizer(actor_->parameters(), config.lr_actor);
  vl_optimizer_ = make_optimizer(vl_->parameters(), config.lr_Vl);
}

std::unique_ptr<NetworkOptimizer> OnPolicyCore::make_optimizer(
    std::vector<torch::Tensor> parameters, double lr) {
  auto optimizer = std::make_unique<NetworkOptimizer>(
      std::move(parameters),
      NetworkOptimizerConfig{lr, config_.max_grad_norm, context_.communicator});
  optimizers_.push_back(optimizer.get());
  return optimizer;
}

std::vector<double> OnPolicyCore::learning_rates() const {
  std::vector<double> out;
  for (const auto* optimizer : optimizers_) out.push_back(optimizer->learning_rate());
  return out;
}

void OnPolicyCore::begin_iteration(int64_t iteration) {
  if (config_.lr_schedule == "constant") return;
  const int64_t total = std::max<int64_t>(context_.total_iterations, 1);
  const int64_t done = std::clamp<int64_t>(iteration, 0, total - 1);
  const double scale = 1.0 - static_cast<double>(done) / static_cast<double>(total);
  for (auto* optimizer : optimizers_) optimizer->set_lr_scale(scale);
}

void OnPolicyCore::average_over_ranks(const std::vector<torch::Tensor>& tensors) const {
  if (context_.communicator) context_.communicator->average(tensors);
}

models::RnnConfig OnPolicyCore::rnn_config() const {
  models::RnnConfig rnn;
  rnn.enabled = config_.use_rnn;
  rnn.cell = config_.use_lstm ? "lstm" : "gru";
  rnn.layers = config_.rnn_layers;
  return rnn;
}

models::GraphDims OnPolicyCore::graph_dims() const {
  return models::GraphDims{context_.env.node_dim, context_.env.edge_dim};
}

torch::Tensor OnPolicyCore::initial_state(int64_t num_envs, int64_t num_agents) const {
  return actor_->initial_state(num_envs, num_agents,
                               torch::TensorOptions().device(context_.device));
}

namespace {
// Rollout-sized network calls run fastest on one intra-op thread (DESIGN §11); the env steps on
// its own pool meanwhile. Restores the caller's thread count.
class SingleThreadSection {
 public:
  SingleThreadSection() : saved_(torch::get_num_threads()) { torch::set_num_threads(1); }
  ~SingleThreadSection() { torch::set_num_threads(saved_); }

 private:
  int saved_;
};
}  // namespace

Rollout OnPolicyCore::collect(envs::VecEnv& env, const std::vector<uint64_t>& seeds) {
  RECORD_USER_SCOPE("smarl/collect");
  torch::NoGradGuard no_grad;
  SingleThreadSection single_thread;
  action_generator_ = core::make_torch_generator(
      core::derive_seed(action_base_, context_.rank_purpose("actions"), training_rollouts_++));
  auto policy = [this](const core::GraphBatch& graph, const torch::Tensor& state) {
    const auto out = actor_->sample(on_device(graph, device()), state, action_generator_);
    return PolicyStep{out.action, out.log_prob.to(torch::kCPU), out.rnn_state};
  };
  CollectOptions options;
  options.stored_state = StoredState::kPreStep;
  return collect_rollout(env, seeds, initial_state(env.num_envs(), env.spec().num_agents), policy,
                         options);
}

Rollout OnPolicyCore::collect_deterministic(envs::VecEnv& env, const std::vector<uint64_t>& seeds) {
  RECORD_USER_SCOPE("smarl/collect_deterministic");
  torch::NoGradGuard no_grad;
  SingleThreadSection single_thread;
  auto policy = [this](const core::GraphBatch& graph, const torch::Tensor& state) {
    const auto out = actor_->act(on_device(graph, device()), state);
    return PolicyStep{out.action, torch::Tensor(), out.rnn_state};
  };
  CollectOptions options;
  options.stored_state = StoredState::kPostStep;
  return collect_rollout(env, seeds, initial_state(env.num_envs(), env.spec().num_agents), policy,
                         options);
}

PolicyFn OnPolicyCore::eval_policy(bool stochastic, torch::Generator generator) {
  if (!stochastic) {
    return [this](const core::GraphBatch& graph, const torch::Tensor& state) {
      torch::NoGradGuard no_grad;
      const auto out = actor_->act(on_device(graph, device()), state);
      return PolicyStep{out.action, torch::Tensor(), out.rnn_state};
    };
  }
  return [this, generator](const core::GraphBatch& graph, const torch::Tensor& state) mutable {
    torch::NoGradGuard no_grad;
    const auto out = actor_->sample(on_device(graph, device()), state, generator);
    return PolicyStep{out.action, out.log_prob.to(torch::kCPU), out.rnn_state};
  };
}

torch::Tensor OnPolicyCore::scan_vl(const Rollout& rollout) {
  RECORD_USER_SCOPE("smarl/scan_vl");
  torch::NoGradGuard no_grad;
  const auto graphs = on_device(rollout.graphs_with_final(), device());
  const auto out = vl_->evaluate_sequence(
      graphs, rollout.steps + 1, vl_->initial_state(rollout.num_envs, graphs.nodes.options()));
  return batch_major(out.value).to(torch::kCPU);  // [B,T+1]
}

CostAdvantage OnPolicyCore::cost_advantage(const Rollout& rollout,
                                           const torch::Tensor& stage_cost) {
  torch::NoGradGuard no_grad;
  CostAdvantage out;
  out.vl = scan_vl(rollout);
  out.ql = compute_lambda_return(stage_cost, out.vl, gae_config());
  out.normalized = normalize_over_time(out.ql - out.vl.narrow(1, 0, rollout.steps));
  return out;
}

torch::Tensor OnPolicyCore::full_episode_log_probs(const Rollout& rollout) {
  torch::NoGradGuard no_grad;
  const auto out = actor_->evaluate_sequence(
      on_device(rollout.graphs, device()), rollout.steps, rollout.actions.to(device()),
      initial_state(rollout.num_envs, rollout.actions.size(2)), /*chunk_len=*/0, nullptr);
  return batch_major(out.log_prob).to(torch::kCPU);  // [B,T,N]
}

int64_t OnPolicyCore::chunk_len(int64_t steps) const {
  // The reference splits T into T // rnn_step equal chunks.
  const int64_t chunks = std::max<int64_t>(1, steps / config_.rnn_step);
  if (steps % chunks != 0) {
    throw core::ConfigError("algo.rnn_step",
                            std::to_string(config_.rnn_step) + " splits the episode length " +
                                std::to_string(steps) + " into " + std::to_string(chunks) +
                                " chunks of unequal length");
  }
  return steps / chunks;
}

void OnPolicyCore::check_batch_layout(int64_t num_envs, int64_t steps) const {
  const int64_t envs_per_batch = config_.batch_size / steps;
  if (envs_per_batch < 1 || envs_per_batch > num_envs) {
    throw core::ConfigError(
        "algo.batch_size", std::to_string(config_.batch_size) + " must hold between one episode (" +
                               std::to_string(steps) + " steps) and all num_envs x T = " +
                               std::to_string(num_envs * steps) + " transitions");
  }
  if (num_envs % envs_per_batch != 0) {
    throw core::ConfigError(
        "train.num_envs", std::to_string(num_envs) + " envs do not split into minibatches of " +
                              std::to_string(envs_per_batch) + " episodes (algo.batch_size " +
                              std::to_string(config_.batch_size) + " / T " + std::to_string(steps) +
                              ")");
  }
  chunk_len(steps);
}

std::vector<torch::Tensor> OnPolicyCore::minibatches(int64_t num_envs, int64_t steps) {
  check_batch_layout(num_envs, steps);
  const int64_t envs_per_batch = config_.batch_size / steps;
  std::vector<int64_t> order(num_envs);
  for (int64_t i = 0; i < num_envs; ++i) order[i] = i;
  for (int64_t i = num_envs - 1; i > 0; --i) {  // Fisher-Yates with the run's stream
    std::swap(order[i], order[minibatch_rng_.uniform_int(0, i + 1)]);
  }
  std::vector<torch::Tensor> groups;
  for (int64_t g = 0; g < num_envs; g += envs_per_batch) {
    groups.push_back(
        torch::tensor(std::vector<int64_t>(order.begin() + g, order.begin() + g + envs_per_batch)));
  }
  return groups;
}

void OnPolicyCore::add_vl_update(const Rollout& mb, const torch::Tensor& target,
                                 MinibatchSteps& steps) {
  RECORD_USER_SCOPE("smarl/update_vl");
  const auto graphs = on_device(mb.graphs, device());
  const auto out = vl_->evaluate_sequence(graphs, mb.steps,
                                          vl_->initial_state(mb.num_envs, graphs.nodes.options()),
                                          chunk_len(mb.steps));
  const auto target_tm = target.transpose(0, 1).to(device());  // [T,B_mb]
  const auto loss = 0.5 * (out.value - target_tm).pow(2).mean();
  add_value_fit(steps, *vl_optimizer_, loss, target, "Vl");
}

void OnPolicyCore::add_policy_update(const Rollout& mb, const torch::Tensor& advantage,
                                     MinibatchSteps& steps) {
  RECORD_USER_SCOPE("smarl/update_policy");
  const auto graphs = on_device(mb.graphs, device());
  torch::Generator* noise = config_.entropy_noise == "resample" ? &action_generator_ : nullptr;
  const auto out = actor_->evaluate_sequence(graphs, mb.steps, mb.actions.to(device()),
                                             initial_state(mb.num_envs, mb.actions.size(2)),
                                             chunk_len(mb.steps), noise);
  const auto loss = ppo_policy_loss(out.log_prob, mb.log_probs.to(device()),
                                    advantage.transpose(0, 1).to(device()), out.entropy,
                                    PpoLossConfig{config_.clip_eps, config_.coef_ent});
  actor_optimizer_->backward(loss.loss);
  // The drift diagnostics: how far μ's batch mean (for a plain actor early on, its
  // state-independent part; an equivariant actor has none) has moved from 0, and how much μ
  // varies across states (a policy that learns the task must grow the second).
  torch::NoGradGuard no_grad;
  const auto mu = out.mean.reshape({-1, out.mean.size(-1)});  // [T·B·N,A]
  const double mu_mean_norm = mu.mean(0).norm().item<double>();
  const double mu_state_std = mu.std(0, /*unbiased=*/false).mean().item<double>();
  const double loss_value = loss.loss.item<double>();
  const double lr = actor_optimizer_->learning_rate();
  const double log_pi_min = loss.log_pi_min, clip_frac = loss.clip_frac;
  const double entropy = loss.entropy, total_variation = loss.total_variation;
  steps.add(*actor_optimizer_, [=](const OptimizerStepInfo& info, core::MetricsRow& row) {
    row.set("policy/lr", lr)
        .set("policy/loss", loss_value)
        .set("policy/grad_norm", info.grad_norm)
        .set("policy/has_nan", info.skipped ? 1.0 : 0.0)
        .set("policy/log_pi_min", log_pi_min)
        .set("policy/clip_frac", clip_frac)
        .set("policy/entropy", entropy)
        .set("policy/total_variation_dist", total_variation)
        .set("policy/mu_mean_norm", mu_mean_norm)
        .set("policy/mu_state_std", mu_state_std);
  });
}

void OnPolicyCore::update_vl(const Rollout& mb, const torch::Tensor& target,
                             core::MetricsRow& row) {
  MinibatchSteps steps;
  add_vl_update(mb, target, steps);
  steps.step(row);
}

void OnPolicyCore::update_policy(const Rollout& mb, const torch::Tensor& advantage,
                                 core::MetricsRow& row) {
  MinibatchSteps steps;
  add_policy_update(mb, advantage, steps);
  steps.step(row);
}

void OnPolicyCore::check_non_finite_streak() const {
  actor_optimizer_->check_non_finite_streak("policy");
  vl_optimizer_->check_non_finite_streak("Vl");
}

std::vector<torch::Tensor> OnPolicyCore::parameters() const {
  auto out = actor_->parameters();
  for (const auto& p : vl_->parameters()) out.push_back(p);
  return out;
}

void OnPolicyCore::save(const std::string& dir) const {
  torch::save(actor_, dir + "/actor.pt");
  // What rebuilds the actor without the trainer (experiments/deployed_policy.h); load() does not
  // need it, so checkpoints from before it existed still resume.
  models::write_policy_description(dir, actor_description_);
  torch::save(vl_, dir + "/Vl.pt");
  torch::save(actor_optimizer_->adam(), dir + "/actor_optimizer.pt");
  torch::save(vl_optimizer_->adam(), dir + "/Vl_optimizer.pt");
  // Rank-independent: each rank resumes its own stream from it (see action_generator_).
  core::write_file_atomic(dir + "/action_stream.json",
                          core::Json{{"base", action_base_}, {"training_rollouts", training_rollouts_}}.dump());
  const auto& s = minibatch_rng_.state();
  core::write_file_atomic(dir + "/minibatch_rng.json",
                          core::Json{{"state", {s[0], s[1], s[2], s[3]}}}.dump());
}

void OnPolicyCore::load(const std::string& dir) {
  require_checkpoint_files(dir, {"actor.pt", "Vl.pt", "actor_optimizer.pt", "Vl_optimizer.pt",
                                 "minibatch_rng.json"});
  const bool stream_file = std::filesystem::exists(dir + "/action_stream.json");
  // Checkpoints from before action_stream.json hold action_generator.pt instead.
  if (!stream_file && !std::filesystem::exists(dir + "/action_generator.pt")) {
    require_checkpoint_files(dir, {"action_stream.json"});
  }
  try {
    torch::load(actor_, dir + "/actor.pt");
    torch::load(vl_, dir + "/Vl.pt");
    torch::load(actor_optimizer_->adam(), dir + "/actor_optimizer.pt");
    torch::load(vl_optimizer_->adam(), dir + "/Vl_optimizer.pt");
    if (stream_file) {
      const auto stream = core::Json::parse(core::read_file(dir + "/action_stream.json"));
      action_base_ = stream.at("base").get<uint64_t>();
      training_rollouts_ = stream.at("training_rollouts").get<uint64_t>();
    } else {
      // A checkpoint from before action_stream.json holds rank 0's generator: every rank draws a
      // new base from it (deterministic, though not the stream the run would have continued).
      load_generator(action_generator_, dir + "/action_generator.pt");
      action_base_ = at::check_generator<at::CPUGeneratorImpl>(action_generator_)->random64();
      training_rollouts_ = 0;
    }
  } catch (const c10::Error& e) {
    throw checkpoint_load_error(dir, e);
  }
  const auto rng = core::Json::parse(core::read_file(dir + "/minibatch_rng.json"));
  core::Rng::State state;
  for (int i = 0; i < 4; ++i) state[i] = rng.at("state").at(i).get<uint64_t>();
  minibatch_rng_.set_state(state);
}

}  // namespace smarl::algos
