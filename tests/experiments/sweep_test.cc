// smarl sweep: the plan of a grid (values, labels, thread budget) and, through the built binary, a
// sweep that is interrupted and resumed without rerunning its finished runs, and job-array tasks
// that run side by side on one sweep folder.
#include "experiments/sweep_runner.h"

#include <signal.h>

#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/file_lock.h"
#include "core/metrics.h"
#include "core/thread_pool.h"
#include "experiments/child_process.h"
#include "experiments/run_folder.h"
#include "experiments/sweep_state.h"
#include "tests/experiments/smarl_process.h"
#include "tests/testing/test_dir.h"

namespace smarl::experiments {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
namespace fs = std::filesystem;

class SweepTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::fresh_test_dir("smarl_sweep_test");
    registries_ = make_builtin_registries();
  }
  void TearDown() override { fs::remove_all(dir_); }

  // A LidarSpread + DGPPO run of 2 iterations that trains in about a second.
  std::string write_tiny(const std::string& name, const std::string& sweep, int iterations = 2) {
    core::Json doc = core::Json::parse(R"({
      "name": "tiny_sweep",
      "env": {"id": "LidarSpread", "num_agents": 2, "num_obstacles": 1, "max_steps": 16},
      "algo": {"id": "dgppo", "batch_size": 32, "rnn_step": 8},
      "train": {"num_envs": 2, "eval_every": 1, "eval_episodes": 2, "save_every": 1, "seed": 3}})");
    doc["train"]["iterations"] = iterations;
    doc["train"]["runs_dir"] = (dir_ / "runs").string();
    doc["sweep"] = core::Json::parse(sweep);
    const std::string file = (dir_ / name).string();
    core::write_file_atomic(file, doc.dump(2));
    return file;
  }

  fs::path dir_;
  Registries registries_;
};

TEST_F(SweepTest, PlanOfATwoByThreeGridHasSixResolvedRunsAndAThreadBudget) {
  const auto file =
      write_tiny("grid.json", R"({"algo.alpha": [1.0, 2.0], "train.seed": [0, 1, 2]})");
  SweepOptions options;
  options.jobs = 2;
  options.cores = 5;
  options.overrides = {"train.iterations=7"};
  const auto plan = plan_sweep(file, options, registries_);
  EXPECT_EQ(plan.name, "tiny_sweep");
  EXPECT_EQ(plan.sweep_dir, (dir_ / "runs" / "tiny_sweep" / "sweep").string());
  EXPECT_EQ(plan.jobs, 2);
  EXPECT_EQ(plan.threads_per_run, 2);  // max(1, 5 / 2)
  ASSERT_EQ(plan.runs.size(), 6u);
  const double alphas[] = {1, 1, 1, 2, 2, 2};
  const int seeds[] = {0, 1, 2, 0, 1, 2};
  for (int i = 0; i < 6; ++i) {
    const auto& doc = plan.runs[i].resolved;
    EXPECT_EQ(plan.runs[i].index, i);
    EXPECT_EQ(doc["algo"]["alpha"].get<double>(), alphas[i]) << i;
    EXPECT_EQ(doc["train"]["seed"].get<int>(), seeds[i]) << i;
    EXPECT_EQ(doc["train"]["num_threads"].get<int>(), 2) << i;
    EXPECT_EQ(doc["train"]["iterations"].get<int>(), 7) << i;  // --set applies to every run
    EXPECT_EQ(doc["algo"]["batch_size"].get<int>(), 32) << i;  // the base document is kept
    EXPECT_FALSE(doc.contains("sweep"));
  }
  EXPECT_EQ(plan.runs[0].label, "algo.alpha=1.0 train.seed=0");
  EXPECT_EQ(plan.runs[5].label, "algo.alpha=2.0 train.seed=2");

  options.jobs = 8;  // more jobs than runs: 6 at a time, max(1, 5 / 6) = 1 thread each
  const auto wide = plan_sweep(file, options, registries_);
  EXPECT_EQ(wide.jobs, 6);
  EXPECT_EQ(wide.threads_per_run, 1);
  options.overrides.push_back("train.num_threads=3");  // an explicit thread count is kept
  EXPECT_EQ(plan_sweep(file, options, registries_).runs[4].resolved["train"]["num_threads"], 3);
}

