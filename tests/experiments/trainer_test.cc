// Training end to end on a small LidarSpread: reproducibility, checkpoints, resume.
#include "experiments/trainer.h"

#include <csignal>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <sstream>

#include <gtest/gtest.h>

#include "algos/dgppo/dgppo.h"
#include "core/atomic_file.h"
#include "core/metrics.h"
#include "experiments/checkpoint_manifest.h"
#include "experiments/evaluate_run.h"
#include "experiments/run_folder.h"
#include "tests/experiments/checkpoint_parameters.h"
#include "tests/testing/test_dir.h"

namespace smarl::experiments {
namespace {

namespace fs = std::filesystem;

class TrainerTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = testing::fresh_test_dir("smarl_trainer_test");
    registries_ = make_builtin_registries();
  }
  void TearDown() override { fs::remove_all(root_); }

  ExperimentSpec spec(const std::string& sub) {
    core::Json doc = core::Json::parse(R"({
      "name": "tiny",
      "env": {"id": "LidarSpread", "num_agents": 2, "num_obstacles": 1, "max_steps": 16},
      "algo": {"id": "dgppo", "batch_size": 32, "rnn_step": 8},
      "train": {"iterations": 3, "num_envs": 2, "eval_every": 2, "eval_episodes": 2,
                "save_every": 1, "seed": 3, "num_threads": 1}})");
    doc["train"]["runs_dir"] = (root_ / sub).string();
    return parse_experiment(doc, registries_);
  }

  fs::path root_;
  Registries registries_;
};

using testing::checkpoint_parameters;

TEST_F(TrainerTest, WritesRunFolderMetricsAndCheckpoints) {
  std::ostringstream log;
  const auto result = train(spec("a"), registries_, TrainOptions{"", false}, log);
  EXPECT_TRUE(fs::exists(result.run_dir + "/resolved_config.json"));
  for (int k = 0; k <= 3; ++k) {
    EXPECT_TRUE(fs::exists(checkpoint_dir(result.run_dir, k) + "/actor.pt")) << k;
  }
  EXPECT_EQ(latest_checkpoint(result.run_dir), 3);
  const auto rows = core::read_jsonl_metrics(result.run_dir + "/metrics.jsonl");
  ASSERT_EQ(rows.size(), 4u);  // iterations 0, 1, 2 and the final evaluation at 3
  EXPECT_EQ(rows[0].get("iteration"), 0);
  EXPECT_EQ(rows[2].get("env_steps"), 3 * 2 * 16);
  EXPECT_TRUE(rows[0].has("eval/safe_rate"));
  EXPECT_FALSE(rows[1].has("eval/safe_rate"));  // eval_every = 2
  EXPECT_TRUE(rows[2].has("eval/safe_rate"));
  EXPECT_TRUE(rows[3].has("eval/safe_rate"));
  EXPECT_EQ(rows[0].get("trained_env_steps"), 0);  // the untrained policy
  EXPECT_EQ(rows[2].get("trained_env_steps"), 2 * 2 * 16);
  EXPECT_EQ(rows[3].get("trained_env_steps"), 3 * 2 * 16);
  EXPECT_TRUE(rows[1].has("Vh/loss_Vh"));
  EXPECT_TRUE(rows[1].has("policy/clip_frac"));
  EXPECT_TRUE(std::isfinite(rows[1].get("Vl/loss")));
  EXPECT_EQ(result.final_eval.episodes, 2);
  // done.json: the mean of each timed part over the 3 training rows, and the loop's throughput.
  const auto done = core::read_json_file(done_marker_path(result.run_dir));
  for (const char* part : {"collect", "update", "det_rollout"}) {
    double sum = 0;
    for (int it = 0; it < 3; ++it) sum += rows[it].get(std::string("time/") + part);
    EXPECT_DOUBLE_EQ(done.at(std::string("mean_") + part + "_s").get<double>(), sum / 3) << part;
  }
  EXPECT_LE(done["mean_det_rollout_s"].get<double>(), done["mean_update_s"].get<double>());
  EXPECT_DOUBLE_EQ(done["env_steps_per_s"].get<double>(),
                   rows[3].get("env_steps") / rows[3].get("wall_time"));
  // The resolved config retrains the same run.
  const auto again = load_run_spec(result.run_dir, registries_);
  EXPECT_EQ(again.resolved(), spec("a").resolved());
}

