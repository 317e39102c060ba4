#include "envs/contact/contact_vec_env.h"

#include <unistd.h>

#include <algorithm>

#include "envs/batch_buffers.h"

namespace smarl::envs::contact {

std::size_t l2_cache_bytes() {
  const long bytes = sysconf(_SC_LEVEL2_CACHE_SIZE);
  return bytes > 0 ? static_cast<std::size_t>(bytes) : std::size_t{1} << 20;  // unknown: 1 MiB
}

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
  clipped_actions_.resize(static_cast<size_t>(options.num_envs) * spec_.num_agents * kActionDim);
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
  reset_envs(pool_, seeds, num_envs(), [&](int64_t b, core::Rng& rng) {
    tasks_[b]->reset(rng);
    steps_[b] = 0;
  });
  return graph();
}

bool ContactVecEnv::prefetches_worlds() const {
  switch (world_prefetch_) {
    case WorldPrefetch::kOn:
      return true;
    case WorldPrefetch::kOff:
      return false;
    case WorldPrefetch::kAuto:
      break;
  }
  static const std::size_t l2 = l2_cache_bytes();
  // All envs, not one thread's block: the threads share the L3 and the memory bus, and with two
  // threads at B = 128 (64 worlds each) prefetching still paid 1.06-1.10x (docs/performance.md).
  return static_cast<std::size_t>(num_envs()) * tasks_[0]->world().memory_bytes() > 4 * l2;
}

StepResult ContactVecEnv::step(const torch::Tensor& actions) {
  const int64_t count = static_cast<int64_t>(spec_.num_agents) * kActionDim;
  const bool prefetch = prefetches_worlds();
  return step_envs(pool_, spec_, num_envs(), actions, node_types_,
                   [&](int64_t b, const EnvStepRows& out) {
                     float* clipped = clipped_actions_.data() + b * count;
                     clip_actions(out.action, count, clipped);
                     ContactTask& task = *tasks_[b];
                     // This thread's next env only: another thread may be resetting its own.
                     const ContactTask* next =
                         prefetch && out.next_env >= 0 ? tasks_[out.next_env].get() : nullptr;
                     if (next != nullptr) {
                       // The next task's own members (the world's pointers, body indices).
                       for (int line = 0; line < 4; ++line) {
                         __builtin_prefetch(reinterpret_cast<const char*>(next) + 64 * line, 0, 2);
                       }
                     }
                     task.world().set_prefetched_while_stepping(next ? &next->world() : nullptr);
                     *out.reward = task.reward();
                     task.write_cost(out.cost);
                     task.step(clipped);
                     ++steps_[b];
                     *out.done = steps_[b] >= spec_.max_steps;
                     write_graph_rows(b, out.graph);
                   });
}

torch::Tensor ContactVecEnv::cost() const {
  return batch_costs(pool_, spec_, num_envs(),
                     [&](int64_t b, float* rows) { tasks_[b]->write_cost(rows); });
}

torch::Tensor ContactVecEnv::goal_rate(GoalRadius) const {
  return batch_goal_rates(pool_, num_envs(),
                          [&](int64_t b) { return tasks_[b]->at_goal() ? 1.0 : 0.0; });
}

Frame ContactVecEnv::render_frame(int env_index) const {
  check_env_index(env_index, num_envs());
  RenderScene scene = tasks_[env_index]->render();
  scene.text_top_left += "  step " + std::to_string(steps_[env_index]);
  return render_scene(scene);
}

}  // namespace smarl::envs::contact