TEST_F(SweepTest, ObjectValuesAreLabelledByIdAndBadExpansionsNameTheFile) {
  const auto file =
      write_tiny("algos.json", R"({"algo": [{"id": "dgppo"}, {"id": "dgppo", "alpha": 5.0}]})");
  const auto plan = plan_sweep(file, SweepOptions{}, registries_);
  ASSERT_EQ(plan.runs.size(), 2u);
  EXPECT_EQ(plan.runs[0].label, "algo=dgppo");
  EXPECT_EQ(plan.runs[1].label, "algo=dgppo alpha=5.0");
  EXPECT_EQ(plan.runs[1].resolved["algo"]["batch_size"], 32);  // same id: merged into the base
  // --set wins over an object axis (which replaces the whole "algo" object) in every run.
  SweepOptions with_set;
  with_set.overrides = {"algo.batch_size=16", "algo.alpha=3.0"};
  const auto overridden = plan_sweep(file, with_set, registries_);
  for (const auto& run : overridden.runs) {
    EXPECT_EQ(run.resolved["algo"]["batch_size"], 16) << run.label;
    EXPECT_EQ(run.resolved["algo"]["alpha"], 3.0) << run.label;
  }
  // A --set on an axis itself would make every run the same: refused, naming the axis.
  with_set.overrides = {"algo={\"id\": \"dgppo\"}"};
  try {
    plan_sweep(file, with_set, registries_);
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_EQ(e.path(), "algo");
    EXPECT_THAT(e.what(), HasSubstr("sweep axis"));
  }
  const auto bad = write_tiny("bad.json", R"({"algo.alpha": [1.0, -1.0]})");
  try {
    plan_sweep(bad, SweepOptions{}, registries_);
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_EQ(e.path(), "algo.alpha");
    EXPECT_EQ(e.file(), bad);
  }
}

TEST_F(SweepTest, ABatchLayoutOnlyTheAlgorithmChecksFailsBeforeAnyRunStartsNamingTheRun) {
  // batch_size 32 / T 16 = minibatches of 2 episodes: 2 envs split, 3 do not.
  const auto file = write_tiny("layout.json", R"({"train.num_envs": [2, 3]})");
  try {
    plan_sweep(file, SweepOptions{}, registries_);
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_EQ(e.path(), "train.num_envs");
    EXPECT_EQ(e.file(), file);
    EXPECT_THAT(e.what(), HasSubstr("3 envs do not split into minibatches of 2 episodes"));
    EXPECT_THAT(e.what(), HasSubstr("(sweep run train.num_envs=3)"));
  }
  const auto chunks = write_tiny("chunks.json", R"({"algo.rnn_step": [8, 5]})");  // 16 // 5 = 3
  try {
    plan_sweep(chunks, SweepOptions{}, registries_);
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_EQ(e.path(), "algo.rnn_step");
    EXPECT_THAT(e.what(), HasSubstr("(sweep run algo.rnn_step=5)"));
  }
  EXPECT_EQ(plan_sweep(write_tiny("ok.json", R"({"train.num_envs": [2, 4]})"), SweepOptions{},
                       registries_)
                .runs.size(),
            2u);
  EXPECT_FALSE(fs::exists(dir_ / "runs"));  // nothing was started
}

// "2 jobs x 1 thread" as the sweep prints it on this machine.
std::string budget_text(int jobs) {
  const int threads = std::max(1, core::usable_cores() / jobs);
  return std::to_string(jobs) + (jobs == 1 ? " job x " : " jobs x ") + std::to_string(threads) +
         (threads == 1 ? " thread" : " threads");
}

struct FileState {
  std::string content;
  fs::file_time_type mtime;
};
FileState file_state(const std::string& path) {
  return {core::read_file(path), fs::last_write_time(path)};
}

std::vector<std::string> state_runs(const fs::path& sweep_dir) {
  const auto state = core::read_json_file((sweep_dir / "state.json").string());
  std::vector<std::string> runs;
  for (int i = 0; i < static_cast<int>(state["runs"].size()); ++i) {
    runs.push_back((sweep_dir / state["runs"][std::to_string(i)].get<std::string>())
                       .lexically_normal()
                       .string());
  }
  return runs;
}

