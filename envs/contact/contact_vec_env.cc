#include "envs/contact/contact_vec_env.h"

#include <algorithm>

#include "envs/batch_buffers.h"

namespace smarl::envs::contact {

ContactVecEnv::ContactVecEnv(EnvSpec spec, std::vector<int64_t> node_types,
                             const TaskFactory& make_task, const EnvBuildOptions& options)
    : spec_(std::move(spec)), node_types_(std::move(node_types)), pool_(options.num_threads) {
  SMARL_CHECK(options.num_envs >= 1, "num_envs must be >= 1, got " << options.num_envs);
  SMARL_CHECK(static_cast<int>(node_types_.size()) == spec_.num_nodes,
              "node_types needs " << spec_.num_nodes << " entries");
  SMARL_CHECK(spec_.action_dim == kActionDim && spec_.edge_dim == kEdgeDim, "contact env dims");
  tasks_.resize(options.num_envs);
  for (auto& task : tasks_) task = make_task();
  steps_.assign(options.num_envs, 0);
}

ContactVecEnv::~ContactVecEnv() = default;

void ContactVecEnv::write_graph_rows(int64_t b, const GraphRows& rows) const {
  const size_t v = spec_.num_nodes, f = spec_.node_dim;
  const size_t nk = static_cast<size_t>(spec_.num_agents) * spec_.num_slots;
  // Tasks write what they use; everything else is zero, masked and points at the receiver.
  std::fill(rows.nodes, rows.nodes + v * f, 0.0f);
  std::fill(rows.edges, rows.edges + nk * kEdgeDim, 0.0f);
  std::fill(rows.mask, rows.mask + nk, false);
  for (size_t q = 0; q < nk; ++q) rows.senders[q] = static_cast<int64_t>(q / spec_.num_slots);
  tasks_[b]->write_graph(rows);
}

core::GraphBatch ContactVecEnv::graph() const {
  return fill_graph_batch(pool_, spec_, num_envs(), node_types_,
                          [&](int64_t b, const GraphRows& rows) { write_graph_rows(b, rows); });
}

core::GraphBatch ContactVecEnv::reset(const std::vector<uint64_t>& seeds) {
  SMARL_CHECK(static_cast<int>(seeds.size()) == num_envs(),
              "reset needs " << num_envs() << " seeds, got " << seeds.size());
  pool_.parallel_for(num_envs(), [&](int64_t begin, int64_t end, int) {
    for (int64_t b = begin; b < end; ++b) {
      core::Rng rng(seeds[b]);
      tasks_[b]->reset(rng);
      steps_[b] = 0;
    }
  });
  return graph();
}

StepResult ContactVecEnv::step(const torch::Tensor& actions) {
  const int64_t b_count = num_envs(), n = spec_.num_agents, h = spec_.num_costs;
  const torch::Tensor a = cpu_actions(actions, spec_, b_count);
  const float* action_ptr = a.data_ptr<float>();
  StepResult result = empty_step_result(spec_, b_count);
  float* reward = result.reward.data_ptr<float>();
  float* cost = result.cost.data_ptr<float>();
  bool* done = result.done.data_ptr<bool>();
  pool_.parallel_for(b_count, [&](int64_t begin, int64_t end, int) {
    std::vector<float> clipped(static_cast<size_t>(n) * kActionDim);
    for (int64_t b = begin; b < end; ++b) {
      const float* in = action_ptr + b * n * kActionDim;
      for (size_t q = 0; q < clipped.size(); ++q) clipped[q] = std::clamp(in[q], -1.0f, 1.0f);
      ContactTask& task = *tasks_[b];
      reward[b] = task.reward();
      task.write_cost(cost + b * n * h);
      task.step(clipped.data());
      ++steps_[b];
      done[b] = steps_[b] >= spec_.max_steps;
      write_graph_rows(b, env_rows(result.graph, spec_, b, node_types_));
    }
  });
  return result;
}

torch::Tensor ContactVecEnv::cost() const {
  const int64_t n = spec_.num_agents, h = spec_.num_costs;
  torch::Tensor out = torch::empty({static_cast<int64_t>(num_envs()), n, h}, torch::kFloat32);
  float* ptr = out.data_ptr<float>();
  pool_.parallel_for(num_envs(), [&](int64_t begin, int64_t end, int) {
    for (int64_t b = begin; b < end; ++b) tasks_[b]->write_cost(ptr + b * n * h);
  });
  return out;
}

Frame ContactVecEnv::render_frame(int env_index) const {
  SMARL_CHECK(env_index >= 0 && env_index < num_envs(), "env index " << env_index);
  RenderScene scene = tasks_[env_index]->render();
  scene.text_top_left += "  step " + std::to_string(steps_[env_index]);
  return render_scene(scene);
}

}  // namespace smarl::envs::contact