TEST_F(TrainerTest, SameSeedIsBitwiseReproducibleAndResumeEqualsUninterrupted) {
  std::ostringstream log;
  const auto first = train(spec("a"), registries_, TrainOptions{"", false}, log);
  const auto second = train(spec("b"), registries_, TrainOptions{"", false}, log);
  const auto rows_a = core::read_jsonl_metrics(first.run_dir + "/metrics.jsonl");
  const auto rows_b = core::read_jsonl_metrics(second.run_dir + "/metrics.jsonl");
  ASSERT_EQ(rows_a.size(), rows_b.size());
  for (size_t i = 0; i < rows_a.size(); ++i) {
    for (const char* key : {"Vl/loss", "policy/loss", "Vh/loss_Vh", "eval/reward"}) {
      if (rows_a[i].has(key)) {
        EXPECT_EQ(rows_a[i].get(key), rows_b[i].get(key)) << key << " " << i;
      }
    }
  }
  // A run killed after checkpoint 1 (checkpoints 2, 3 and their rows lost) and resumed.
  const fs::path killed = root_ / "killed";
  fs::copy(first.run_dir, killed, fs::copy_options::recursive);
  fs::remove_all(checkpoint_dir(killed.string(), 2));
  fs::remove_all(checkpoint_dir(killed.string(), 3));
  const auto resumed = train(load_run_spec(killed.string(), registries_), registries_,
                             TrainOptions{killed.string(), false}, log);
  EXPECT_EQ(resumed.run_dir, killed.string());
  const auto rows_c = core::read_jsonl_metrics(killed.string() + "/metrics.jsonl");
  ASSERT_EQ(rows_c.size(),
            rows_a.size());  // rows after the checkpoint were replaced, not duplicated
  for (size_t i = 0; i < rows_a.size(); ++i) {
    EXPECT_EQ(rows_c[i].get("iteration"), rows_a[i].get("iteration"));
    for (const char* key : {"Vl/loss", "policy/loss", "Vh/loss_Vh", "eval/reward"}) {
      if (rows_a[i].has(key)) {
        EXPECT_EQ(rows_c[i].get(key), rows_a[i].get(key)) << key << " " << i;
      }
    }
  }
  const auto params_a =
      checkpoint_parameters(checkpoint_dir(first.run_dir, 3), registries_, spec("a"));
  const auto params_c =
      checkpoint_parameters(checkpoint_dir(killed.string(), 3), registries_, spec("a"));
  ASSERT_EQ(params_a.size(), params_c.size());
  ASSERT_FALSE(params_a.empty());
  for (size_t i = 0; i < params_a.size(); ++i)
    EXPECT_TRUE(torch::equal(params_a[i], params_c[i])) << i;
}

// lr_schedule "linear" from the trainer: iteration k of 3 steps the actor at 3e-4·(1 − k/3), and a
// run resumed from checkpoint 1 steps at the same rates (the schedule follows the iteration, not
// the optimiser's restored options).
TEST_F(TrainerTest, ALinearLearningRateScheduleFollowsTheIterationAcrossAResume) {
  auto doc = spec("a").resolved();
  doc["algo"]["lr_schedule"] = "linear";
  doc["train"]["runs_dir"] = (root_ / "lr").string();
  const auto linear = parse_experiment(doc, registries_);
  std::ostringstream log;
  const auto run = train(linear, registries_, TrainOptions{"", false}, log);
  const auto rows = core::read_jsonl_metrics(run.run_dir + "/metrics.jsonl");
  ASSERT_EQ(rows.size(), 4u);
  for (int k = 0; k < 3; ++k)
    EXPECT_NEAR(rows[k].get("policy/lr"), 3e-4 * (1.0 - k / 3.0), 1e-15) << k;
  const fs::path killed = root_ / "lr_killed";
  fs::copy(run.run_dir, killed, fs::copy_options::recursive);
  fs::remove_all(checkpoint_dir(killed.string(), 2));
  fs::remove_all(checkpoint_dir(killed.string(), 3));
  train(load_run_spec(killed.string(), registries_), registries_,
        TrainOptions{killed.string(), false}, log);
  const auto resumed = core::read_jsonl_metrics(killed.string() + "/metrics.jsonl");
  ASSERT_EQ(resumed.size(), rows.size());
  for (int k = 0; k < 3; ++k) {
    EXPECT_EQ(resumed[k].get("policy/lr"), rows[k].get("policy/lr")) << k;
    EXPECT_EQ(resumed[k].get("policy/loss"), rows[k].get("policy/loss")) << k;
  }
}