TEST_F(SweepTest, InterruptedSweepResumesWithoutRerunningFinishedRuns) {
  const auto file = write_tiny("seeds.json", R"({"train.seed": [0, 1, 2]})");
  auto out = testing::run_smarl("sweep " + file + " --jobs 2");
  ASSERT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output,
              HasSubstr("sweep tiny_sweep: 3 runs (0 finished, 3 to run), " + budget_text(2)));
  EXPECT_THAT(out.output, HasSubstr("start  #2 train.seed=2: "));
  EXPECT_THAT(out.output, HasSubstr("sweep tiny_sweep: 3 of 3 runs finished\n"));
  const fs::path sweep_dir = dir_ / "runs" / "tiny_sweep" / "sweep";
  const auto runs = state_runs(sweep_dir);
  ASSERT_EQ(runs.size(), 3u);
  for (int i = 0; i < 3; ++i) {
    EXPECT_TRUE(run_finished(runs[i])) << i;
    EXPECT_EQ(read_resolved_config(runs[i])["train"]["seed"], i);
    EXPECT_EQ(read_resolved_config(runs[i]),
              core::read_json_file((sweep_dir / (std::to_string(i) + ".json")).string()));
    EXPECT_TRUE(fs::exists(runs[i] + "/train.log"));
    EXPECT_EQ(core::read_jsonl_metrics(runs[i] + "/metrics.jsonl").size(),
              3u);  // iterations 0, 1, 2
  }
  const auto done = core::read_json_file(done_marker_path(runs[1]));
  EXPECT_EQ(done["iterations"], 2);
  EXPECT_EQ(done["env_steps"], 2 * 2 * 16);

  // Kill run #1 after its checkpoint 1: its final checkpoint, final row and done.json are lost.
  const auto original = core::read_jsonl_metrics(runs[1] + "/metrics.jsonl");
  fs::remove_all(checkpoint_dir(runs[1], 2));
  fs::remove(done_marker_path(runs[1]));
  std::string kept;
  for (size_t r = 0; r + 1 < original.size(); ++r) kept += original[r].to_json().dump() + "\n";
  core::write_file_atomic(runs[1] + "/metrics.jsonl", kept);
  const FileState before0 = file_state(runs[0] + "/metrics.jsonl");
  const FileState before2 = file_state(runs[2] + "/metrics.jsonl");

  out = testing::run_smarl("sweep " + file + " --jobs 2");
  ASSERT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("3 runs (2 finished, 1 to run), " + budget_text(2)));
  EXPECT_THAT(out.output, HasSubstr("skip   #0 train.seed=0: finished (" + runs[0] + ")"));
  EXPECT_THAT(out.output, HasSubstr("skip   #2 train.seed=2: finished"));
  EXPECT_THAT(out.output, HasSubstr("[2/3 done] resume #1 train.seed=1: " + runs[1]));
  EXPECT_THAT(out.output, HasSubstr("[3/3 done] done   #1 train.seed=1"));
  EXPECT_THAT(out.output, Not(HasSubstr("start  #")));
  const FileState after0 = file_state(runs[0] + "/metrics.jsonl");
  const FileState after2 = file_state(runs[2] + "/metrics.jsonl");
  EXPECT_EQ(after0.content, before0.content);
  EXPECT_EQ(after0.mtime, before0.mtime);
  EXPECT_EQ(after2.content, before2.content);
  EXPECT_EQ(after2.mtime, before2.mtime);
  EXPECT_TRUE(run_finished(runs[1]));
  EXPECT_THAT(core::read_file(runs[1] + "/train.log"), HasSubstr("from iteration 1"));
  const auto resumed = core::read_jsonl_metrics(runs[1] + "/metrics.jsonl");
  ASSERT_EQ(resumed.size(), 3u);
  EXPECT_EQ(resumed[2].get("iteration"), 2);
  EXPECT_EQ(resumed[2].get("eval/reward"), original[2].get("eval/reward"));  // as if never killed
  EXPECT_EQ(state_runs(sweep_dir), runs);                                    // no new folders

  out = testing::run_smarl("sweep " + file);
  EXPECT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("3 runs (3 finished, 0 to run), " + budget_text(1)));

  // A corrected description changes nothing the runs train with: they stay finished.
  core::write_file_atomic(file, [&] {
    auto doc = core::read_json_file(file);
    doc["description"] = "a corrected description";
    return doc.dump(2);
  }());
  out = testing::run_smarl("sweep " + file);
  EXPECT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("3 runs (3 finished, 0 to run)"));

  // A run written by an earlier smarl, before a key with a default existed (here DGPPO's cbf_eps,
  // at its default), is still the same configuration: it stays finished.
  core::write_file_atomic(runs[0] + "/resolved_config.json", [&] {
    auto doc = read_resolved_config(runs[0]);
    EXPECT_TRUE(doc["algo"].contains("cbf_eps"));
    doc["algo"].erase("cbf_eps");
    return doc.dump(2);
  }());
  out = testing::run_smarl("sweep " + file);
  EXPECT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("3 runs (3 finished, 0 to run)"));

  // A changed configuration does not silently resume the old runs.
  out = testing::run_smarl("sweep " + file + " --set train.eval_episodes=3");
  EXPECT_EQ(out.exit_code, 2);
  EXPECT_THAT(out.output,
              HasSubstr(runs[0] + " was started with a different configuration than the sweep's "
                                  "runs (at /train/eval_episodes, which the sweep does not vary)"));
}

