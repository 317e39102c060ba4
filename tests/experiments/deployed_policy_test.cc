// The deployment API: a run folder's checkpoint loaded without the trainer acts exactly as the
// trained algorithm's evaluation policy (recurrent state included), and every bad input — wrong
// feature sizes, a changed batch without reset(), damaged or undescribed checkpoints, a folder
// that is no run — is a clear error.
#include "experiments/deployed_policy.h"

#include <unistd.h>

#include <filesystem>
#include <numeric>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/errors.h"
#include "core/rng.h"
#include "core/atomic_file.h"
#include "experiments/checkpoint_manifest.h"
#include "experiments/policy_export.h"
#include "experiments/run_folder.h"
#include "experiments/trainer.h"
#include "models/policy_description.h"
#include "tests/testing/test_dir.h"

namespace smarl::experiments {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

class DeployedPolicyTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    root_ = new fs::path(fs::temp_directory_path() /
                         ("smarl_deployed_policy_test_" + std::to_string(::getpid())));
    fs::remove_all(*root_);
    registries_ = new Registries(make_builtin_registries());
    // The RNN is on (the algorithm default), so the carried state matters.
    core::Json doc = core::Json::parse(R"({
      "name": "deploy",
      "env": {"id": "LidarSpread", "num_agents": 2, "num_obstacles": 1, "max_steps": 16},
      "algo": {"id": "dgppo", "batch_size": 32, "rnn_step": 8},
      "train": {"iterations": 2, "num_envs": 2, "eval_every": 2, "eval_episodes": 2,
                "save_every": 1, "seed": 5, "num_threads": 1}})");
    doc["train"]["runs_dir"] = (*root_ / "runs").string();
    std::ostringstream log;
    run_ = new std::string(
        train(parse_experiment(doc, *registries_), *registries_, TrainOptions{"", false}, log)
            .run_dir);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*root_);
    delete root_;
    delete registries_;
    delete run_;
  }

  // The run's env with B scenes, reset from seeds 1..B.
  static std::unique_ptr<envs::VecEnv> make_env(int scenes, core::GraphBatch& graph) {
    const ExperimentSpec spec = load_run_spec(*run_, *registries_);
    auto env = registries_->envs.get(spec.env_id).make(spec.env_config,
                                                       envs::EnvBuildOptions{scenes, 1});
    std::vector<uint64_t> seeds(scenes);
    std::iota(seeds.begin(), seeds.end(), 1);
    graph = env->reset(seeds);
    return env;
  }

  // A copy of the run folder that a test may damage.
  static std::string copy_of_run(const std::string& name) {
    const fs::path copy = testing::fresh_test_dir("smarl_deployed_policy") / name;
    fs::copy(*run_, copy, fs::copy_options::recursive);
    return copy.string();
  }

  static fs::path* root_;
  static Registries* registries_;
  static std::string* run_;
};
fs::path* DeployedPolicyTest::root_ = nullptr;
Registries* DeployedPolicyTest::registries_ = nullptr;
std::string* DeployedPolicyTest::run_ = nullptr;

TEST_F(DeployedPolicyTest, ActsExactlyAsTheTrainedAlgorithmsEvaluationPolicy) {
  auto policy = DeployedPolicy::load(*run_);
  EXPECT_EQ(policy.checkpoint_dir(), checkpoint_dir(*run_, 2));
  ASSERT_TRUE(policy.env_id().has_value());
  EXPECT_EQ(*policy.env_id(), "LidarSpread");
  EXPECT_EQ(policy.env_config()["num_agents"], 2);
  EXPECT_FALSE(policy.env_config().contains("id"));
  EXPECT_EQ(policy.description().dims.graph.node_dim, 7);
  EXPECT_EQ(policy.description().dims.graph.edge_dim, 4);
  EXPECT_EQ(policy.description().dims.action_dim, 2);

  // The trained algorithm, built and loaded the way `smarl eval` does it.
  const ExperimentSpec spec = load_run_spec(*run_, *registries_);
  core::GraphBatch graph;
  auto env = make_env(3, graph);
  const algos::AlgoContext context{env->spec(), spec.train.iterations,
                                   static_cast<uint64_t>(spec.train.seed), torch::kCPU};
  auto algorithm = registries_->algos.get(spec.algo_id).make(spec.algo_config, context);
  algorithm->load(checkpoint_dir(*run_, 2));
  const auto eval = algorithm->eval_policy(false, core::make_torch_generator(0));
  torch::Tensor state = algorithm->initial_state(3, 2);

  policy.reset();
  torch::Tensor first_actions;
  for (int t = 0; t < 16; ++t) {
    const torch::Tensor deployed = policy.act(graph);
    const algos::PolicyStep expected = eval(graph, state);
    state = expected.rnn_state;
    ASSERT_EQ(deployed.sizes(), torch::IntArrayRef({3, 2, 2}));
    ASSERT_TRUE(torch::equal(deployed, expected.action)) << "step " << t;
    if (t == 0) first_actions = deployed.clone();
    graph = env->step(deployed).graph;
  }
  // reset() restarts the recurrence: the first graph gives the first actions again.
  core::GraphBatch again;
  make_env(3, again);
  policy.reset();
  EXPECT_TRUE(torch::equal(policy.act(again), first_actions));
}