// A stop request (SIGTERM / SIGINT through TrainOptions::stop_signal) after iteration 1 of 4:
// the run writes checkpoint 2 (none is due: save_every 100), no done.json, and returns; --resume
// then gives every metrics value and the final networks of the uninterrupted run.
TEST_F(TrainerTest, AStopSignalCheckpointsTheNextIterationAndResumeEqualsUninterrupted) {
  auto four = [&](const std::string& sub) {
    auto s = spec(sub);
    s.train.iterations = 4;
    s.train.save_every = 100;
    return s;
  };
  std::ostringstream log;
  const auto whole = train(four("whole"), registries_, TrainOptions{"", false}, log);
  TrainOptions stopping{"", false};
  int polls = 0;
  stopping.stop_signal = [&] { return ++polls == 2 ? SIGTERM : 0; };  // after iteration 1
  const auto stopped = train(four("stopped"), registries_, stopping, log);
  EXPECT_EQ(polls, 2);
  EXPECT_EQ(stopped.stopped_by, SIGTERM);
  EXPECT_EQ(stopped.stopped_at, 2);
  EXPECT_EQ(latest_checkpoint(stopped.run_dir), 2);
  EXPECT_FALSE(fs::exists(checkpoint_dir(stopped.run_dir, 1)));
  EXPECT_FALSE(run_finished(stopped.run_dir));
  EXPECT_EQ(core::read_jsonl_metrics(stopped.run_dir + "/metrics.jsonl").size(), 2u);
  EXPECT_NE(log.str().find("stopped by SIGTERM after iteration 1: checkpoint 2 written"),
            std::string::npos);
  const auto resumed = train(load_run_spec(stopped.run_dir, registries_), registries_,
                             TrainOptions{stopped.run_dir, false}, log);
  EXPECT_EQ(resumed.stopped_by, 0);
  EXPECT_TRUE(run_finished(stopped.run_dir));
  const auto rows_a = core::read_jsonl_metrics(whole.run_dir + "/metrics.jsonl");
  const auto rows_b = core::read_jsonl_metrics(stopped.run_dir + "/metrics.jsonl");
  ASSERT_EQ(rows_a.size(), 5u);
  ASSERT_EQ(rows_b.size(), rows_a.size());
  int compared = 0;
  for (size_t i = 0; i < rows_a.size(); ++i) {
    for (const auto& [key, value] : rows_a[i].items()) {
      if (key.rfind("time/", 0) == 0 || key == "wall_time" || key.rfind("compute/gflops", 0) == 0)
        continue;  // clocks
      ASSERT_TRUE(rows_b[i].has(key)) << key << " " << i;
      EXPECT_EQ(rows_b[i].get(key), value) << key << " " << i;
      ++compared;
    }
  }
  EXPECT_GT(compared, 100);
  const auto params_a =
      checkpoint_parameters(checkpoint_dir(whole.run_dir, 4), registries_, four("a"));
  const auto params_b =
      checkpoint_parameters(checkpoint_dir(stopped.run_dir, 4), registries_, four("a"));
  ASSERT_EQ(params_a.size(), params_b.size());
  for (size_t i = 0; i < params_a.size(); ++i)
    EXPECT_TRUE(torch::equal(params_a[i], params_b[i])) << i;
}

// FNV-1a 64 of a file's bytes, written out here rather than taken from the code under test.
std::string fnv1a64_hex(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  uint64_t h = 14695981039346656037ull;
  for (const unsigned char c : bytes) h = (h ^ c) * 1099511628211ull;
  char text[17];
  std::snprintf(text, sizeof(text), "%016llx", static_cast<unsigned long long>(h));
  return text;
}

void truncate_file(const std::string& path, uintmax_t bytes) { fs::resize_file(path, bytes); }

