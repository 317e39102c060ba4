// What a cluster does to a run, through the built binary: SIGKILL at 20 random moments (start-up,
// collection, update, evaluation, checkpoint and metrics writes alike: 2-7% of an uninterrupted
// run's wall time after a start, so that 20 kills fall inside the training on a slow or a fast
// machine alike), each followed by `smarl train --resume`; the finished
// run equals one that was never killed, on every metrics value and every network parameter.
#include <signal.h>

#include <chrono>
#include <filesystem>
#include <random>
#include <thread>

#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/metrics.h"
#include "experiments/child_process.h"
#include "experiments/run_folder.h"
#include "experiments/trainer.h"
#include "tests/experiments/checkpoint_parameters.h"
#include "tests/testing/test_dir.h"
#include "tests/testing/test_paths.h"

namespace smarl::experiments {
namespace {

namespace fs = std::filesystem;

// The only run folder under `runs` (empty while the first start has not created it).
std::string only_run(const fs::path& runs) {
  if (!fs::exists(runs)) return "";
  for (const auto& entry : fs::recursive_directory_iterator(runs)) {
    if (entry.path().filename() == "resolved_config.json") return entry.path().parent_path();
  }
  return "";
}

std::vector<torch::Tensor> final_parameters(const std::string& run_dir, int64_t iteration,
                                            const Registries& registries) {
  return testing::checkpoint_parameters(checkpoint_dir(run_dir, iteration), registries,
                                        load_run_spec(run_dir, registries));
}

TEST(Faults, TwentyRandomKillsAndResumesEndBitwiseLikeAnUninterruptedRun) {
  const auto dir = testing::fresh_test_dir("smarl_fault_test");
  const auto registries = make_builtin_registries();
  const auto write_experiment = [&](const std::string& name) {
    core::Json doc = core::Json::parse(R"({
      "name": "faults",
      "env": {"id": "LidarSpread", "num_agents": 2, "num_obstacles": 1, "max_steps": 16},
      "algo": {"id": "dgppo", "batch_size": 32, "rnn_step": 8},
      "train": {"iterations": 100, "num_envs": 2, "eval_every": 3, "eval_episodes": 2,
                "save_every": 2, "seed": 5, "num_threads": 1}})");
    doc["train"]["runs_dir"] = (dir / name).string();
    const std::string file = (dir / (name + ".json")).string();
    core::write_file_atomic(file, doc.dump(2));
    return file;
  };
  const std::string smarl = testing::kSmarlBinary;
  ChildSpec whole;
  whole.argv = {smarl, "train", write_experiment("whole"), "--no-progress"};
  whole.log_file = (dir / "whole.log").string();
  const auto started = std::chrono::steady_clock::now();
  ASSERT_EQ(run_child(whole).exit_code, 0) << core::read_file(whole.log_file);
  const double whole_ms =
      std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - started).count();
  const std::string reference = only_run(dir / "whole");

  const std::string file = write_experiment("killed");
  std::mt19937 random(2026);
  std::uniform_real_distribution<double> delay_ms(0.02 * whole_ms, 0.07 * whole_ms);
  int kills = 0, starts = 0, kills_in_training = 0;
  std::string run;
  for (;;) {
    ChildSpec child;
    child.argv = run.empty()
                     ? std::vector<std::string>{smarl, "train", file, "--no-progress"}
                     : std::vector<std::string>{smarl, "train", "--resume", run, "--no-progress"};
    child.log_file = (dir / "killed.log").string();
    const pid_t pid = start_child(child);
    ++starts;
    if (kills < 20) {
      std::this_thread::sleep_for(std::chrono::duration<double, std::milli>(delay_ms(random)));
      if (run.empty() || !run_finished(run)) ++kills_in_training;
      ::kill(pid, SIGKILL);
    }
    const ChildExit exit = wait_child(pid);
    if (run.empty()) run = only_run(dir / "killed");
    if (exit.signal == SIGKILL) {
      ++kills;
      // Killed before its run folder was complete: the next start is a fresh one.
      if (run.empty()) fs::remove_all(dir / "killed");
      continue;
    }
    ASSERT_EQ(exit.exit_code, 0) << core::read_file(child.log_file);
    if (kills >= 20) break;  // finished before the kill: start it again to reach 20 kills
  }
  ASSERT_FALSE(run.empty());
  EXPECT_EQ(kills, 20);
  EXPECT_TRUE(run_finished(run));
  // Writes that a kill interrupted leave temporaries; the resumes removed them.
  for (const fs::path& folder : {fs::path(run), fs::path(run) / "checkpoints"}) {
    for (const auto& entry : fs::directory_iterator(folder)) {
      EXPECT_EQ(entry.path().filename().string().find(".tmp."), std::string::npos) << entry.path();
    }
  }
  const auto rows_a = core::read_jsonl_metrics(reference + "/metrics.jsonl");
  const auto rows_b = core::read_jsonl_metrics(run + "/metrics.jsonl");
  ASSERT_EQ(rows_a.size(), 101u);
  ASSERT_EQ(rows_b.size(), rows_a.size());
  int compared = 0;
  for (size_t i = 0; i < rows_a.size(); ++i) {
    for (const auto& [key, value] : rows_a[i].items()) {
      if (key.rfind("time/", 0) == 0 || key == "wall_time" || key == "compute/gflops") continue;
      ASSERT_TRUE(rows_b[i].has(key)) << key << " " << i;
      EXPECT_EQ(rows_b[i].get(key), value) << key << " row " << i;
      ++compared;
    }
  }
  EXPECT_GT(compared, 1000);
  const auto params_a = final_parameters(reference, 100, registries);
  const auto params_b = final_parameters(run, 100, registries);
  ASSERT_EQ(params_a.size(), params_b.size());
  for (size_t i = 0; i < params_a.size(); ++i) {
    EXPECT_TRUE(torch::equal(params_a[i], params_b[i])) << i;
  }
  // (20 kills at 4.5% of the whole run's time on average let it train < 90% of its iterations.)
  EXPECT_GE(kills_in_training, 15);
  std::cout << "faults: " << kills << " kills (" << kills_in_training
            << " before the run had finished) over " << starts << " starts\n";
  fs::remove_all(dir);
}

}  // namespace
}  // namespace smarl::experiments