// A seed added to a finished grid renumbers its expansions (the last axis varies fastest): the
// finished runs are found under their new numbers by configuration and only the new seeds train;
// a seed removed again leaves its runs under "unmatched", where the grown grid finds them again.
TEST_F(SweepTest, AGrownGridRunsOnlyItsNewExpansionsAndAShrunkOneKeepsTheRest) {
  const fs::path sweep_dir = dir_ / "runs" / "tiny_sweep" / "sweep";
  const auto small =
      write_tiny("small.json", R"({"env.num_obstacles": [1, 2], "train.seed": [0]})");
  auto out = testing::run_smarl("sweep " + small);
  ASSERT_EQ(out.exit_code, 0) << out.output;
  const auto old_runs = state_runs(sweep_dir);  // obstacles 1, obstacles 2
  ASSERT_EQ(old_runs.size(), 2u);
  const FileState old1 = file_state(old_runs[1] + "/metrics.jsonl");

  const auto grown =
      write_tiny("grown.json", R"({"env.num_obstacles": [1, 2], "train.seed": [0, 1]})");
  out = testing::run_smarl("sweep " + grown + " --list");
  ASSERT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("4 runs (2 finished, 0 unfinished, 2 not started)"));
  EXPECT_THAT(out.output, HasSubstr("1 run folder(s) found under another number"));
  EXPECT_THAT(out.output, HasSubstr("#1 env.num_obstacles=1 train.seed=1: not started\n"));
  EXPECT_THAT(out.output,
              HasSubstr("#2 env.num_obstacles=2 train.seed=0: finished (" + old_runs[1] + ")"));
  EXPECT_EQ(state_runs(sweep_dir), old_runs);  // --list rewrites nothing

  out = testing::run_smarl("sweep " + grown);
  ASSERT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("4 runs (2 finished, 2 to run)"));
  EXPECT_THAT(out.output, HasSubstr("skip   #2 env.num_obstacles=2 train.seed=0: finished (" +
                                    old_runs[1] + ")"));
  EXPECT_THAT(out.output, HasSubstr("start  #1 env.num_obstacles=1 train.seed=1"));
  EXPECT_THAT(out.output, HasSubstr("start  #3 env.num_obstacles=2 train.seed=1"));
  EXPECT_THAT(out.output, HasSubstr("4 of 4 runs finished"));
  const auto runs = state_runs(sweep_dir);
  ASSERT_EQ(runs.size(), 4u);
  EXPECT_EQ(runs[0], old_runs[0]);
  EXPECT_EQ(runs[2], old_runs[1]);
  for (int i = 0; i < 4; ++i) {
    const auto config = read_resolved_config(runs[i]);
    EXPECT_EQ(config["env"]["num_obstacles"], 1 + i / 2) << i;
    EXPECT_EQ(config["train"]["seed"], i % 2) << i;
    EXPECT_EQ(config, core::read_json_file((sweep_dir / (std::to_string(i) + ".json")).string()));
    EXPECT_TRUE(run_finished(runs[i])) << i;
  }
  const FileState moved = file_state(old_runs[1] + "/metrics.jsonl");
  EXPECT_EQ(moved.content, old1.content);  // not trained again
  EXPECT_EQ(moved.mtime, old1.mtime);

  out = testing::run_smarl("sweep " + small);  // seed 1 removed again
  ASSERT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("2 runs (2 finished, 0 to run)"));
  EXPECT_THAT(out.output,
              HasSubstr("2 belong to no run of the grid and are kept under \"unmatched\""));
  auto state = core::read_json_file((sweep_dir / "state.json").string());
  EXPECT_EQ(state_runs(sweep_dir), old_runs);
  ASSERT_EQ(state["unmatched"].size(), 2u);
  EXPECT_EQ((sweep_dir / state["unmatched"][0].get<std::string>()).lexically_normal(), runs[1]);
  EXPECT_EQ((sweep_dir / state["unmatched"][1].get<std::string>()).lexically_normal(), runs[3]);
  EXPECT_FALSE(fs::exists(sweep_dir / "2.json"));  // the grown grid's copies are gone

  out = testing::run_smarl("sweep " + grown);
  ASSERT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("4 runs (4 finished, 0 to run)"));
  EXPECT_THAT(out.output, HasSubstr("2 taken back from \"unmatched\""));
  EXPECT_EQ(state_runs(sweep_dir), runs);
  EXPECT_FALSE(core::read_json_file((sweep_dir / "state.json").string()).contains("unmatched"));

  // A value removed on one axis and one added on another in one edit: obstacles 2 leave the grid,
  // seed 2 joins it; nothing is an error and only the new seed trains.
  const auto crossed =
      write_tiny("crossed.json", R"({"env.num_obstacles": [1], "train.seed": [0, 1, 2]})");
  out = testing::run_smarl("sweep " + crossed);
  ASSERT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("3 runs (2 finished, 1 to run)"));
  EXPECT_THAT(out.output, HasSubstr("start  #2 env.num_obstacles=1 train.seed=2"));
  EXPECT_THAT(out.output, HasSubstr("2 belong to no run of the grid"));
  EXPECT_EQ(state_runs(sweep_dir)[1], runs[1]);

  // A changed value the sweep does not vary is no changed grid: an error naming run and key.
  out = testing::run_smarl("sweep " + grown + " --set train.eval_episodes=3");
  EXPECT_EQ(out.exit_code, 2);
  EXPECT_THAT(out.output,
              HasSubstr(" was started with a different configuration than the sweep's "
                        "runs (at /train/eval_episodes, which the sweep does not vary)"));

  // A task of the new numbering refuses a folder that a task of the old one is training (its
  // sweep.lock held): expansion #2 of `grown` is #1 of `small`.
  fs::remove_all(checkpoint_dir(runs[2], 2));  // as if killed after its checkpoint 1
  fs::remove(done_marker_path(runs[2]));
  const auto rows = core::read_jsonl_metrics(runs[2] + "/metrics.jsonl");
  std::string kept;
  for (size_t r = 0; r + 1 < rows.size(); ++r) kept += rows[r].to_json().dump() + "\n";
  core::write_file_atomic(runs[2] + "/metrics.jsonl", kept);
  {
    const auto old_task =
        core::FileLock::try_lock(run_lock_path(runs[2]), core::LockMode::kExclusive);
    ASSERT_TRUE(old_task.has_value());
    out = testing::run_smarl("sweep " + grown + " --task 2");
    EXPECT_EQ(out.exit_code, 2) << out.output;
    EXPECT_THAT(out.output, HasSubstr("sweep run #2 (env.num_obstacles=2 train.seed=0): another "
                                      "smarl sweep task is training " +
                                      runs[2]));
  }
  out = testing::run_smarl("sweep " + grown + " --task 2");  // released: it resumes there
  EXPECT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("resume #2 env.num_obstacles=2 train.seed=0: " + runs[2]));
  EXPECT_TRUE(run_finished(runs[2]));
}

