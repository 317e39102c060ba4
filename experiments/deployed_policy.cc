#include "experiments/deployed_policy.h"

#include <filesystem>

#include "core/errors.h"
#include "experiments/checkpoint_manifest.h"
#include "experiments/run_folder.h"

namespace smarl::experiments {

namespace fs = std::filesystem;

namespace {

bool is_run_folder(const fs::path& path) {
  return fs::is_regular_file(path / "resolved_config.json");
}

// The checkpoint folder `path` names: itself, or a checkpoint of the run folder `path`.
std::string resolve_checkpoint(const std::string& path, const DeployedPolicyOptions& options) {
  if (!is_run_folder(path)) {
    if (fs::is_regular_file(fs::path(path) / "actor.pt")) {
      if (const auto damage = checkpoint_damage(path)) {
        throw core::CheckpointError(path + ": the checkpoint is damaged (" + *damage + ")");
      }
      return path;
    }
    throw core::CheckpointError(path + ": neither a run folder (resolved_config.json) nor a " +
                                "checkpoint folder (actor.pt)");
  }
  const auto all = checkpoints_newest_first(path);
  if (all.empty()) throw core::CheckpointError(path + ": the run has no checkpoint");
  if (options.checkpoint >= 0) return intact_checkpoint_dir(path, options.checkpoint);
  std::string damaged;
  for (const int64_t iteration : all) {
    const std::string dir = experiments::checkpoint_dir(path, iteration);
    const auto damage = checkpoint_damage(dir);
    if (!damage) return dir;
    damaged += (damaged.empty() ? "" : "; ") + std::to_string(iteration) + ": " + *damage;
  }
  throw core::CheckpointError(path + ": every checkpoint is damaged (" + damaged + ")");
}

}  // namespace

DeployedPolicy DeployedPolicy::load(const std::string& path, const DeployedPolicyOptions& options) {
  DeployedPolicy policy;
  policy.checkpoint_dir_ = resolve_checkpoint(path, options);
  policy.description_ = models::read_policy_description(policy.checkpoint_dir_);
  policy.actor_ =
      models::TanhGaussianPolicy(policy.description_.config, policy.description_.dims);
  try {
    torch::load(policy.actor_, policy.checkpoint_dir_ + "/actor.pt", torch::kCPU);
  } catch (const c10::Error& e) {
    throw core::CheckpointError(policy.checkpoint_dir_ +
                                "/actor.pt does not load into the actor policy.json describes: " +
                                e.what_without_backtrace());
  }
  policy.actor_->eval();
  // <run>/checkpoints/<iteration>/ lies two levels below its run folder, <run>/averaged/ (smarl
  // average, experiments/checkpoint_averaging.h) one.
  const fs::path checkpoint = fs::path(policy.checkpoint_dir_).lexically_normal();
  const fs::path run = is_run_folder(checkpoint.parent_path())
                           ? checkpoint.parent_path()
                           : checkpoint.parent_path().parent_path();
  const fs::path run_dir = is_run_folder(path) ? fs::path(path) : run;
  if (is_run_folder(run_dir)) {
    const core::Json resolved = read_resolved_config(run_dir.string());
    if (resolved.contains("env") && resolved["env"].contains("id")) {
      policy.env_id_ = resolved["env"]["id"].get<std::string>();
      policy.env_config_ = resolved["env"];
      policy.env_config_.erase("id");
    }
  }
  return policy;
}

torch::Tensor DeployedPolicy::act(const core::GraphBatch& graph) {
  const auto& dims = description_.dims.graph;
  if (!graph.nodes.defined() || graph.nodes.dim() != 3 || graph.nodes.size(2) != dims.node_dim ||
      !graph.edges.defined() || graph.edges.dim() != 4 || graph.edges.size(3) != dims.edge_dim) {
    throw core::Error("DeployedPolicy::act: the policy takes node features of size " +
                      std::to_string(dims.node_dim) + " and edge features of size " +
                      std::to_string(dims.edge_dim) + " (nodes [B,V,F], edges [B,N,K,E])");
  }
  try {
    graph.validate();
  } catch (const core::InternalError& e) {
    throw core::Error(std::string("DeployedPolicy::act: invalid graph: ") + e.what());
  }
  const int64_t B = graph.num_envs(), N = graph.num_agents();
  if (!state_.defined()) {
    state_ = actor_->initial_state(B, N);
  } else if (state_.size(0) != B || state_.size(1) != N) {
    throw core::Error("DeployedPolicy::act: " + std::to_string(B) + " scenes of " +
                      std::to_string(N) + " agents, the previous call had " +
                      std::to_string(state_.size(0)) + " of " + std::to_string(state_.size(1)) +
                      " (call reset() to start new episodes)");
  }
  torch::NoGradGuard no_grad;
  const auto out = actor_->act(graph, state_);
  state_ = out.rnn_state;
  return out.action;
}

void DeployedPolicy::reset() { state_ = torch::Tensor(); }

}  // namespace smarl::experiments