// Every checkpoint ends with manifest.json: each file's size and checksum. A run whose newest
// checkpoint is damaged resumes from the one before (with a warning naming the damage) and still
// equals the uninterrupted run; `smarl eval` of the damaged one says so; a damaged file in a
// checkpoint without a manifest (an old one) is reported as damaged, not as a configuration
// mismatch.
TEST_F(TrainerTest, ADamagedCheckpointIsNamedAndResumeFallsBackToTheNewestIntactOne) {
  std::ostringstream log;
  const auto first = train(spec("a"), registries_, TrainOptions{"", false}, log);
  const std::string ck2 = checkpoint_dir(first.run_dir, 2);
  const auto manifest = core::read_json_file(ck2 + "/manifest.json").at("files");
  for (const char* name : {"actor.pt", "Vl.pt", "Vh.pt", "trainer_state.json"}) {
    ASSERT_TRUE(manifest.contains(name)) << name;
    EXPECT_EQ(manifest[name]["bytes"].get<uintmax_t>(), fs::file_size(ck2 + "/" + name)) << name;
    EXPECT_EQ(manifest[name]["fnv1a64"].get<std::string>(), fnv1a64_hex(ck2 + "/" + name)) << name;
  }
  EXPECT_FALSE(manifest.contains("manifest.json"));
  EXPECT_EQ(checkpoint_damage(ck2), std::nullopt);

  // Killed after a checkpoint 2 whose actor.pt was cut short (checkpoint 3 never written).
  const fs::path run = root_ / "damaged";
  fs::copy(first.run_dir, run, fs::copy_options::recursive);
  fs::remove_all(checkpoint_dir(run.string(), 3));
  fs::remove(done_marker_path(run.string()));
  const std::string actor = checkpoint_dir(run.string(), 2) + "/actor.pt";
  const auto full = fs::file_size(actor);
  truncate_file(actor, full / 2);
  EXPECT_EQ(checkpoint_damage(checkpoint_dir(run.string(), 2)),
            "actor.pt: " + std::to_string(full / 2) + " bytes, the manifest says " +
                std::to_string(full));
  EvalRunOptions eval;
  eval.checkpoint = 2;
  eval.episodes = 1;
  try {
    evaluate_run(run.string(), eval, registries_);
    ADD_FAILURE() << "evaluated a damaged checkpoint";
  } catch (const core::CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find(": checkpoint 2 is damaged (actor.pt: "),
              std::string::npos)
        << e.what();
  }
  // What a kill during a write leaves: a temporary checkpoint folder and a temporary file.
  fs::create_directories(run / "checkpoints" / ".3.tmp.4242.17.0");
  core::write_file_atomic((run / ".metrics.jsonl.tmp.4242.18.1").string(), "partial");
  std::ostringstream resume_log;
  train(load_run_spec(run.string(), registries_), registries_, TrainOptions{run.string(), false},
        resume_log);
  EXPECT_FALSE(fs::exists(run / "checkpoints" / ".3.tmp.4242.17.0"));  // removed on resume
  EXPECT_FALSE(fs::exists(run / ".metrics.jsonl.tmp.4242.18.1"));
  EXPECT_NE(resume_log.str().find("smarl: warning: checkpoint 2 is damaged (actor.pt: "),
            std::string::npos)
      << resume_log.str();
  EXPECT_NE(resume_log.str().find("from iteration 1"), std::string::npos) << resume_log.str();
  EXPECT_EQ(checkpoint_damage(checkpoint_dir(run.string(), 2)), std::nullopt);  // rewritten
  const auto rows_a = core::read_jsonl_metrics(first.run_dir + "/metrics.jsonl");
  const auto rows_b = core::read_jsonl_metrics(run.string() + "/metrics.jsonl");
  ASSERT_EQ(rows_b.size(), rows_a.size());
  for (size_t i = 0; i < rows_a.size(); ++i) {
    for (const char* key : {"Vl/loss", "policy/loss", "Vh/loss_Vh", "eval/reward"}) {
      if (rows_a[i].has(key)) {
        EXPECT_EQ(rows_b[i].get(key), rows_a[i].get(key)) << key << i;
      }
    }
  }

  // A checkpoint from before manifests: the same cut file is named as damage by the loader.
  fs::remove(checkpoint_dir(run.string(), 1) + "/manifest.json");
  truncate_file(checkpoint_dir(run.string(), 1) + "/actor.pt", 100);
  try {
    checkpoint_parameters(checkpoint_dir(run.string(), 1), registries_, spec("a"));
    ADD_FAILURE() << "loaded a cut actor.pt";
  } catch (const core::CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("checkpoint is damaged or incomplete"), std::string::npos)
        << e.what();
  }
}

// A damaged metrics line (not the torn last one) or resolved_config.json stops --resume with the
// file (and line) named, before anything is written.
TEST_F(TrainerTest, ResumeNamesADamagedMetricsLineOrConfigFile) {
  std::ostringstream log;
  const auto first = train(spec("a"), registries_, TrainOptions{"", false}, log);
  const fs::path run = root_ / "bad_metrics";
  fs::copy(first.run_dir, run, fs::copy_options::recursive);
  fs::remove(done_marker_path(run.string()));
  const std::string jsonl = (run / "metrics.jsonl").string();
  std::string text = core::read_file(jsonl);
  const auto second_line = text.find('\n') + 1;
  text.replace(second_line, 10, "#garbage#");
  core::write_file_atomic(jsonl, text);
  try {
    train(load_run_spec(run.string(), registries_), registries_, TrainOptions{run.string(), false},
          log);
    ADD_FAILURE() << "resumed over a damaged metrics file";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find(jsonl + ":2: not a metrics row"), std::string::npos)
        << e.what();
  }
  EXPECT_EQ(core::read_file(jsonl), text);  // untouched
  core::write_file_atomic((run / "resolved_config.json").string(), "{\"name\": \"tiny\",\n  oops");
  try {
    load_run_spec(run.string(), registries_);
    ADD_FAILURE() << "read a damaged resolved_config.json";
  } catch (const core::ConfigError& e) {
    EXPECT_NE(std::string(e.what()).find("resolved_config.json"), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("line 2"), std::string::npos) << e.what();
  }
}