// SIGTERM to a sweep (what a scheduler sends before it preempts a job): it starts no further run,
// forwards the signal to the running one, which finishes its iteration, writes a checkpoint and
// exits 75; the sweep exits 75 too. Rerunning it resumes run #0 from that checkpoint.
TEST_F(SweepTest, SigtermStopsTheRunningRunWithACheckpointAndTheRerunResumesIt) {
  const auto file = write_tiny("stop.json", R"({"train.seed": [0, 1]})", 30);
  core::write_file_atomic(file, [&] {
    auto doc = core::read_json_file(file);
    doc["train"]["save_every"] = 100;  // only the stop and the end write checkpoints
    return doc.dump(2);
  }());
  ChildSpec spec;
  spec.argv = {testing::kSmarlBinary, "sweep", file, "--jobs", "1"};
  spec.log_file = (dir_ / "sweep.log").string();
  const pid_t pid = start_child(spec);
  const fs::path sweep_dir = dir_ / "runs" / "tiny_sweep" / "sweep";
  // Wait until run #0 has logged 3 iterations.
  std::string run0;
  for (int wait = 0; wait < 1200; ++wait) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    if (!fs::exists(sweep_dir / "state.json")) continue;
    const auto runs = state_runs(sweep_dir);
    if (runs.empty() || !fs::exists(runs[0] + "/metrics.jsonl")) continue;
    try {  // (a row may be half written while we read)
      if (core::read_jsonl_metrics(runs[0] + "/metrics.jsonl").size() >= 3) {
        run0 = runs[0];
        break;
      }
    } catch (const core::Error&) {
    }
  }
  ASSERT_FALSE(run0.empty()) << core::read_file(spec.log_file);
  ASSERT_EQ(::kill(pid, SIGTERM), 0);
  const ChildExit exit = wait_child(pid);
  const std::string log = core::read_file(spec.log_file);
  ASSERT_EQ(exit.exit_code, 75) << log;
  EXPECT_THAT(log, HasSubstr("stopping on SIGTERM: 1 running run(s) save a checkpoint and stop, "
                             "1 not started"));
  EXPECT_THAT(log, HasSubstr("stopped #0 train.seed=0 after "));
  EXPECT_THAT(log, HasSubstr("stopped by SIGTERM (1 run(s) saved a checkpoint)"));
  EXPECT_THAT(log, Not(HasSubstr("#1 train.seed=1:")));  // never started
  EXPECT_FALSE(run_finished(run0));
  const auto checkpoint = latest_checkpoint(run0);
  ASSERT_TRUE(checkpoint.has_value());
  EXPECT_GE(*checkpoint, 3);
  EXPECT_LT(*checkpoint, 30);
  EXPECT_EQ(core::read_jsonl_metrics(run0 + "/metrics.jsonl").size(),
            static_cast<size_t>(*checkpoint));  // rows 0 .. checkpoint - 1
  EXPECT_THAT(core::read_file(run0 + "/train.log"),
              HasSubstr("stopped by SIGTERM after iteration " + std::to_string(*checkpoint - 1)));

  const auto out = testing::run_smarl("sweep " + file);
  ASSERT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("resume #0 train.seed=0: " + run0));
  EXPECT_THAT(out.output, HasSubstr("sweep tiny_sweep: 2 of 2 runs finished\n"));
  EXPECT_THAT(core::read_file(run0 + "/train.log"),
              HasSubstr("from iteration " + std::to_string(*checkpoint)));
  EXPECT_EQ(core::read_jsonl_metrics(run0 + "/metrics.jsonl").size(), 31u);
}

