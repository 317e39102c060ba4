// Runs the built `smarl` binary as a user would and checks its output and exit codes.
#include <sched.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <vector>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/blas_kernels.h"
#include "core/blas_threads.h"
#include "core/config.h"
#include "tests/experiments/smarl_process.h"
#include "tests/testing/test_dir.h"

namespace smarl {
namespace {

using ::testing::HasSubstr;
using testing::run_smarl;
namespace fs = std::filesystem;

// The JSON document a bench subcommand prints after its log lines.
core::Json printed_json(const std::string& output) {
  const size_t start = output.find('{');
  EXPECT_NE(start, std::string::npos) << output;
  return core::Json::parse(output.substr(start == std::string::npos ? 0 : start));
}

class Cli : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::fresh_test_dir("smarl_cli_test");
    plugin_ = std::string("--plugin ") + testing::kTestPlugin;
  }
  void TearDown() override { fs::remove_all(dir_); }
  std::string write(const std::string& name, const std::string& text) {
    std::ofstream(dir_ / name) << text;
    return (dir_ / name).string();
  }
  fs::path dir_;
  std::string plugin_;
};

TEST_F(Cli, VersionNamesTheCommit) {
  const auto out = run_smarl("--version");
  EXPECT_EQ(out.exit_code, 0);
  EXPECT_THAT(out.output, HasSubstr("smarl 0.1.0 (commit "));
}

TEST_F(Cli, CheckAcceptsAValidFile) {
  const auto file = write("good.json", R"({"name": "g", "env": {"id": "PluginEnv"},
      "algo": {"id": "plugin_algo"}, "sweep": {"train.seed": [0, 1, 2]}})");
  const auto out = run_smarl(plugin_ + " check " + file);
  EXPECT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("ok: " + file + " (PluginEnv, plugin_algo, 3 runs)"));
}

// check builds every run's algorithm as a sweep would: a batch layout only the algorithm rejects
// fails there, naming the run, not at train time.
TEST_F(Cli, CheckBuildsEveryRunsAlgorithmAndNamesTheRunItCannotBuild) {
  const auto file = write("layout.json", R"({"name": "l",
      "env": {"id": "LidarSpread", "num_agents": 2, "num_obstacles": 1, "max_steps": 16},
      "algo": {"id": "dgppo", "batch_size": 32, "rnn_step": 8},
      "train": {"num_envs": 2}, "sweep": {"train.num_envs": [2, 3]}})");
  const auto out = run_smarl("check " + file);
  EXPECT_EQ(out.exit_code, 2);
  EXPECT_EQ(out.output, "smarl: error: " + file +
                            ": train.num_envs: 3 envs do not split into minibatches of 2 episodes "
                            "(algo.batch_size 32 / T 16) (sweep run train.num_envs=3)\n");
}

TEST_F(Cli, MisspelledKeyExitsTwoWithOneLineNamingIt) {
  const auto file = write("typo.json", R"({"name": "t", "env": {"id": "PluginEnv"},
      "algo": {"id": "plugin_algo", "lrr": 0.1}})");
  const auto out = run_smarl(plugin_ + " check " + file);
  EXPECT_EQ(out.exit_code, 2);
  EXPECT_EQ(out.output, "smarl: error: " + file + ": algo.lrr: unknown key; allowed: lr, layers\n");
}

TEST_F(Cli, SetOverridesAreValidatedToo) {
  const auto file = write("good.json", R"({"name": "g", "env": {"id": "PluginEnv"},
      "algo": {"id": "plugin_algo"}})");
  const auto out = run_smarl(plugin_ + " check " + file + " --set algo.layers=9");
  EXPECT_EQ(out.exit_code, 2);
  EXPECT_THAT(out.output, HasSubstr("algo.layers: 9 is out of range [1, 8]"));
  EXPECT_EQ(std::count(out.output.begin(), out.output.end(), '\n'), 1);
}

TEST_F(Cli, BadJsonAndMissingFileAndUnknownIdExitTwo) {
  const auto bad = write("bad.json", "{\"name\": ");
  auto out = run_smarl("check " + bad);
  EXPECT_EQ(out.exit_code, 2);
  EXPECT_THAT(out.output, HasSubstr(bad + ": parse error"));
  out = run_smarl("check " + (dir_ / "missing.json").string());
  EXPECT_EQ(out.exit_code, 2);
  const auto unknown = write("unknown.json", R"({"name": "u", "env": {"id": "PluginEnvv"},
      "algo": {"id": "plugin_algo"}})");
  out = run_smarl(plugin_ + " check " + unknown);
  EXPECT_EQ(out.exit_code, 2);
  EXPECT_THAT(out.output, HasSubstr("did you mean 'PluginEnv'?"));
}

