// The three networks at the LidarSpread sizes of spec/algos.md §5: parameter counts, FLOP counts,
// sequence evaluation against single steps, DGPPO's Vh carry, and CPU/CUDA agreement.
#include <gtest/gtest.h>

#include "core/rng.h"
#include "models/agent_value_net.h"
#include "models/flop_counter.h"
#include "models/global_value_net.h"
#include "models/policy.h"
#include "tests/models/test_graphs.h"

namespace smarl::models {
namespace {

using testing::count_parameters;
using testing::lidar_spread_shape;
using testing::random_graph;

const GraphDims kLidar{7, 4};

double max_abs_diff(const torch::Tensor& a, const torch::Tensor& b) {
  return (a - b).abs().max().item<double>();
}

RnnConfig no_rnn() {
  RnnConfig config;
  config.enabled = false;
  return config;
}

TEST(Networks, ParameterCountsMatchTheReference) {
  PolicyConfig actor;
  EXPECT_EQ(count_parameters(*TanhGaussianPolicy(actor, PolicyDims{kLidar, 2})), 62660);
  actor.rnn = no_rnn();
  EXPECT_EQ(count_parameters(*TanhGaussianPolicy(actor, PolicyDims{kLidar, 2})), 37828);
  actor.rnn = RnnConfig{};
  actor.rnn.cell = "lstm";
  EXPECT_EQ(count_parameters(*TanhGaussianPolicy(actor, PolicyDims{kLidar, 2})),
            62660 - 24832 + 33024);

  GlobalValueConfig vl;
  EXPECT_EQ(count_parameters(*GlobalValueNet(vl, kLidar)), 58305);
  vl.rnn = no_rnn();
  EXPECT_EQ(count_parameters(*GlobalValueNet(vl, kLidar)), 33473);

  AgentValueConfig vh;  // DGPPO's: one GT layer, one-layer GRU, local information
  EXPECT_EQ(count_parameters(*AgentValueNet(vh, kLidar, 2)), 39426);
  vh.rnn = no_rnn();
  EXPECT_EQ(count_parameters(*AgentValueNet(vh, kLidar, 2)), 14594);
  AgentValueConfig lagr;  // InforMARL-Lagr's: with the agent mean concatenated
  lagr.use_global_info = true;
  EXPECT_EQ(count_parameters(*AgentValueNet(lagr, kLidar, 2)), 43522);
  lagr.rnn = no_rnn();
  EXPECT_EQ(count_parameters(*AgentValueNet(lagr, kLidar, 2)), 18690);
}

// Multiply-accumulates of one LidarSpread graph (V 31, N 3, K 14, F 7, E 4), layer by layer by
// hand (models/graph_transformer.h: H heads of width d; q' = x M + c with M [F, H·F]):
// GT 7->32: q' 3·7·3·7 + logits 42·3·7 + Σα(x, e, 1) 42·3·12 + projections 3·3·12·32
//   + update 31·7·32 = 441 + 882 + 1,512 + 3,456 + 6,944 = 13,235;
// GT 32->64 (last, agents only): 3·32·3·32 + 42·3·32 + 42·3·37 + 3·3·37·64 + 3·32·64
//   = 9,216 + 4,032 + 4,662 + 21,312 + 6,144 = 45,366;
// head 3·8,192; GRU 3·24,576; tail 3·(4,096 + 256).
TEST(Networks, MacCountsByHand) {
  const auto shape = lidar_spread_shape(1);
  EXPECT_EQ(TanhGaussianPolicy(PolicyConfig{}, PolicyDims{kLidar, 2})->macs(shape),
            13235 + 45366 + 24576 + 73728 + 13056);
  EXPECT_EQ(GlobalValueNet(GlobalValueConfig{}, kLidar)->macs(shape),
            13235 + 45366 + 8192 + 24576 + 64);
  // GT 7->64 (last): 3·7·3·7 + 42·3·7 + 42·3·12 + 3·3·12·64 + 3·7·64 = 11,091.
  EXPECT_EQ(AgentValueNet(AgentValueConfig{}, kLidar, 2)->macs(shape), 11091 + 24576 + 73728 + 384);
}

// Each network pass adds its graphs x MACs per graph (the counts above) x 2 FLOP, x 3 when
// autograd records it (forward and backward).
TEST(Networks, FlopCounterCountsEveryPassFromTheNetworksMacs) {
  const int64_t B = 5;
  const auto graph = random_graph(lidar_spread_shape(B), torch::kFloat32);
  PolicyConfig actor;
  actor.rnn = no_rnn();
  TanhGaussianPolicy policy(actor, PolicyDims{kLidar, 2});
  GlobalValueConfig critic;
  critic.rnn = no_rnn();
  GlobalValueNet vl(critic, kLidar);
  const double actor_macs = 13235 + 45366 + 24576 + 13056;
  const double vl_macs = 13235 + 45366 + 8192 + 64;
  auto generator = core::make_torch_generator(1);
  const auto state = policy->initial_state(B, 3, torch::kFloat32);
  double before = counted_flop();
  {
    torch::NoGradGuard no_grad;
    policy->sample(graph, state, generator);
  }
  EXPECT_EQ(counted_flop() - before, 2.0 * B * actor_macs);
  before = counted_flop();
  vl->forward(graph, vl->initial_state(B, torch::kFloat32)).value.sum().backward();
  EXPECT_EQ(counted_flop() - before, 3.0 * 2.0 * B * vl_macs);
}

core::GraphBatch sequence_graphs(int64_t steps, int64_t envs, torch::Dtype dtype) {
  return random_graph(lidar_spread_shape(steps * envs), dtype);
}

core::GraphBatch step_graphs(const core::GraphBatch& g, int64_t t, int64_t envs) {
  return g.slice_envs(t * envs, (t + 1) * envs);
}

TEST(Networks, PolicySequenceEqualsSingleSteps) {
  torch::manual_seed(31);
  const int64_t T = 16, B = 2, N = 3;
  TanhGaussianPolicy policy(PolicyConfig{}, PolicyDims{kLidar, 2});
  policy->to(torch::kFloat64);
  const auto graphs = sequence_graphs(T, B, torch::kFloat64);
  const auto actions = torch::rand({T, B, N, 2}, torch::kFloat64) * 1.8 - 0.9;
  auto state = torch::randn({B, N, 1, 1, 64}, torch::kFloat64) * 0.3;
  const auto seq = policy->evaluate_sequence(graphs, T, actions, state);
  ASSERT_EQ(seq.log_prob.sizes(), (std::vector<int64_t>{T, B, N}));
  for (int64_t t = 0; t < T; ++t) {
    const auto step = policy->evaluate(step_graphs(graphs, t, B), state, actions[t]);
    EXPECT_LT(max_abs_diff(seq.log_prob[t], step.log_prob), 1e-10) << t;
    EXPECT_LT(max_abs_diff(seq.entropy[t], step.entropy), 1e-10) << t;
    state = step.rnn_state;
  }
  EXPECT_LT(max_abs_diff(seq.rnn_state, state), 1e-10);
  EXPECT_LT(max_abs_diff(policy->next_state(step_graphs(graphs, 0, B), seq.rnn_state),
                         policy->distribution(step_graphs(graphs, 0, B), seq.rnn_state).rnn_state),
            1e-12);
}

TEST(Networks, ValueSequencesEqualSingleSteps) {
  torch::manual_seed(32);
  const int64_t T = 16, B = 2, N = 3;
  const auto graphs = sequence_graphs(T, B, torch::kFloat64);
  GlobalValueNet vl(GlobalValueConfig{}, kLidar);
  vl->to(torch::kFloat64);
  auto vl_state = vl->initial_state(B, torch::kFloat64);
  const auto vl_seq = vl->evaluate_sequence(graphs, T, vl_state);
  ASSERT_EQ(vl_seq.value.sizes(), (std::vector<int64_t>{T, B}));
  AgentValueConfig lagr;
  lagr.use_global_info = true;
  lagr.rnn.cell = "lstm";
  AgentValueNet vh(lagr, kLidar, 2);
  vh->to(torch::kFloat64);
  auto vh_state = vh->initial_state(B, N, torch::kFloat64);
  const auto vh_seq = vh->evaluate_sequence(graphs, T, vh_state);
  ASSERT_EQ(vh_seq.value.sizes(), (std::vector<int64_t>{T, B, N, 2}));
  for (int64_t t = 0; t < T; ++t) {
    const auto g = step_graphs(graphs, t, B);
    const auto l = vl->forward(g, vl_state);
    const auto h = vh->forward(g, vh_state);
    EXPECT_LT(max_abs_diff(vl_seq.value[t], l.value), 1e-10) << t;
    EXPECT_LT(max_abs_diff(vh_seq.value[t], h.value), 1e-10) << t;
    vl_state = l.rnn_state;
    vh_state = h.rnn_state;
  }
}

// DGPPO's Vh takes the actor's layer-0 hidden state as its GRU carry.
TEST(Networks, AgentValueWithActorCarry) {
  torch::manual_seed(33);
  const int64_t B = 4, N = 3;
  AgentValueNet vh(AgentValueConfig{}, kLidar, 2);
  const auto g = random_graph(lidar_spread_shape(B), torch::kFloat32);
  PolicyConfig lstm_actor;
  lstm_actor.rnn.cell = "lstm";
  lstm_actor.rnn.layers = 2;
  const auto actor_state = torch::randn({B, N, 2, 2, 64});
  const auto carry = AgentValueNetImpl::actor_carry(actor_state);
  EXPECT_TRUE(torch::equal(carry, actor_state.select(2, 0).select(2, 0)));  // layer 0, c
  const auto with_carry = vh->forward_with_carry(g, carry).value;
  ASSERT_EQ(with_carry.sizes(), (std::vector<int64_t>{B, N, 2}));
  const auto own = vh->forward(g, carry.view({B, N, 1, 1, 64})).value;
  EXPECT_LT(max_abs_diff(with_carry, own), 1e-6);
  EXPECT_GT(max_abs_diff(with_carry, vh->forward_with_carry(g, torch::zeros_like(carry)).value),
            1e-4);
  AgentValueConfig two_layers;
  two_layers.rnn.layers = 2;
  EXPECT_THROW(AgentValueNet(two_layers, kLidar, 2)->forward_with_carry(g, carry),
               core::InternalError);
}

// A network trained on 3 agents runs on graphs with more agents (DESIGN §1: deploy on more).
TEST(Networks, RunOnMoreAgents) {
  torch::manual_seed(34);
  TanhGaussianPolicy policy(PolicyConfig{}, PolicyDims{kLidar, 2});
  const core::GraphShape big{2, 8 * 10 + 1, 8, 20, 7, 4};
  const auto g = random_graph(big, torch::kFloat32);
  auto gen = core::make_torch_generator(1);
  const auto out = policy->sample(g, policy->initial_state(2, 8), gen);
  EXPECT_EQ(out.action.sizes(), (std::vector<int64_t>{2, 8, 2}));
  EXPECT_TRUE(torch::isfinite(out.log_prob).all().item<bool>());
}

// On a CUDA build with a GPU the three networks give the CPU's numbers; skipped elsewhere.
TEST(Networks, CudaMatchesCpu) {
  if (!torch::cuda::is_available()) GTEST_SKIP() << "no CUDA device";
  torch::manual_seed(35);
  const torch::Device cuda(torch::kCUDA);
  const int64_t B = 8, N = 3;
  const auto g = random_graph(lidar_spread_shape(B), torch::kFloat32);
  const auto gc = g.to(cuda);
  TanhGaussianPolicy policy(PolicyConfig{}, PolicyDims{kLidar, 2});
  GlobalValueNet vl(GlobalValueConfig{}, kLidar);
  AgentValueNet vh(AgentValueConfig{}, kLidar, 2);
  const auto state = policy->initial_state(B, N);
  auto gen_cpu = core::make_torch_generator(5), gen_for_cuda = core::make_torch_generator(5);
  const auto cpu = policy->sample(g, state, gen_cpu);
  const auto vl_cpu = vl->forward(g, vl->initial_state(B)).value;
  const auto vh_cpu =
      vh->forward_with_carry(g, AgentValueNetImpl::actor_carry(cpu.rnn_state)).value;
  policy->to(cuda);
  vl->to(cuda);
  vh->to(cuda);
  const auto gpu = policy->sample(gc, state.to(cuda), gen_for_cuda);
  EXPECT_TRUE(gpu.action.is_cuda());
  EXPECT_LT(max_abs_diff(gpu.action.cpu(), cpu.action), 1e-4);
  EXPECT_LT(max_abs_diff(gpu.log_prob.cpu(), cpu.log_prob), 1e-3);
  EXPECT_LT(
      max_abs_diff(vl->forward(gc, vl->initial_state(B, torch::Device(cuda))).value.cpu(), vl_cpu),
      1e-4);
  EXPECT_LT(
      max_abs_diff(
          vh->forward_with_carry(gc, AgentValueNetImpl::actor_carry(gpu.rnn_state)).value.cpu(),
          vh_cpu),
      1e-4);
}

}  // namespace
}  // namespace smarl::models