TEST_F(SweepTest, AFailedRunIsNamedAndTheExitCodeIsNonZero) {
  // A 0.1 x 0.1 arena passes validation and builds, but its first reset cannot place two agents
  // 4r apart: run #1 fails while training, run #0 finishes.
  const auto file = write_tiny("fails.json", R"({"env.area_size": [1.5, 0.1]})", 1);
  const auto out = testing::run_smarl("sweep " + file + " --jobs 2");
  EXPECT_EQ(out.exit_code, 1) << out.output;
  EXPECT_THAT(out.output, HasSubstr("done   #0 env.area_size=1.5"));
  EXPECT_THAT(out.output, HasSubstr("FAILED #1 env.area_size=0.1 (exit 2: smarl: error: "));
  EXPECT_THAT(out.output, HasSubstr("reset could not place"));
  EXPECT_THAT(
      out.output,
      HasSubstr("sweep tiny_sweep: 1 of 2 runs finished; 1 failed: #1 env.area_size=0.1 ("));
}

TEST_F(SweepTest, ArrayTasksRunSideBySideEachOnlyItsRunAndAWholeSweepThenSkipsThem) {
  const auto file = write_tiny("array.json", R"({"train.seed": [0, 1, 2]})");
  auto out = testing::run_smarl("sweep " + file + " --count");
  EXPECT_EQ(out.exit_code, 0);
  EXPECT_EQ(out.output, "3\n");

  // Tasks 0 and 2 start at the same moment (as a job array's tasks do): both keep their entry.
  testing::Outcome task0, task2;
  std::thread other([&] { task2 = testing::run_smarl("sweep " + file + " --task 2"); });
  task0 = testing::run_smarl("sweep " + file + " --task 0");
  other.join();
  ASSERT_EQ(task0.exit_code, 0) << task0.output;
  ASSERT_EQ(task2.exit_code, 0) << task2.output;
  EXPECT_THAT(task2.output,
              HasSubstr("sweep tiny_sweep: run #2 of 3 (0 finished, 1 to run), " + budget_text(1)));
  EXPECT_THAT(task2.output, HasSubstr("[0/1 done] start  #2 train.seed=2: "));
  EXPECT_THAT(task2.output, HasSubstr("sweep tiny_sweep: run #2 of 3 finished\n"));
  EXPECT_THAT(task2.output, Not(HasSubstr("#0 ")));
  const fs::path sweep_dir = dir_ / "runs" / "tiny_sweep" / "sweep";
  const auto state = core::read_json_file((sweep_dir / "state.json").string());
  ASSERT_EQ(state["runs"].size(), 2u) << state.dump();
  EXPECT_FALSE(state["runs"].contains("1"));
  const std::string run0 =
      (sweep_dir / state["runs"]["0"].get<std::string>()).lexically_normal().string();
  const std::string run2 =
      (sweep_dir / state["runs"]["2"].get<std::string>()).lexically_normal().string();
  EXPECT_TRUE(run_finished(run0));
  EXPECT_TRUE(run_finished(run2));
  EXPECT_EQ(read_resolved_config(run2)["train"]["seed"], 2);

  out = testing::run_smarl("sweep " + file + " --list");
  EXPECT_EQ(out.exit_code, 0) << out.output;
  EXPECT_EQ(out.output,
            "sweep tiny_sweep: 3 runs (2 finished, 0 unfinished, 1 not started); "
            "sweep folder " +
                sweep_dir.string() +
                "\n"
                "#0 train.seed=0: finished (" +
                run0 +
                ")\n"
                "#1 train.seed=1: not started\n"
                "#2 train.seed=2: finished (" +
                run2 + ")\n");
  // A finished task reruns as a skip; the whole sweep then runs only the missing run.
  out = testing::run_smarl("sweep " + file + " --task 0");
  EXPECT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("run #0 of 3 (1 finished, 0 to run)"));
  EXPECT_THAT(out.output, HasSubstr("skip   #0 train.seed=0: finished (" + run0 + ")"));
  out = testing::run_smarl("sweep " + file + " --jobs 2");
  EXPECT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("3 runs (2 finished, 1 to run), " + budget_text(2)));
  EXPECT_THAT(out.output, HasSubstr("start  #1 train.seed=1: "));
  EXPECT_EQ(state_runs(sweep_dir).size(), 3u);
}