TEST_F(Cli, ListShowsPluginEntriesAndBadArgumentsExitTwo) {
  auto out = run_smarl(plugin_ + " list algos");
  EXPECT_EQ(out.exit_code, 0);
  EXPECT_THAT(out.output, HasSubstr("plugin_algo  test plugin algorithm"));
  out = run_smarl(plugin_ + " list envs --defaults");
  EXPECT_THAT(out.output, HasSubstr("{\"num_agents\":3}"));
  out = run_smarl("list widgets");
  EXPECT_EQ(out.exit_code, 2);
  out = run_smarl("frobnicate");
  EXPECT_EQ(out.exit_code, 2);
  out = run_smarl("--plugin /nonexistent.so list envs");
  EXPECT_EQ(out.exit_code, 2);
  EXPECT_THAT(out.output, HasSubstr("cannot load"));
}

// bench env --episodes: exactly K whole episodes per case (K x T iterations), and for a Bullet env
// the microseconds per substep per env, real time / (B x substeps); a LiDAR env has no substeps.
TEST_F(Cli, BenchEnvEpisodesStepsWholeEpisodesAndReportsTheBulletSubstepCost) {
  auto out = run_smarl("bench env --env Transport --agents 2 --batch 2 --threads 1 --episodes 2");
  ASSERT_EQ(out.exit_code, 0) << out.output;
  auto rows = printed_json(out.output).at("results");
  ASSERT_EQ(rows.size(), 1u);
  const auto& row = rows[0];
  EXPECT_EQ(row.at("episodes").get<int>(), 2);
  EXPECT_EQ(row.at("iterations").get<int64_t>(), 2 * 128);  // Transport's T = 128
  EXPECT_EQ(row.at("substeps").get<int>(), 20);
  EXPECT_DOUBLE_EQ(row.at("us_per_substep_per_env").get<double>(),
                   row.at("real_time_s").get<double>() * 1e6 / (2 * 20));
  EXPECT_DOUBLE_EQ(row.at("env_steps_per_s").get<double>(),
                   2 / row.at("real_time_s").get<double>());
  out = run_smarl("bench env --env MPESpread --agents 3 --batch 1 --threads 1 --episodes 1");
  ASSERT_EQ(out.exit_code, 0) << out.output;
  rows = printed_json(out.output).at("results");
  EXPECT_EQ(rows.at(0).at("iterations").get<int64_t>(), 128);
  EXPECT_FALSE(rows.at(0).contains("us_per_substep_per_env"));
  out = run_smarl("bench env --env Transport --episodes -1");
  EXPECT_EQ(out.exit_code, 2);
  EXPECT_THAT(out.output, HasSubstr("--episodes"));
}

// bench env --rounds R: every case's episodes in turn, R times; a case's figures are its median
// round, and the 2-thread case's speed-up is the 1-thread case's seconds over its own, round by
// round. --rounds without --episodes (or with 0 episodes) exits 2.
TEST_F(Cli, BenchEnvRoundsAlternateTheCasesAndTakeTheMedianRound) {
  auto out = run_smarl(
      "bench env --env Transport --agents 2 --batch 2 --threads 1,2 --episodes 1 --rounds 3");
  ASSERT_EQ(out.exit_code, 0) << out.output;
  const auto rows = printed_json(out.output).at("results");
  ASSERT_EQ(rows.size(), 2u);
  std::vector<std::vector<double>> rounds;
  for (const auto& row : rows) {
    EXPECT_EQ(row.at("rounds").get<int>(), 3);
    EXPECT_EQ(row.at("episodes").get<int>(), 1);
    auto each = row.at("env_steps_per_s_rounds").get<std::vector<double>>();
    ASSERT_EQ(each.size(), 3u);
    rounds.push_back(each);
    std::sort(each.begin(), each.end());
    EXPECT_DOUBLE_EQ(row.at("env_steps_per_s").get<double>(), each[1]);
    EXPECT_DOUBLE_EQ(row.at("real_time_s").get<double>(), 2 / each[1]);
    EXPECT_DOUBLE_EQ(row.at("agent_steps_per_s").get<double>(), 2 * 2 * each[1] / 2);
    EXPECT_DOUBLE_EQ(row.at("us_per_substep_per_env").get<double>(),
                     row.at("real_time_s").get<double>() * 1e6 / (2 * 20));
  }
  EXPECT_EQ(rows[0].at("threads").get<int>(), 1);
  EXPECT_FALSE(rows[0].contains("speedup_median"));
  EXPECT_EQ(rows[1].at("threads").get<int>(), 2);
  EXPECT_EQ(rows[1].at("speedup_over_threads").get<int>(), 1);
  auto speedup = rows[1].at("speedup_rounds").get<std::vector<double>>();
  ASSERT_EQ(speedup.size(), 3u);
  for (int r = 0; r < 3; ++r) EXPECT_NEAR(speedup[r], rounds[1][r] / rounds[0][r], 1e-12);
  std::sort(speedup.begin(), speedup.end());
  EXPECT_DOUBLE_EQ(rows[1].at("speedup_median").get<double>(), speedup[1]);

  out = run_smarl("bench env --env Transport --rounds 2");
  EXPECT_EQ(out.exit_code, 2);
  EXPECT_THAT(out.output, HasSubstr("--episodes"));
  out = run_smarl("bench env --env Transport --rounds 2 --episodes 0");
  EXPECT_EQ(out.exit_code, 2);
  EXPECT_THAT(out.output, HasSubstr("--episodes"));
}