TEST_F(DeployedPolicyTest, LoadsACheckpointFolderOrAnEarlierCheckpointToo) {
  const auto from_folder = DeployedPolicy::load(checkpoint_dir(*run_, 1));
  EXPECT_EQ(from_folder.checkpoint_dir(), checkpoint_dir(*run_, 1));
  ASSERT_TRUE(from_folder.env_id().has_value());  // the run folder two levels up
  EXPECT_EQ(*from_folder.env_id(), "LidarSpread");
  const auto earlier = DeployedPolicy::load(*run_, DeployedPolicyOptions{1});
  EXPECT_EQ(earlier.checkpoint_dir(), checkpoint_dir(*run_, 1));
  EXPECT_THAT([&] { DeployedPolicy::load(*run_, DeployedPolicyOptions{7}); },
              ::testing::ThrowsMessage<core::CheckpointError>(
                  HasSubstr("no checkpoint 7 (latest: 2)")));
}

TEST_F(DeployedPolicyTest, BadGraphsAndChangedBatchesAreClearErrors) {
  auto policy = DeployedPolicy::load(*run_);
  core::GraphBatch graph;
  make_env(2, graph);
  core::GraphBatch narrow = graph;
  narrow.nodes = graph.nodes.narrow(2, 0, 6).contiguous();
  EXPECT_THAT([&] { policy.act(narrow); },
              ::testing::ThrowsMessage<core::Error>(HasSubstr("node features of size 7")));
  core::GraphBatch out_of_range = graph.clone();
  out_of_range.senders.fill_(graph.num_nodes());
  EXPECT_THAT([&] { policy.act(out_of_range); },
              ::testing::ThrowsMessage<core::Error>(HasSubstr("invalid graph")));
  policy.act(graph);
  core::GraphBatch three;
  make_env(3, three);
  EXPECT_THAT([&] { policy.act(three); },
              ::testing::ThrowsMessage<core::Error>(HasSubstr("call reset()")));
  policy.reset();
  EXPECT_EQ(policy.act(three).size(0), 3);
}

TEST_F(DeployedPolicyTest, DamagedUndescribedOrForeignFoldersAreRefused) {
  const std::string run = copy_of_run("damaged");
  // The newest checkpoint's actor truncated: the manifest catches it and load falls back to 1.
  fs::resize_file(checkpoint_dir(run, 2) + "/actor.pt", 100);
  EXPECT_EQ(DeployedPolicy::load(run).checkpoint_dir(), checkpoint_dir(run, 1));
  EXPECT_THAT([&] { DeployedPolicy::load(run, DeployedPolicyOptions{2}); },
              ::testing::ThrowsMessage<core::CheckpointError>(HasSubstr("is damaged (actor.pt")));
  EXPECT_THAT([&] { DeployedPolicy::load(checkpoint_dir(run, 2)); },
              ::testing::ThrowsMessage<core::CheckpointError>(HasSubstr("damaged")));
  // A checkpoint without policy.json (and without a manifest that would list it).
  fs::remove(checkpoint_dir(run, 1) + "/manifest.json");
  fs::remove(checkpoint_dir(run, 1) + "/" + models::kPolicyDescriptionFile);
  EXPECT_THAT([&] { DeployedPolicy::load(run, DeployedPolicyOptions{1}); },
              ::testing::ThrowsMessage<core::CheckpointError>(HasSubstr("no policy.json")));
  EXPECT_THAT([&] { DeployedPolicy::load((*root_).string()); },
              ::testing::ThrowsMessage<core::CheckpointError>(
                  HasSubstr("neither a run folder")));
}

TEST_F(DeployedPolicyTest, ExportDescribesCheckpointsFromBeforeDescriptions) {
  const std::string run = copy_of_run("old");
  const std::string original =
      core::read_file(checkpoint_dir(run, 1) + "/" + models::kPolicyDescriptionFile);
  // Every checkpoint (0: before training, 1, 2) as an older smarl wrote it: no policy.json, a
  // manifest without it.
  ASSERT_EQ(checkpoints_newest_first(run), (std::vector<int64_t>{2, 1, 0}));
  for (const int64_t k : {0, 1, 2}) {
    fs::remove(checkpoint_dir(run, k) + "/" + models::kPolicyDescriptionFile);
    write_checkpoint_manifest(checkpoint_dir(run, k));
  }
  EXPECT_THROW(DeployedPolicy::load(run), core::CheckpointError);
  const auto only_one = export_policy_descriptions(run, 1, *registries_);
  EXPECT_EQ(only_one.written, (std::vector<int64_t>{1}));
  EXPECT_EQ(core::read_file(checkpoint_dir(run, 1) + "/" + models::kPolicyDescriptionFile),
            original);  // the same description the trainer writes
  const auto all = export_policy_descriptions(run, -1, *registries_);
  EXPECT_EQ(all.written, (std::vector<int64_t>{2, 0}));
  EXPECT_EQ(all.present, (std::vector<int64_t>{1}));
  EXPECT_FALSE(checkpoint_damage(checkpoint_dir(run, 2)).has_value());
  EXPECT_EQ(DeployedPolicy::load(run).checkpoint_dir(), checkpoint_dir(run, 2));
  EXPECT_THAT([&] { export_policy_descriptions(run, 9, *registries_); },
              ::testing::ThrowsMessage<core::CheckpointError>(HasSubstr("no checkpoint 9")));
}

}  // namespace
}  // namespace smarl::experiments