TEST_F(SweepTest, ATaskIsRefusedWhileItsRunOrAWholeSweepHoldsTheLock) {
  const auto file = write_tiny("locks.json", R"({"train.seed": [0, 1]})", 1);
  const fs::path sweep_dir = dir_ / "runs" / "tiny_sweep" / "sweep";
  fs::create_directories(sweep_dir);
  {
    const auto task1 =
        core::FileLock::try_lock((sweep_dir / "1.lock").string(), core::LockMode::kExclusive);
    ASSERT_TRUE(task1.has_value());
    auto out = testing::run_smarl("sweep " + file + " --task 1");
    EXPECT_EQ(out.exit_code, 2) << out.output;
    EXPECT_EQ(out.output,
              "smarl: error: sweep run #1 (train.seed=1): another smarl sweep task is "
              "running it (" +
                  (sweep_dir / "1.lock").string() + " is held)\n");
    // Another task runs beside it; a whole sweep does not.
    out = testing::run_smarl("sweep " + file + " --task 0");
    EXPECT_EQ(out.exit_code, 0) << out.output;
  }
  {
    const auto task =
        core::FileLock::try_lock((sweep_dir / "lock").string(), core::LockMode::kShared);
    ASSERT_TRUE(task.has_value());
    const auto out = testing::run_smarl("sweep " + file);
    EXPECT_EQ(out.exit_code, 2) << out.output;
    EXPECT_THAT(out.output,
                HasSubstr("another smarl sweep, or a task of one, is running these runs"));
  }
  const auto whole =
      core::FileLock::try_lock((sweep_dir / "lock").string(), core::LockMode::kExclusive);
  ASSERT_TRUE(whole.has_value());
  const auto out = testing::run_smarl("sweep " + file + " --task 1");
  EXPECT_EQ(out.exit_code, 2) << out.output;
  EXPECT_THAT(out.output, HasSubstr("a whole smarl sweep is running these runs"));
  EXPECT_FALSE(core::read_json_file((sweep_dir / "state.json").string())["runs"].contains("1"));
}