// Out-of-range values of the benchmarks' and eval's flags exit 2 with the flag named (bench env
// --batch 0 used to reach an internal check and exit 3).
TEST_F(Cli, OutOfRangeFlagsExitTwoNamingTheFlag) {
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"bench env --batch 0", "--batch"},
      {"bench env --agents 0", "--agents"},
      {"bench env --threads 0", "--threads"},
      {"bench env --min-time -1", "--min-time"},
      {"bench env --rounds -1 --episodes 1", "--rounds"},
      {"bench env --max-agents 0", "--max-agents"},
      {"bench models --batch 0", "--batch"},
      {"bench models --density 1.5", "--density"},
      {"bench models --threads -1", "--threads"},
      {"bench models --network critic", "--network"},
      {"bench matmul --sizes 0", "--sizes"},
      {"bench bullet --agents 0", "--agents"},
      {"bench bullet --worlds 0", "--worlds"},
      {"bench bullet --substeps 0", "--substeps"},
      {"eval some_run --checkpoint -3", "--checkpoint"},
  };
  for (const auto& [args, flag] : cases) {
    const auto out = run_smarl(args);
    EXPECT_EQ(out.exit_code, 2) << args << "\n" << out.output;
    EXPECT_THAT(out.output, HasSubstr(flag)) << args;
  }
}

// bench models --network: only the named network's two cases (forward, forward+backward).
TEST_F(Cli, BenchModelsNetworkKeepsOnlyThatNetworksCases) {
  const auto out = run_smarl("bench models --network Vl --batch 8 --threads 1 --min-time 0.01");
  ASSERT_EQ(out.exit_code, 0) << out.output;
  const auto json = printed_json(out.output);
  const auto& rows = json.at("results");
  ASSERT_EQ(rows.size(), 2u);
  const char* modes[2] = {"forward", "forward_backward"};
  for (int i = 0; i < 2; ++i) {
    EXPECT_EQ(rows[i].at("network").get<std::string>(), "Vl");
    EXPECT_EQ(rows[i].at("mode").get<std::string>(), modes[i]);
    EXPECT_EQ(rows[i].at("batch").get<int>(), 8);
  }
  EXPECT_TRUE(json.at("profiles").empty());
  // The kernel family the figures were measured with, as the process's OpenBLAS names it.
  EXPECT_EQ(json.at("blas_kernels").get<std::string>(), core::blas_kernels());
}

// bench models --profile: per network the op table of four forward+backward passes. Vl has two
// GraphTransformer layers, so its slot attention's backward node runs 2 x 4 = 8 times.
TEST_F(Cli, BenchModelsProfileCountsEachNetworksOps) {
  const auto out =
      run_smarl("bench models --network Vl --batch 8 --threads 1 --min-time 0.01 --profile 1000");
  ASSERT_EQ(out.exit_code, 0) << out.output;
  const auto profiles = printed_json(out.output).at("profiles");
  ASSERT_EQ(profiles.size(), 1u);
  EXPECT_EQ(profiles[0].at("network").get<std::string>(), "Vl");
  EXPECT_EQ(profiles[0].at("passes").get<int>(), 4);
  int64_t slot_attention_backward = -1;
  double previous = 1e30;
  for (const auto& op : profiles[0].at("op_profile").at("ops")) {
    EXPECT_LE(op.at("self_s").get<double>(), previous);  // sorted by self time
    previous = op.at("self_s").get<double>();
    if (op.at("name").get<std::string>().find("SlotAttentionFunction") != std::string::npos) {
      slot_attention_backward = op.at("calls").get<int64_t>();
    }
  }
  EXPECT_EQ(slot_attention_backward, 8);
}