// A full disk while checkpoint 2 is written (the injected ENOSPC of core/atomic_file.h): the run
// stops with one IoError naming the file and the reason, leaves no checkpoint 2 and no temporary
// folder; once there is space, --resume continues from checkpoint 1 to the uninterrupted result.
TEST_F(TrainerTest, AFullDiskStopsTheRunCleanlyAndResumeContinuesAfterSpaceIsFreed) {
  std::ostringstream log;
  const auto whole = train(spec("whole"), registries_, TrainOptions{"", false}, log);
  core::set_write_fault_for_testing([](const std::string& path) {
    return path.find("/checkpoints/.2.tmp") != std::string::npos &&
           path.find("trainer_state.json") != std::string::npos;
  });
  std::string run_dir;
  try {
    train(spec("full"), registries_, TrainOptions{"", false}, log);
    ADD_FAILURE() << "the full disk went unnoticed";
  } catch (const core::IoError& e) {
    EXPECT_NE(
        std::string(e.what()).find("trainer_state.json: write failed: No space left on device"),
        std::string::npos)
        << e.what();
  }
  core::set_write_fault_for_testing({});
  for (const auto& entry : fs::recursive_directory_iterator(root_ / "full")) {
    if (entry.path().filename() == "checkpoints") run_dir = entry.path().parent_path().string();
  }
  ASSERT_FALSE(run_dir.empty());
  EXPECT_EQ(latest_checkpoint(run_dir), 1);
  for (const auto& entry : fs::directory_iterator(run_dir + "/checkpoints")) {
    EXPECT_NE(entry.path().filename().string().front(), '.') << entry.path();  // no temporaries
  }
  EXPECT_FALSE(run_finished(run_dir));
  train(load_run_spec(run_dir, registries_), registries_, TrainOptions{run_dir, false}, log);
  const auto rows_a = core::read_jsonl_metrics(whole.run_dir + "/metrics.jsonl");
  const auto rows_b = core::read_jsonl_metrics(run_dir + "/metrics.jsonl");
  ASSERT_EQ(rows_b.size(), rows_a.size());
  for (size_t i = 0; i < rows_a.size(); ++i) {
    for (const char* key : {"Vl/loss", "policy/loss", "Vh/loss_Vh", "eval/reward"}) {
      if (rows_a[i].has(key)) {
        EXPECT_EQ(rows_b[i].get(key), rows_a[i].get(key)) << key << i;
      }
    }
  }
}

TEST_F(TrainerTest, MinibatchAndChunkMismatchesNameTheKey) {
  std::ostringstream log;
  auto bad_envs = spec("a");
  bad_envs.train.num_envs = 3;  // minibatches of 32 / 16 = 2 episodes
  try {
    train(bad_envs, registries_, TrainOptions{"", false}, log);
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_EQ(e.path(), "train.num_envs");
  }
  EXPECT_FALSE(fs::exists(root_ / "a"));  // refused when the algorithm is built: no run folder
  auto bad_chunks = spec("b");
  bad_chunks.algo_config["rnn_step"] = 7;  // 16 // 7 = 2 chunks of 16 / 2: fine
  EXPECT_NO_THROW(train(bad_chunks, registries_, TrainOptions{"", false}, log));
  bad_chunks.algo_config["rnn_step"] = 5;  // 16 // 5 = 3 unequal chunks
  try {
    train(bad_chunks, registries_, TrainOptions{"", false}, log);
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_EQ(e.path(), "algo.rnn_step");
  }
}

TEST_F(TrainerTest, ResumeRejectsAFolderThatIsNotARun) {
  fs::create_directories(root_ / "empty");
  EXPECT_THROW(load_run_spec((root_ / "empty").string(), registries_), core::CheckpointError);
}

}  // namespace
}  // namespace smarl::experiments