// A sweep task inside a multi-task Slurm step (or under torchrun) trains its run alone: the
// rank variables are not passed on (with them the run would wait for, or refuse, a group).
TEST_F(SweepTest, RunsDoNotInheritTheLaunchVariables) {
  const auto file = write_tiny("alone.json", R"({"train.seed": [0]})", 1);
  const auto out = testing::run_smarl("sweep " + file + " --task 0",
                                      "RANK=0 WORLD_SIZE=2 SLURM_PROCID=0 SLURM_NTASKS=4");
  EXPECT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("sweep tiny_sweep: run #0 of 1 finished"));
}

// The budget line gives the runs' own thread count: one the file sets, not the sweep's share of
// the cores (a task's share is every core, which printed "1 job x 2 threads" for 1-thread runs).
TEST_F(SweepTest, TheBudgetLineNamesTheThreadsTheFileSets) {
  const auto file = write_tiny("one_thread.json", R"({"train.seed": [0]})", 1);
  const auto out = testing::run_smarl("sweep " + file + " --task 0 --set train.num_threads=3");
  EXPECT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("sweep tiny_sweep: run #0 of 1 (0 finished, 1 to run), "
                                    "1 job x 3 threads; sweep folder"));
}

TEST_F(SweepTest, TheTaskIndexComesFromTheCommandLineOrTheSlurmArray) {
  EXPECT_EQ(parse_sweep_task("0", nullptr), 0);
  EXPECT_EQ(parse_sweep_task("17", "3"), 17);
  EXPECT_EQ(parse_sweep_task("slurm", "5"), 5);
  auto message = [](const std::string& text, const char* slurm) -> std::string {
    try {
      parse_sweep_task(text, slurm);
    } catch (const core::ConfigError& e) {
      EXPECT_EQ(e.path(), "--task");
      return e.what();
    }
    return "no error";
  };
  EXPECT_THAT(message("slurm", nullptr), HasSubstr("SLURM_ARRAY_TASK_ID is not set"));
  EXPECT_THAT(message("slurm", "4_1"), HasSubstr("SLURM_ARRAY_TASK_ID '4_1' is not a run index"));
  EXPECT_THAT(message("-1", nullptr), HasSubstr("-1 is not a run index"));
  EXPECT_THAT(message("two", nullptr), HasSubstr("two is not a run index"));

  const auto file = write_tiny("range.json", R"({"train.seed": [0, 1]})");
  SweepOptions options;
  options.task = 2;
  try {
    plan_sweep(file, options, registries_);
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_EQ(e.path(), "--task");
    EXPECT_THAT(e.what(), HasSubstr("2: the sweep of " + file + " has 2 runs (#0..#1)"));
  }
  options.task = 1;
  options.jobs = 4;
  const SweepPlan plan = plan_sweep(file, options, registries_);
  EXPECT_EQ(plan.jobs, 1);
  EXPECT_EQ(plan.threads_per_run, core::usable_cores());
  EXPECT_EQ(plan.runs.size(), 2u);
}

}  // namespace
}  // namespace smarl::experiments
