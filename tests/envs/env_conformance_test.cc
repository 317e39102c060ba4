// The VecEnv contract, checked on every registered env with its default config.
#include <gtest/gtest.h>

#include <torch/torch.h>

#include <algorithm>
#include <mutex>
#include <utility>

#include "core/thread_pool.h"
#include "envs/batch_buffers.h"
#include "envs/builtin_envs.h"

namespace smarl::envs {
namespace {

EnvRegistry builtin_registry() {
  EnvRegistry registry("env");
  register_builtin_envs(registry);
  return registry;
}

std::unique_ptr<VecEnv> make(const std::string& id, int num_envs, int num_threads) {
  const EnvRegistry registry = builtin_registry();
  const EnvEntry& entry = registry.get(id);
  return entry.make(entry.defaults(), EnvBuildOptions{num_envs, num_threads});
}

std::vector<uint64_t> seeds_from(uint64_t first, int count) {
  std::vector<uint64_t> seeds;
  for (int i = 0; i < count; ++i) seeds.push_back(first + 1000 * i);
  return seeds;
}

// Uniform actions in [-scale, scale], [B,N,A].
std::vector<torch::Tensor> random_actions(const EnvSpec& spec, int num_envs, int steps,
                                          double scale, uint64_t seed) {
  torch::manual_seed(seed);
  std::vector<torch::Tensor> out;
  for (int t = 0; t < steps; ++t) {
    out.push_back((torch::rand({num_envs, spec.num_agents, spec.action_dim}) * 2 - 1) * scale);
  }
  return out;
}

struct Rollout {
  std::vector<core::GraphBatch> graphs;  // reset graph, then one per step
  std::vector<torch::Tensor> rewards, costs, dones;
};

Rollout roll(VecEnv& env, const std::vector<uint64_t>& seeds,
             const std::vector<torch::Tensor>& actions) {
  Rollout r;
  r.graphs.push_back(env.reset(seeds));
  for (const auto& a : actions) {
    StepResult step = env.step(a);
    r.graphs.push_back(step.graph);
    r.rewards.push_back(step.reward);
    r.costs.push_back(step.cost);
    r.dones.push_back(step.done);
  }
  return r;
}

bool same_graph(const core::GraphBatch& a, const core::GraphBatch& b) {
  return torch::equal(a.nodes, b.nodes) && torch::equal(a.node_type, b.node_type) &&
         torch::equal(a.senders, b.senders) && torch::equal(a.edges, b.edges) &&
         torch::equal(a.mask, b.mask);
}

void expect_same_rollout(const Rollout& a, const Rollout& b) {
  ASSERT_EQ(a.graphs.size(), b.graphs.size());
  for (size_t t = 0; t < a.graphs.size(); ++t) {
    EXPECT_TRUE(same_graph(a.graphs[t], b.graphs[t])) << "graph " << t;
  }
  for (size_t t = 0; t < a.rewards.size(); ++t) {
    EXPECT_TRUE(torch::equal(a.rewards[t], b.rewards[t])) << "reward " << t;
    EXPECT_TRUE(torch::equal(a.costs[t], b.costs[t])) << "cost " << t;
    EXPECT_TRUE(torch::equal(a.dones[t], b.dones[t])) << "done " << t;
  }
}

void expect_graph_matches_spec(const core::GraphBatch& g, const EnvSpec& spec, int num_envs) {
  const int64_t b = num_envs, v = spec.num_nodes, n = spec.num_agents, k = spec.num_slots;
  EXPECT_EQ(g.nodes.sizes(), torch::IntArrayRef({b, v, spec.node_dim}));
  EXPECT_EQ(g.node_type.sizes(), torch::IntArrayRef({b, v}));
  EXPECT_EQ(g.senders.sizes(), torch::IntArrayRef({b, n, k}));
  EXPECT_EQ(g.edges.sizes(), torch::IntArrayRef({b, n, k, spec.edge_dim}));
  EXPECT_EQ(g.mask.sizes(), torch::IntArrayRef({b, n, k}));
  EXPECT_EQ(g.nodes.scalar_type(), torch::kFloat32);
  EXPECT_EQ(g.edges.scalar_type(), torch::kFloat32);
  EXPECT_EQ(g.node_type.scalar_type(), torch::kInt64);
  EXPECT_EQ(g.senders.scalar_type(), torch::kInt64);
  EXPECT_EQ(g.mask.scalar_type(), torch::kBool);
  EXPECT_NO_THROW(g.validate());  // finite features, senders in range, agents first
}

class EnvConformance : public ::testing::TestWithParam<std::string> {};

TEST_P(EnvConformance, ShapesDtypesAndFiniteValuesAfterResetAndTwentySteps) {
  constexpr int kEnvs = 3;
  auto env = make(GetParam(), kEnvs, 1);
  const EnvSpec spec = env->spec();
  EXPECT_EQ(spec.id, GetParam());
  EXPECT_EQ(env->num_envs(), kEnvs);
  EXPECT_EQ(static_cast<int>(spec.cost_names.size()), spec.num_costs);
  EXPECT_GT(spec.dt, 0.0f);
  EXPECT_GT(spec.max_steps, 0);
  expect_graph_matches_spec(env->reset(seeds_from(1, kEnvs)), spec, kEnvs);
  EXPECT_EQ(env->cost().sizes(), torch::IntArrayRef({kEnvs, spec.num_agents, spec.num_costs}));
  for (const auto& a : random_actions(spec, kEnvs, 20, 1.0, 5)) {
    const torch::Tensor cost_before = env->cost();
    StepResult r = env->step(a);
    expect_graph_matches_spec(r.graph, spec, kEnvs);
    ASSERT_EQ(r.reward.sizes(), torch::IntArrayRef({kEnvs}));
    ASSERT_EQ(r.cost.sizes(), torch::IntArrayRef({kEnvs, spec.num_agents, spec.num_costs}));
    ASSERT_EQ(r.done.sizes(), torch::IntArrayRef({kEnvs}));
    EXPECT_EQ(r.reward.scalar_type(), torch::kFloat32);
    EXPECT_EQ(r.cost.scalar_type(), torch::kFloat32);
    EXPECT_EQ(r.done.scalar_type(), torch::kBool);
    EXPECT_TRUE(torch::isfinite(r.reward).all().item<bool>());
    EXPECT_TRUE(torch::isfinite(r.cost).all().item<bool>());
    EXPECT_LE(r.reward.max().item<float>(), 0.0f);  // a negative cost in every reference env
    // The step reports the cost of the pre-step state.
    EXPECT_TRUE(torch::equal(r.cost, cost_before));
    // The goal rate of the new state: one share in [0, 1] per env.
    const torch::Tensor goal_rate = env->goal_rate(envs::GoalRadius::kReward);
    ASSERT_EQ(goal_rate.sizes(), torch::IntArrayRef({kEnvs}));
    EXPECT_EQ(goal_rate.scalar_type(), torch::kFloat64);
    EXPECT_TRUE(goal_rate.ge(0.0).all().item<bool>());
    EXPECT_TRUE(goal_rate.le(1.0).all().item<bool>());
  }
}

TEST_P(EnvConformance, ActionsOutsideTheBoxAreClipped) {
  constexpr int kEnvs = 2;
  auto wild = make(GetParam(), kEnvs, 1);
  auto tame = make(GetParam(), kEnvs, 1);
  const auto actions = random_actions(wild->spec(), kEnvs, 20, 3.0, 9);
  std::vector<torch::Tensor> clipped;
  for (const auto& a : actions) clipped.push_back(a.clamp(-1.0, 1.0));
  ASSERT_GT(actions[0].abs().max().item<float>(), 1.5f);
  expect_same_rollout(roll(*wild, seeds_from(3, kEnvs), actions),
                      roll(*tame, seeds_from(3, kEnvs), clipped));
}

TEST_P(EnvConformance, SameSeedGivesBitwiseTheSameRollout) {
  constexpr int kEnvs = 2;
  auto a = make(GetParam(), kEnvs, 1);
  auto b = make(GetParam(), kEnvs, 1);
  const auto actions = random_actions(a->spec(), kEnvs, 20, 1.0, 11);
  expect_same_rollout(roll(*a, seeds_from(42, kEnvs), actions),
                      roll(*b, seeds_from(42, kEnvs), actions));
}

TEST_P(EnvConformance, DifferentSeedGivesADifferentRollout) {
  constexpr int kEnvs = 2;
  auto env = make(GetParam(), kEnvs, 1);
  const auto actions = random_actions(env->spec(), kEnvs, 5, 1.0, 13);
  const Rollout a = roll(*env, seeds_from(42, kEnvs), actions);
  const Rollout b = roll(*env, seeds_from(43, kEnvs), actions);
  for (int64_t i = 0; i < kEnvs; ++i) {
    EXPECT_FALSE(torch::equal(a.graphs[0].nodes[i], b.graphs[0].nodes[i])) << "env " << i;
    EXPECT_FALSE(torch::equal(a.graphs.back().nodes[i], b.graphs.back().nodes[i])) << "env " << i;
  }
  // Envs of one batch with different seeds differ too.
  EXPECT_FALSE(torch::equal(a.graphs[0].nodes[0], a.graphs[0].nodes[1]));
}

TEST_P(EnvConformance, ThreadCountDoesNotChangeAnyBit) {
  constexpr int kEnvs = 5;
  auto one = make(GetParam(), kEnvs, 1);
  auto two = make(GetParam(), kEnvs, 2);
  const auto actions = random_actions(one->spec(), kEnvs, 20, 1.0, 17);
  expect_same_rollout(roll(*one, seeds_from(7, kEnvs), actions),
                      roll(*two, seeds_from(7, kEnvs), actions));
}

TEST_P(EnvConformance, RenderFrameIsAnRgbImage) {
  auto env = make(GetParam(), 1, 1);
  env->reset({5});
  const Frame frame = env->render_frame(0);
  ASSERT_GT(frame.width, 0);
  ASSERT_GT(frame.height, 0);
  EXPECT_EQ(frame.rgb.size(), static_cast<size_t>(frame.width) * frame.height * 3);
}

INSTANTIATE_TEST_SUITE_P(AllRegisteredEnvs, EnvConformance,
                         ::testing::ValuesIn(builtin_registry().ids()),
                         [](const auto& info) { return info.param; });

// step_envs tells each env which env its thread steps next: the next one of the same block, none
// at a block's end (so an env may prefetch it without touching another thread's envs).
TEST(StepEnvs, NamesTheNextEnvOfTheSameThreadBlock) {
  const EnvSpec spec = make("MPESpread", 1, 1)->spec();
  const int64_t num_envs = 7;
  core::ThreadPool pool(2);
  const std::vector<int64_t> node_types(spec.num_nodes, 0);
  std::mutex mutex;
  std::vector<std::pair<int64_t, int64_t>> seen;  // (env, next)
  step_envs(pool, spec, num_envs, torch::zeros({num_envs, spec.num_agents, spec.action_dim}),
            node_types, [&](int64_t b, const EnvStepRows& rows) {
              const std::lock_guard<std::mutex> lock(mutex);
              seen.emplace_back(b, rows.next_env);
            });
  std::sort(seen.begin(), seen.end());
  ASSERT_EQ(seen.size(), 7u);
  // Blocks of 7 envs over 2 workers, as ThreadPool::block splits them.
  const auto first = core::ThreadPool::block(num_envs, 2, 0);
  for (int64_t b = 0; b < num_envs; ++b) {
    EXPECT_EQ(seen[b].first, b);
    const bool block_end = b + 1 == first.second || b + 1 == num_envs;
    EXPECT_EQ(seen[b].second, block_end ? -1 : b + 1) << "env " << b;
  }
}

}  // namespace
}  // namespace smarl::envs
