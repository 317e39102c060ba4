// DGPPO measurably learns a task whose optimum depends on the state: one LidarTarget agent must
// steer its double integrator to its own goal, so the right acceleration differs in every episode
// and at every step. A data-alignment bug between graphs, actions and advantages, or a sign error,
// leaves the deterministic policy no better than the untrained one (which barely moves). The
// trainer's own metrics file is the evidence: the final evaluation (16 fixed episodes) must beat
// the iteration-0 evaluation of the untrained policy by a margin. (There is nothing to collide with
// here, so the safe-rate assertion is a consistency check, not a safety result.)
#include <filesystem>
#include <sstream>

#include <gtest/gtest.h>

#include "core/metrics.h"
#include "experiments/trainer.h"

namespace smarl::experiments {
namespace {

namespace fs = std::filesystem;

TEST(Learning, DgppoSteersASingleLidarAgentToItsGoal) {
  const fs::path root = fs::temp_directory_path() / "smarl_learning_test";
  fs::remove_all(root);
  const Registries registries = make_builtin_registries();
  // epoch_ppo 4 and gae_lambda 1: the configuration measured to learn on CPU-sized batches
  // (docs/research-notes.md); with the reference's 1 epoch and λ = 0.95 the value bootstraps are
  // too poor after a few dozen updates and the policy drifts instead. One thread: alone it takes
  // 12 s with one thread or two, but two threads beside ctest's other process took 29-34 s.
  core::Json doc = core::Json::parse(R"({
    "name": "learning",
    "env": {"id": "LidarTarget", "num_agents": 1, "num_obstacles": 0},
    "algo": {"id": "dgppo", "batch_size": 2048, "rnn_step": 16, "epoch_ppo": 4,
             "gae_lambda": 1.0},
    "train": {"iterations": 20, "num_envs": 16, "eval_every": 20, "eval_episodes": 16,
              "save_every": 20, "seed": 0, "num_threads": 1}})");
  doc["train"]["runs_dir"] = root.string();
  std::ostringstream log;
  const auto result =
      train(parse_experiment(doc, registries), registries, TrainOptions{"", false}, log);
  const auto rows = core::read_jsonl_metrics(result.run_dir + "/metrics.jsonl");
  ASSERT_GE(rows.size(), 2u);
  const auto& initial = rows.front();
  const auto& final = rows.back();
  ASSERT_TRUE(initial.has("eval/reward") && final.has("eval/reward"));
  const double before = initial.get("eval/reward"), after = final.get("eval/reward");
  // Measured (seed 0): -1.18 -> -0.65; an agent that stays where it starts scores about -1.1.
  EXPECT_GT(after, before + 0.3) << "eval reward " << before << " -> " << after;
  EXPECT_GE(final.get("eval/safe_rate"), initial.get("eval/safe_rate"));
  fs::remove_all(root);
}

}  // namespace
}  // namespace smarl::experiments
