#include "algos/rollout.h"

#include <ATen/record_function.h>
#include <c10/core/InferenceMode.h>

#include "core/errors.h"

namespace smarl::algos {

namespace {
// [T·B,...] graphs viewed as [T,B,...], rows selected on the B axis, flattened back.
torch::Tensor select_rows(const torch::Tensor& flat, int64_t T, int64_t B, const torch::Tensor& index) {
  auto sizes = flat.sizes().vec();
  std::vector<int64_t> view = {T, B};
  view.insert(view.end(), sizes.begin() + 1, sizes.end());
  auto selected = flat.view(view).index_select(1, index);
  std::vector<int64_t> back = {T * index.size(0)};
  back.insert(back.end(), sizes.begin() + 1, sizes.end());
  return selected.reshape(back);
}

core::GraphBatch select_graph_rows(const core::GraphBatch& g, int64_t T, int64_t B,
                                   const torch::Tensor& index) {
  return core::GraphBatch{select_rows(g.nodes, T, B, index), select_rows(g.node_type, T, B, index),
                          select_rows(g.senders, T, B, index), select_rows(g.edges, T, B, index),
                          select_rows(g.mask, T, B, index)};
}

torch::Tensor select_dim1(const torch::Tensor& t, const torch::Tensor& index) {
  return t.defined() ? t.index_select(1, index) : t;
}
}  // namespace

Rollout Rollout::select_envs(const torch::Tensor& env_index) const {
  const auto index = env_index.to(torch::kInt64);
  Rollout out;
  out.steps = steps;
  out.num_envs = index.size(0);
  out.graphs = select_graph_rows(graphs, steps, num_envs, index);
  out.final_graph = select_graph_rows(final_graph, 1, num_envs, index);
  out.actions = select_dim1(actions, index);
  out.rnn_states = select_dim1(rnn_states, index);
  out.rewards = select_dim1(rewards, index);
  out.costs = select_dim1(costs, index);
  out.final_costs = final_costs.defined() ? final_costs.index_select(0, index) : final_costs;
  out.log_probs = select_dim1(log_probs, index);
  return out;
}

core::GraphBatch Rollout::graph_at(int64_t t) const {
  return graphs.slice_envs(t * num_envs, (t + 1) * num_envs);
}

core::GraphBatch Rollout::graphs_with_final() const { return concat_graphs({graphs, final_graph}); }

core::GraphBatch concat_graphs(const std::vector<core::GraphBatch>& graphs) {
  std::vector<torch::Tensor> nodes, types, senders, edges, masks;
  for (const auto& g : graphs) {
    nodes.push_back(g.nodes);
    types.push_back(g.node_type);
    senders.push_back(g.senders);
    edges.push_back(g.edges);
    masks.push_back(g.mask);
  }
  return core::GraphBatch{torch::cat(nodes), torch::cat(types), torch::cat(senders),
                          torch::cat(edges), torch::cat(masks)};
}

Rollout collect_rollout(envs::VecEnv& env, const std::vector<uint64_t>& seeds,
                        const torch::Tensor& initial_state, const PolicyFn& policy,
                        const CollectOptions& options) {
  torch::NoGradGuard no_grad;
  const int64_t B = env.num_envs();
  SMARL_CHECK(static_cast<int64_t>(seeds.size()) == B,
              "collect_rollout got " << seeds.size() << " seeds for " << B << " envs");
  const int64_t T = options.steps > 0 ? options.steps : env.spec().max_steps;
  const auto shape = env.spec();
  core::GraphBatch graph = env.reset(seeds);

  Rollout r;
  r.steps = T;
  r.num_envs = B;
  const auto gs = graph.shape();
  r.graphs = core::GraphBatch::zeros({T * B, gs.num_nodes, gs.num_agents, gs.num_slots,
                                      gs.node_dim, gs.edge_dim});
  r.actions = torch::empty({T, B, shape.num_agents, shape.action_dim});
  r.rewards = torch::empty({T, B});
  r.costs = torch::empty({T, B, shape.num_agents, shape.num_costs});
  auto state_sizes = initial_state.sizes().vec();
  state_sizes.insert(state_sizes.begin(), T);
  r.rnn_states = torch::empty(state_sizes, initial_state.options().device(torch::kCPU));

  torch::Tensor state = initial_state;
  for (int64_t t = 0; t < T; ++t) {
    if (options.observer) options.observer(env, t);
    auto slot = r.graph_at(t);
    slot.nodes.copy_(graph.nodes);
    slot.node_type.copy_(graph.node_type);
    slot.senders.copy_(graph.senders);
    slot.edges.copy_(graph.edges);
    slot.mask.copy_(graph.mask);
    PolicyStep step = [&] {
      RECORD_USER_SCOPE("smarl/rollout_policy");
      // No op of a step's ~250 needs autograd's bookkeeping (version counters, view tracking):
      // inference mode skips it. Its outputs are only read (copied into the rollout, stepped
      // with), which inference tensors allow outside the mode.
      c10::InferenceMode inference;
      return policy(graph, state);
    }();
    const auto action = step.action.to(torch::kCPU);
    if (options.stored_state == StoredState::kPreStep) {
      r.rnn_states[t].copy_(state);
    } else {
      r.rnn_states[t].copy_(step.rnn_state);
    }
    if (step.log_prob.defined()) {
      if (!r.log_probs.defined()) r.log_probs = torch::empty({T, B, shape.num_agents});
      r.log_probs[t].copy_(step.log_prob);
    }
    envs::StepResult result = [&] {
      RECORD_USER_SCOPE("smarl/env_step");
      return env.step(action);
    }();
    r.actions[t].copy_(action);
    r.rewards[t].copy_(result.reward);
    r.costs[t].copy_(result.cost);
    graph = result.graph;
    state = step.rnn_state;
  }
  if (options.observer) options.observer(env, T);
  r.final_graph = graph.clone();
  r.final_costs = env.cost().clone();
  return r;
}

}  // namespace smarl::algos