// bench bullet: the bare world with Bullet's default (GJK) and with the analytic sphere-box pairs,
// and PlanarWorld through Bullet's own world and solver (with Bullet's default world settings and
// with PlanarWorld's) and through the planar pipeline.
TEST_F(Cli, BenchBulletTimesTheBareWorldAndPlanarWorldThroughEachPipeline) {
  const auto out = run_smarl("bench bullet --agents 3 --min-time 0.01");
  ASSERT_EQ(out.exit_code, 0) << out.output;
  const auto rows = printed_json(out.output).at("results");
  ASSERT_EQ(rows.size(), 5u);
  const char* worlds[5] = {"bare", "bare", "PlanarWorld", "PlanarWorld", "PlanarWorld"};
  const char* pipelines[5] = {"stock", "stock", "bullet_defaults", "stock", "planar"};
  const char* pairs[5] = {"gjk", "analytic", "analytic", "analytic", "analytic"};
  for (int i = 0; i < 5; ++i) {
    EXPECT_EQ(rows[i].at("N").get<int>(), 3);
    EXPECT_EQ(rows[i].at("world").get<std::string>(), worlds[i]);
    EXPECT_EQ(rows[i].at("pipeline").get<std::string>(), pipelines[i]);
    EXPECT_EQ(rows[i].at("sphere_box").get<std::string>(), pairs[i]);
    EXPECT_EQ(rows[i].at("worlds").get<int>(), 1);
    EXPECT_EQ(rows[i].at("substeps").get<int>(), 20);
    EXPECT_GT(rows[i].at("us_per_substep").get<double>(), 0.0);
    // One world, 20 substeps per timed iteration.
    EXPECT_DOUBLE_EQ(rows[i].at("us_per_substep").get<double>(),
                     rows[i].at("real_time_s").get<double>() * 1e6 / 20.0);
  }
}

// bench bullet --worlds W --substeps S --world K: W copies of each K world stepped in turn, S
// substeps each, per-substep cost over all W x S substeps of an iteration.
TEST_F(Cli, BenchBulletStepsSeveralWorldsInTurn) {
  const auto out = run_smarl(
      "bench bullet --agents 2 --world PlanarWorld --worlds 1,3 --substeps 4 "
      "--min-time 0.01");
  ASSERT_EQ(out.exit_code, 0) << out.output;
  const auto rows = printed_json(out.output).at("results");
  ASSERT_EQ(rows.size(), 6u);  // 3 PlanarWorld pipelines x 2 world counts
  for (size_t i = 0; i < rows.size(); ++i) {
    const int worlds = i < 3 ? 1 : 3;
    EXPECT_EQ(rows[i].at("world").get<std::string>(), "PlanarWorld");
    EXPECT_EQ(rows[i].at("worlds").get<int>(), worlds);
    EXPECT_EQ(rows[i].at("substeps").get<int>(), 4);
    EXPECT_DOUBLE_EQ(rows[i].at("us_per_substep").get<double>(),
                     rows[i].at("real_time_s").get<double>() * 1e6 / (worlds * 4.0));
  }
  EXPECT_EQ(run_smarl("bench bullet --world nothing").exit_code, 2);
}

// `--threads 1` must reach OpenBLAS's own pool, which torch::set_num_threads does not limit: a
// "1-thread" roofline measured on every core made the loop's share of it look half as large.
TEST_F(Cli, BenchMatmulRunsTheBlasOnTheThreadsAsked) {
  if (std::getenv("OPENBLAS_NUM_THREADS") != nullptr || core::blas_threads() == 0) {
    GTEST_SKIP() << "the BLAS's threads are set by the environment or it is not OpenBLAS";
  }
  const auto out = run_smarl("bench matmul --sizes 64 --threads 1 2 --min-time 0");
  ASSERT_EQ(out.exit_code, 0) << out.output;
  const auto rows = printed_json(out.output).at("results");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0].at("threads").get<int>(), 1);
  EXPECT_EQ(rows[0].at("blas_threads").get<int>(), 1);
  // OpenBLAS caps a request at the CPUs it started with (those of its affinity mask).
  cpu_set_t set;
  CPU_ZERO(&set);
  ASSERT_EQ(sched_getaffinity(0, sizeof(set), &set), 0);
  EXPECT_EQ(rows[1].at("blas_threads").get<int>(), std::min(2, CPU_COUNT(&set)));
  EXPECT_GT(rows[0].at("gflops").get<double>(), 0.0);
}

}  // namespace
}  // namespace smarl
