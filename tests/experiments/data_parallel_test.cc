// Data-parallel training through the built binary: two `smarl train` processes on one machine, as
// torchrun or srun would start them (RANK, WORLD_SIZE, MASTER_ADDR, MASTER_PORT), train one run.
#include <pthread.h>
#include <signal.h>
#include <sys/wait.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <limits>
#include <map>
#include <sstream>
#include <thread>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/cpu_set.h"
#include "core/metrics.h"
#include "experiments/child_process.h"
#include "experiments/local_ranks.h"
#include "experiments/rank_sync.h"
#include "experiments/run_folder.h"
#include "experiments/trainer.h"
#include "experiments/registries.h"
#include "tests/experiments/checkpoint_parameters.h"
#include "tests/experiments/smarl_process.h"
#include "tests/testing/allowed_cpus.h"
#include "tests/testing/local_ranks.h"
#include "tests/testing/test_dir.h"

namespace smarl::experiments {
namespace {

using ::testing::HasSubstr;
using ::testing::Not;
namespace fs = std::filesystem;

int free_port() { return free_loopback_port(); }

// A command whose output is read line by line while it runs (popen), for tests that act on a
// running launcher. The command is exec'ed by a shell that first prints its pid, so a test that
// stops early can kill it (SIGKILL; a launcher's ranks end with it).
class RunningCommand {
 public:
  explicit RunningCommand(const std::string& command)
      : pipe_(::popen(("sh -c 'echo pid $$; exec " + command + "' 2>&1").c_str(), "r")) {
    const std::string first = read_until("pid ");
    pid_ = first.empty() ? -1 : static_cast<pid_t>(std::stol(first.substr(4)));
  }
  ~RunningCommand() {
    if (!pipe_) return;
    if (pid_ > 0) ::kill(pid_, SIGKILL);
    finish();
  }
  pid_t pid() const { return pid_; }
  // Reads until a line contains `text`; returns that line ("" at the end of the output).
  std::string read_until(const std::string& text) {
    char line[4096];
    while (pipe_ && std::fgets(line, sizeof(line), pipe_)) {
      output_ += line;
      if (std::string(line).find(text) != std::string::npos) return line;
    }
    return "";
  }
  // Reads the rest and returns the exit code (-1 when a signal ended it).
  int finish() {
    read_until("\x01never\x01");
    const int status = ::pclose(pipe_);
    pipe_ = nullptr;
    return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
  }
  const std::string& output() const { return output_; }

 private:
  FILE* pipe_;
  pid_t pid_ = -1;
  std::string output_;
};

// The pid in a launcher line "smarl: rank R: pid P, CPUs ...".
pid_t pid_in(const std::string& line) {
  const auto at = line.find("pid ");
  return at == std::string::npos ? -1 : static_cast<pid_t>(std::stol(line.substr(at + 4)));
}

// The parent of a process (/proc/PID/stat's fourth field).
pid_t parent_of(pid_t pid) {
  std::ifstream stat("/proc/" + std::to_string(pid) + "/stat");
  std::string text((std::istreambuf_iterator<char>(stat)), std::istreambuf_iterator<char>());
  const auto close = text.rfind(')');
  if (close == std::string::npos) return -1;
  std::istringstream fields(text.substr(close + 2));
  char state;
  pid_t parent = -1;
  fields >> state >> parent;
  return parent;
}

class DataParallel : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = testing::fresh_test_dir("smarl_ddp_test");
    core::Json doc = core::Json::parse(R"({
      "name": "ddp",
      "env": {"id": "LidarSpread", "num_agents": 2, "num_obstacles": 1, "max_steps": 16},
      "algo": {"id": "dgppo", "batch_size": 32, "rnn_step": 8},
      "train": {"iterations": 3, "num_envs": 2, "eval_every": 1, "eval_episodes": 2,
                "save_every": 1, "seed": 3, "num_threads": 1}})");
    doc["train"]["runs_dir"] = (dir_ / "runs").string();
    file_ = (dir_ / "ddp.json").string();
    core::write_file_atomic(file_, doc.dump(2));
  }
  void TearDown() override { fs::remove_all(dir_); }

  // Both ranks of a 2-process run of `args`; extra1 is added to rank 1's command line only, `env`
  // to both ranks' variables.
  std::pair<testing::Outcome, testing::Outcome> two_ranks(const std::string& args,
                                                          const std::string& extra1 = "",
                                                          const std::string& env = "") {
    const std::string common =
        env + (env.empty() ? "" : " ") +
        "WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=" + std::to_string(free_port()) +
        " GLOO_SOCKET_IFNAME=lo SMARL_DIST_TIMEOUT_S=60";
    testing::Outcome rank0, rank1;
    std::thread other([&] { rank1 = testing::run_smarl(args + extra1, "RANK=1 " + common); });
    rank0 = testing::run_smarl(args, "RANK=0 " + common);
    other.join();
    return {rank0, rank1};
  }

  std::vector<std::string> run_folders() const {
    std::vector<std::string> out;
    const fs::path parent = dir_ / "runs" / "ddp" / "dgppo";
    if (!fs::exists(parent)) return out;
    for (const auto& entry : fs::directory_iterator(parent)) out.push_back(entry.path().string());
    return out;
  }

  // The one run folder other than `known` (a second run of the same file).
  std::string other_run_folder(const std::string& known) const {
    std::string other;
    for (const auto& f : run_folders()) {
      if (f != known) other = f;
    }
    return other;
  }

  fs::path dir_;
  std::string file_;
};

TEST_F(DataParallel, TwoRanksTrainOneRunWithEqualNetworksAndEveryRanksSteps) {
  const auto [rank0, rank1] = two_ranks("train " + file_ + " --no-progress");
  ASSERT_EQ(rank0.exit_code, 0) << rank0.output;
  ASSERT_EQ(rank1.exit_code, 0) << rank1.output;
  EXPECT_THAT(rank0.output, HasSubstr("rank 0 of 2: 2 envs; run folder: "));
  EXPECT_THAT(rank1.output, HasSubstr("rank 1 of 2: 2 envs; rank 0 writes the run folder"));
  EXPECT_THAT(rank1.output, HasSubstr("rank 1 of 2: networks equal rank 0's after 3 iterations"));
  EXPECT_THAT(rank0.output, HasSubstr("train 3/3 it"));    // plain progress lines (no terminal)
  EXPECT_THAT(rank1.output, Not(HasSubstr("train 3/3")));  // only rank 0 shows progress
  const auto folders = run_folders();
  ASSERT_EQ(folders.size(), 1u);  // rank 1 wrote nothing
  EXPECT_TRUE(run_finished(folders[0]));
  const auto rows = core::read_jsonl_metrics(folders[0] + "/metrics.jsonl");
  ASSERT_EQ(rows.size(), 4u);
  for (int it = 0; it < 3; ++it) {  // 2 ranks x 2 envs x 16 steps per iteration
    EXPECT_EQ(rows[it].get("env_steps"), 64.0 * (it + 1)) << it;
  }

  // One process with the same file: the same networks at iteration 0 (the same evaluation), but
  // the rollout figures also cover rank 1's episodes, and the averaged step with rank 1's
  // gradients moved the networks elsewhere.
  const auto single = testing::run_smarl("train " + file_ + " --no-progress");
  ASSERT_EQ(single.exit_code, 0) << single.output;
  const std::string single_dir = other_run_folder(folders[0]);
  const auto one = core::read_jsonl_metrics(single_dir + "/metrics.jsonl");
  ASSERT_EQ(one.size(), 4u);
  EXPECT_NE(one[0].get("rollout/reward"), rows[0].get("rollout/reward"));
  EXPECT_EQ(one[0].get("eval/reward"), rows[0].get("eval/reward"));
  EXPECT_NE(one[1].get("eval/reward"), rows[1].get("eval/reward"));
  EXPECT_EQ(one[0].get("env_steps"), 32.0);
}

TEST_F(DataParallel, BothRanksResumeAKilledRunFromItsLastCheckpoint) {
  auto [first0, first1] = two_ranks("train " + file_ + " --no-progress");
  ASSERT_EQ(first0.exit_code, 0) << first0.output;
  ASSERT_EQ(first1.exit_code, 0) << first1.output;
  const std::string run = run_folders().at(0);
  const auto registries = make_builtin_registries();
  const auto uninterrupted_rows = core::read_jsonl_metrics(run + "/metrics.jsonl");
  const auto uninterrupted_params = testing::checkpoint_parameters(checkpoint_dir(run, 3), registries,
                                                                   load_run_spec(run, registries));
  // As if killed after checkpoint 2: the final checkpoint, row and done.json are lost.
  fs::remove_all(checkpoint_dir(run, 3));
  fs::remove(done_marker_path(run));
  const auto [again0, again1] = two_ranks("train --no-progress --resume " + run);
  ASSERT_EQ(again0.exit_code, 0) << again0.output;
  ASSERT_EQ(again1.exit_code, 0) << again1.output;
  EXPECT_THAT(again0.output, HasSubstr("resuming " + run + " from iteration 2"));
  EXPECT_THAT(again1.output, HasSubstr("resuming " + run + " from iteration 2"));
  EXPECT_THAT(again1.output, HasSubstr("networks equal rank 0's after 3 iterations"));
  EXPECT_TRUE(run_finished(run));
  const auto rows = core::read_jsonl_metrics(run + "/metrics.jsonl");
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[3].get("env_steps"), 192.0);
  // The resumed iteration is the uninterrupted one: every figure but the timings, and the networks,
  // bit for bit.
  // Rows 2 (the resumed iteration's rollout and update) and 3 (the final evaluation).
  ASSERT_EQ(uninterrupted_rows.size(), 4u);
  int compared = 0;
  for (const size_t row : {2u, 3u}) {
    for (const auto& [key, value] : uninterrupted_rows[row].items()) {
      if (key.rfind("time/", 0) == 0 || key == "wall_time" || key == "compute/gflops") continue;
      ASSERT_TRUE(rows[row].has(key)) << key;
      EXPECT_EQ(rows[row].get(key), value) << key << " row " << row;
      ++compared;
    }
  }
  EXPECT_GT(compared, 40);
  const auto resumed_params =
      testing::checkpoint_parameters(checkpoint_dir(run, 3), registries, load_run_spec(run, registries));
  ASSERT_EQ(resumed_params.size(), uninterrupted_params.size());
  for (size_t i = 0; i < resumed_params.size(); ++i) {
    EXPECT_TRUE(torch::equal(resumed_params[i], uninterrupted_params[i])) << "parameter " << i;
  }
}

TEST_F(DataParallel, ARankWithAnotherConfigurationStopsEveryRankBeforeTraining) {
  const auto [rank0, rank1] =
      two_ranks("train " + file_ + " --no-progress", " --set algo.lr_actor=0.003");
  EXPECT_EQ(rank0.exit_code, 2) << rank0.output;
  EXPECT_EQ(rank1.exit_code, 2) << rank1.output;
  EXPECT_THAT(rank1.output, HasSubstr("rank 1 of 2 (torchrun): joining the group at 127.0.0.1:"));
  EXPECT_THAT(rank1.output,
              HasSubstr("\nsmarl: error: rank 1: its configuration differs from rank 0's (every "
                        "rank must train the same experiment with the same --set values)\n"));
  EXPECT_THAT(rank0.output, HasSubstr("\nsmarl: error: rank 0: 1 rank(s) started with another "
                                      "configuration than rank 0's; every rank stops\n"));
  EXPECT_TRUE(run_folders().empty());  // nothing was written
}

TEST_F(DataParallel, ARankResumingWhileAnotherStartsAfreshStopsEveryRank) {
  auto [first0, first1] = two_ranks("train " + file_ + " --no-progress");
  ASSERT_EQ(first0.exit_code, 0) << first0.output;
  const std::string run = run_folders().at(0);
  const std::string common =
      "WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=" + std::to_string(free_port()) +
      " GLOO_SOCKET_IFNAME=lo SMARL_DIST_TIMEOUT_S=60";
  testing::Outcome rank0, rank1;
  std::thread other([&] {
    rank1 = testing::run_smarl("train --no-progress --resume " + run, "RANK=1 " + common);
  });
  rank0 = testing::run_smarl("train " + file_ + " --no-progress", "RANK=0 " + common);
  other.join();
  EXPECT_EQ(rank0.exit_code, 2) << rank0.output;
  EXPECT_EQ(rank1.exit_code, 2) << rank1.output;
  EXPECT_THAT(rank1.output, HasSubstr("rank 1: its start (fresh or resumed, and the iteration) "
                                      "differs from rank 0's"));
  EXPECT_THAT(rank0.output,
              HasSubstr("rank 0: 1 rank(s) started with another start (fresh or "
                        "resumed, and the iteration) than rank 0's; every rank stops"));
  EXPECT_EQ(run_folders().size(), 1u);  // rank 0 created no second run folder
}

TEST_F(DataParallel, InconsistentLaunchVariablesFailWithOneLine) {
  const auto out = testing::run_smarl("train " + file_, "RANK=0 WORLD_SIZE=2");
  EXPECT_EQ(out.exit_code, 2);
  EXPECT_EQ(out.output,
            "smarl: error: MASTER_ADDR: not set: 2 ranks need the address of rank "
            "0's host\n");
}

TEST_F(DataParallel, NprocStartsTheRanksItselfAndTrainsAsAManualLaunchDoes) {
  const auto launched =
      testing::run_smarl("train " + file_ + " --no-progress --nproc 2", "SMARL_DIST_TIMEOUT_S=60");
  ASSERT_EQ(launched.exit_code, 0) << launched.output;
  EXPECT_THAT(launched.output, HasSubstr("smarl: starting 2 ranks of one run on 127.0.0.1:"));
  EXPECT_THAT(launched.output, HasSubstr("smarl: rank 1: pid "));
  EXPECT_THAT(launched.output,
              HasSubstr("rank 1 of 2: networks equal rank 0's after 3 iterations"));
  const auto folders = run_folders();
  ASSERT_EQ(folders.size(), 1u);
  const auto rows = core::read_jsonl_metrics(folders[0] + "/metrics.jsonl");
  ASSERT_EQ(rows.size(), 4u);
  EXPECT_EQ(rows[2].get("env_steps"), 192.0);  // 2 ranks x 2 envs x 16 steps x 3 iterations
  EXPECT_EQ(rows[2].get("extra_env_steps"), 192.0);  // DGPPO's deterministic rollouts, as many

  // The same file (one thread per rank) started by hand as two ranks gives the same numbers.
  const auto [rank0, rank1] = two_ranks("train " + file_ + " --no-progress");
  ASSERT_EQ(rank0.exit_code, 0) << rank0.output;
  ASSERT_EQ(rank1.exit_code, 0) << rank1.output;
  const std::string manual = other_run_folder(folders[0]);
  const auto by_hand = core::read_jsonl_metrics(manual + "/metrics.jsonl");
  ASSERT_EQ(by_hand.size(), 4u);
  for (const char* key : {"rollout/reward", "eval/reward", "Vl/loss", "Vh/loss_Vh"}) {
    EXPECT_EQ(by_hand[2].get(key), rows[2].get(key)) << key;
  }
}

TEST_F(DataParallel, NprocStopsTheOtherRanksWhenOneDies) {
  // Rank 0 would wait 300 s for a dead rank 1; the launcher stops it at once.
  const auto started = std::chrono::steady_clock::now();
  RunningCommand launcher("env SMARL_DIST_TIMEOUT_S=300 " + std::string(testing::kSmarlBinary) +
                          " train " + file_ +
                          " --no-progress --nproc 2 --set train.iterations=400");
  const pid_t rank1 = pid_in(launcher.read_until("smarl: rank 1: pid "));
  ASSERT_GT(rank1, 0) << launcher.output();
  ::kill(rank1, SIGKILL);
  EXPECT_EQ(launcher.finish(), 128 + SIGKILL) << launcher.output();
  EXPECT_THAT(launcher.output(), HasSubstr("smarl: rank 1 ended (killed by signal 9 (Killed)); "
                                           "stopping the other ranks"));
  EXPECT_LT(std::chrono::steady_clock::now() - started, std::chrono::seconds(120));
  for (const auto& folder : run_folders()) EXPECT_FALSE(run_finished(folder));
}

TEST_F(DataParallel, NprocPassesATerminateSignalOnToEveryRank) {
  // Also when the signal comes right after the start, before the ranks' programs run: a rank
  // that missed it would wait 300 s for the others.
  const auto started = std::chrono::steady_clock::now();
  RunningCommand launcher("env SMARL_DIST_TIMEOUT_S=300 " + std::string(testing::kSmarlBinary) +
                          " train " + file_ +
                          " --no-progress --nproc 2 --set train.iterations=400");
  const pid_t rank0 = pid_in(launcher.read_until("smarl: rank 0: pid "));
  const pid_t rank1 = pid_in(launcher.read_until("smarl: rank 1: pid "));
  ASSERT_GT(rank1, 0) << launcher.output();
  ASSERT_EQ(parent_of(rank0), launcher.pid());
  ASSERT_EQ(parent_of(rank1), launcher.pid());
  ::kill(launcher.pid(), SIGTERM);  // as Slurm or `kill` would end the job
  // A rank that had not yet joined its group ends at once (killed by signal 15); one already
  // training stops with a checkpoint (exit 75): either way every rank is gone in time.
  const int status = launcher.finish();
  EXPECT_TRUE(status == 128 + SIGTERM || status == 75) << status << "\n" << launcher.output();
  EXPECT_LT(std::chrono::steady_clock::now() - started, std::chrono::seconds(120));
  EXPECT_NE(::kill(rank0, 0), 0);  // both ranks are gone (reaped by the launcher)
  EXPECT_NE(::kill(rank1, 0), 0);
}

TEST_F(DataParallel, NprocPinsEachRankToItsShareOfTheCpus) {
  RunningCommand launcher("env SMARL_DIST_TIMEOUT_S=300 " + std::string(testing::kSmarlBinary) +
                          " train " + file_ +
                          " --no-progress --nproc 2 --set train.iterations=400");
  const pid_t rank0 = pid_in(launcher.read_until("smarl: rank 0: pid "));
  const pid_t rank1 = pid_in(launcher.read_until("smarl: rank 1: pid "));
  ASSERT_GT(rank1, 0) << launcher.output();
  for (int ranks_up = 0; ranks_up < 2; ++ranks_up) {  // both programs run (affinity set)
    ASSERT_NE(launcher.read_until(" of 2: 2 envs; "), "") << launcher.output();
  }
  const auto shares = share_cpus(core::affinity_cpus(), 2);
  EXPECT_EQ(testing::allowed_cpus(rank0), shares[0]);
  EXPECT_EQ(testing::allowed_cpus(rank1), shares[1]);
  // Both ranks train: the forwarded SIGTERM stops them after the same iteration with a
  // checkpoint (exit 75), the launcher's status too.
  ::kill(launcher.pid(), SIGTERM);
  EXPECT_EQ(launcher.finish(), 75) << launcher.output();
  EXPECT_THAT(launcher.output(), HasSubstr("stopped by SIGTERM after iteration "));
  EXPECT_THAT(launcher.output(), HasSubstr("stopped with a checkpoint (exit 75)"));
}

TEST(StartChild, TheChildStartsWithNoSignalBlockedAndKeepsTheIgnoredOnes) {
  const auto dir = testing::fresh_test_dir("smarl_start_child_test");
  sigset_t term, before;
  sigemptyset(&term);
  sigaddset(&term, SIGTERM);
  ::pthread_sigmask(SIG_BLOCK, &term, &before);
  struct sigaction ignore {
  }, previous{};
  ignore.sa_handler = SIG_IGN;
  ::sigaction(SIGHUP, &ignore, &previous);
  ChildSpec child;
  child.argv = {"cat", "/proc/self/status"};
  child.log_file = (dir / "status.txt").string();
  const auto exit = run_child(child);
  ::sigaction(SIGHUP, &previous, nullptr);
  ::pthread_sigmask(SIG_SETMASK, &before, nullptr);
  ASSERT_EQ(exit.exit_code, 0);
  std::ifstream in(child.log_file);
  std::string line, blocked, ignored;
  while (std::getline(in, line)) {
    if (line.rfind("SigBlk:", 0) == 0) blocked = line.substr(7);
    if (line.rfind("SigIgn:", 0) == 0) ignored = line.substr(7);
  }
  fs::remove_all(dir);
  EXPECT_EQ(std::stoull(blocked, nullptr, 16), 0u);                           // SIGTERM unblocked
  EXPECT_NE(std::stoull(ignored, nullptr, 16) & (1ull << (SIGHUP - 1)), 0u);  // still ignored
}

TEST(SmarlCommand, PassesEveryPluginInOrderBeforeTheSubcommand) {
  EXPECT_EQ(smarl_command("/opt/smarl", {"a.so", "b/c.so"}),
            (std::vector<std::string>{"/opt/smarl", "--plugin", "a.so", "--plugin", "b/c.so"}));
  EXPECT_EQ(smarl_command("smarl", {}), std::vector<std::string>{"smarl"});
}

TEST_F(DataParallel, NprocRefusesTooFewRanksAndAProcessThatIsAlreadyARank) {
  const auto zero = testing::run_smarl("train " + file_ + " --nproc 0");
  EXPECT_EQ(zero.exit_code, 2);
  EXPECT_EQ(zero.output,
            "smarl: error: --nproc: 0: needs at least 2 ranks (1 is a plain `smarl "
            "train`)\n");
  const auto nested = testing::run_smarl("train " + file_ + " --nproc 2",
                                         "RANK=1 WORLD_SIZE=2 MASTER_ADDR=127.0.0.1 MASTER_PORT=1");
  EXPECT_EQ(nested.exit_code, 2);
  EXPECT_EQ(nested.output,
            "smarl: error: --nproc: this process is already rank 1 of 2 (torchrun "
            "variables); start one process per rank, or --nproc without them\n");
  EXPECT_TRUE(run_folders().empty());
}

TEST_F(DataParallel, BenchTrainReportsEachCasesLoopThroughputAndLeavesNoRunBehind) {
  const fs::path scratch = dir_ / "tmp";
  fs::create_directories(scratch);
  const auto out =
      testing::run_smarl("bench train " + file_ + " --iterations 2 --nproc 1 --nproc 2",
                         "SMARL_DIST_TIMEOUT_S=60 TMPDIR=" + scratch.string());
  ASSERT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("bench train: case 2/2: 2 rank(s), BLAS threads as set, 2 "
                                    "iterations\n"));
  const auto json_at = out.output.find("\n{");
  ASSERT_NE(json_at, std::string::npos) << out.output;
  const auto rows = core::Json::parse(out.output.substr(json_at + 1)).at("results");
  ASSERT_EQ(rows.size(), 2u);
  // One iteration is 2 envs x 16 steps per rank.
  const double steps[2] = {32.0, 64.0};
  for (int i = 0; i < 2; ++i) {
    const auto& row = rows[i];
    EXPECT_EQ(row.at("nproc").get<int>(), i + 1);
    EXPECT_EQ(row.at("iterations").get<double>(), 2.0);
    EXPECT_EQ(row.at("env_steps_per_iteration").get<double>(), steps[i]);
    EXPECT_EQ(row.at("warmup_iterations_left_out").get<int>(), 1);
    EXPECT_EQ(row.at("blas_threads_used").get<int>(), 1);  // smarl's one BLAS thread
    const double iteration_s =
        row.at("mean_collect_s").get<double>() + row.at("mean_update_s").get<double>();
    EXPECT_DOUBLE_EQ(row.at("iteration_s").get<double>(), iteration_s);
    EXPECT_DOUBLE_EQ(row.at("env_steps_per_s").get<double>(), steps[i] / iteration_s);
    // One timed iteration (the first left out): its seconds are the mean, median and minimum.
    const auto each = row.at("iteration_s_each").get<std::vector<double>>();
    ASSERT_EQ(each.size(), 1u);
    EXPECT_NEAR(each[0], iteration_s, 1e-12);
    EXPECT_EQ(row.at("iteration_s_median").get<double>(), each[0]);
    EXPECT_EQ(row.at("iteration_s_min").get<double>(), each[0]);
    EXPECT_GT(row.at("mean_det_rollout_s").get<double>(), 0.0);  // DGPPO's, inside the update
    // DGPPO's parts of the update, each timed on its own, add up to at most the whole.
    const auto& phase = row.at("mean_phase_s");
    EXPECT_DOUBLE_EQ(phase.at("time/update").get<double>(), row.at("mean_update_s").get<double>());
    double parts = 0.0;
    for (const char* key : {"time/det_rollout", "time/advantages", "time/update_Vl",
                            "time/update_Vh", "time/update_policy"}) {
      ASSERT_TRUE(phase.contains(key)) << key;
      EXPECT_GT(phase.at(key).get<double>(), 0.0) << key;
      parts += phase.at(key).get<double>();
    }
    EXPECT_LE(parts, row.at("mean_update_s").get<double>());
    EXPECT_FALSE(phase.contains("time/eval"));
    // Two ranks log the seconds in their collectives, within the iteration; one rank has none.
    EXPECT_EQ(phase.contains("time/collectives"), i == 1);
    if (i == 1) {
      EXPECT_GT(phase.at("time/collectives").get<double>(), 0.0);
      EXPECT_LT(phase.at("time/collectives").get<double>(), iteration_s);
    }
    EXPECT_DOUBLE_EQ(
        row.at("env_steps_per_s_ratio").get<double>(),
        row.at("env_steps_per_s").get<double>() / rows[0].at("env_steps_per_s").get<double>());
  }
  // Each rank runs the same networks on as many graphs: twice the FLOP per iteration with two.
  const double gflop = rows[0].at("gflop_per_iteration").get<double>();
  EXPECT_GT(gflop, 0.0);
  EXPECT_DOUBLE_EQ(rows[1].at("gflop_per_iteration").get<double>(), 2.0 * gflop);
  const auto json = core::Json::parse(out.output.substr(json_at + 1));
  // The roofline is one thread's: LibTorch's and the BLAS's (OpenBLAS: 1; another BLAS: 0).
  if (std::getenv("OPENBLAS_NUM_THREADS") == nullptr) {
    EXPECT_LE(json.at("matmul_blas_threads").get<int>(), 1);
  }
  const double roofline = std::max(json.at("matmul_gflops_1_thread").at("n=256").get<double>(),
                                   json.at("matmul_gflops_1_thread").at("n=1024").get<double>());
  for (int i = 0; i < 2; ++i) {
    const double gflops =
        rows[i].at("gflop_per_iteration").get<double>() / rows[i].at("iteration_s").get<double>();
    EXPECT_DOUBLE_EQ(rows[i].at("gflops").get<double>(), gflops);
    EXPECT_DOUBLE_EQ(rows[i].at("gflops_per_rank_over_matmul").get<double>(),
                     gflops / (i + 1) / roofline);
  }
  EXPECT_TRUE(run_folders().empty());  // the cases trained in a temporary folder
  EXPECT_TRUE(fs::is_empty(scratch));  // its temporary folder is gone
  const auto missing = testing::run_smarl("bench train no_such_experiment --iterations 1");
  EXPECT_EQ(missing.exit_code, 2);
  EXPECT_THAT(missing.output, HasSubstr("no_such_experiment"));
}

TEST_F(DataParallel, BenchTrainProfileListsTheCostliestOpsBySelfTime) {
  const auto out = testing::run_smarl("bench train " + file_ + " --iterations 3 --profile 4");
  ASSERT_EQ(out.exit_code, 0) << out.output;
  const auto json_at = out.output.find("\n{");
  ASSERT_NE(json_at, std::string::npos) << out.output;
  const auto row = core::Json::parse(out.output.substr(json_at + 1)).at("results").at(0);
  // Two timed iterations: their seconds average to iteration_s; the median of two is their mean.
  const auto each = row.at("iteration_s_each").get<std::vector<double>>();
  ASSERT_EQ(each.size(), 2u);
  EXPECT_NEAR(0.5 * (each[0] + each[1]), row.at("iteration_s").get<double>(), 1e-12);
  EXPECT_NEAR(row.at("iteration_s_median").get<double>(), 0.5 * (each[0] + each[1]), 1e-12);
  EXPECT_EQ(row.at("iteration_s_min").get<double>(), std::min(each[0], each[1]));
  const auto& profile = row.at("op_profile");
  const auto& ops = profile.at("ops");
  ASSERT_EQ(ops.size(), 4u);
  double shares = 0.0;
  for (size_t i = 0; i < ops.size(); ++i) {
    EXPECT_GT(ops[i].at("calls").get<int64_t>(), 0);
    EXPECT_GE(ops[i].at("total_s").get<double>(), ops[i].at("self_s").get<double>());
    EXPECT_DOUBLE_EQ(ops[i].at("self_share").get<double>(),
                     ops[i].at("self_s").get<double>() / profile.at("profiled_s").get<double>());
    if (i > 0) {
      EXPECT_LE(ops[i].at("self_s").get<double>(), ops[i - 1].at("self_s").get<double>());
    }
    shares += ops[i].at("self_share").get<double>();
  }
  EXPECT_LE(shares, 1.0 + 1e-12);
  // smarl's own spans, apart from the ops, with the ops they ran. Iterations 1 and 2 are
  // profiled; each is one epoch of one minibatch (2 envs x 16 steps = batch_size 32): one
  // backward pass each of Vl, Vh and the actor and one optimiser step for the three, a training and
  // a deterministic rollout of 16 steps, one constraint GAE and two λ-returns (the cost advantage's
  // and the GAE's own).
  std::map<std::string, core::Json> scopes;
  double previous_total = std::numeric_limits<double>::infinity();
  for (const auto& scope : profile.at("scopes")) {
    const auto name = scope.at("name").get<std::string>();
    EXPECT_EQ(name.rfind("smarl/", 0), 0u) << name;
    EXPECT_GE(scope.at("total_s").get<double>(), scope.at("self_s").get<double>()) << name;
    EXPECT_LE(scope.at("total_s").get<double>(), previous_total) << name;
    previous_total = scope.at("total_s").get<double>();
    scopes[name] = scope;
  }
  for (const auto& op : ops) EXPECT_NE(op.at("name").get<std::string>().rfind("smarl/", 0), 0u);
  const std::map<std::string, int64_t> expected_calls = {{"smarl/optimizer_step", 2},
                                                         {"smarl/backward", 6},
                                                         {"smarl/update_vl", 2},
                                                         {"smarl/update_vh", 2},
                                                         {"smarl/update_policy", 2},
                                                         {"smarl/collect", 2},
                                                         {"smarl/collect_deterministic", 2},
                                                         {"smarl/rollout_policy", 64},
                                                         {"smarl/env_step", 64},
                                                         {"smarl/dec_ocp_gae", 2},
                                                         {"smarl/lambda_return", 4}};
  for (const auto& [name, calls] : expected_calls) {
    ASSERT_TRUE(scopes.count(name)) << name;
    EXPECT_EQ(scopes[name].at("calls").get<int64_t>(), calls) << name;
  }
  // Spans nest: a rollout runs its policy and env steps; an update runs its backward pass and
  // optimiser step, which run ATen ops.
  const auto nested = [&](const char* name) {
    return scopes[name].at("nested_calls").get<int64_t>();
  };
  EXPECT_GT(nested("smarl/collect"), 64 + 64);
  EXPECT_GT(nested("smarl/optimizer_step"), 0);
  EXPECT_GT(nested("smarl/backward"), 0);
  EXPECT_TRUE(run_folders().empty());
}

TEST(AverageOverRanks, EveryRankLogsTheMeanOfItsFiguresAndTheSameKeysAreRequired) {
  std::vector<core::MetricsRow> out(2);
  testing::run_local_ranks("average_rows", 2, [&](std::shared_ptr<core::Communicator> ranks) {
    const int r = ranks->rank();
    core::MetricsRow row;
    row.set("Vl/loss", 1.0 + 2.0 * r).set("policy/entropy", 10.0 * r).set("Vl/grad_norm", 0.3);
    row.set("time/update_Vl", 1.0 + r);  // a timing: each rank keeps its own
    out[r] = average_over_ranks(row, *ranks);
  });
  for (int r = 0; r < 2; ++r) EXPECT_EQ(out[r].get("time/update_Vl"), 1.0 + r);
  for (const auto& row : out) {
    ASSERT_EQ(row.items().size(), 4u);
    EXPECT_EQ(row.items()[0].first, "Vl/loss");
    EXPECT_EQ(row.get("Vl/loss"), 2.0);
    EXPECT_EQ(row.get("policy/entropy"), 5.0);
    EXPECT_EQ(row.get("Vl/grad_norm"), 0.3);  // shared by both: bit for bit
  }
  std::vector<std::string> errors(2);
  testing::run_local_ranks("average_rows_keys", 2, [&](std::shared_ptr<core::Communicator> ranks) {
    core::MetricsRow row;
    row.set("Vl/loss", 1.0);
    if (ranks->rank() == 1) row.set("Vh/loss_Vh", 2.0);
    try {
      average_over_ranks(row, *ranks);
    } catch (const core::Error& e) {
      errors[ranks->rank()] = e.what();
    }
  });
  EXPECT_EQ(errors[1],
            "rank 1: its set of logged update keys differs from rank 0's (every rank "
            "must run the same algorithm and binary)");
  EXPECT_THAT(errors[0], HasSubstr("rank 0: 1 rank(s) started with another set of logged update "
                                   "keys than rank 0's; every rank stops"));
}

TEST(ShareCpus, GivesEachRankConsecutiveCpusAndWrapsWhenRanksOutnumberThem) {
  using Shares = std::vector<std::vector<int>>;
  EXPECT_EQ(share_cpus({0, 1, 2, 3, 4}, 2), (Shares{{0, 1, 2}, {3, 4}}));
  EXPECT_EQ(share_cpus({2, 3, 6, 7}, 4), (Shares{{2}, {3}, {6}, {7}}));
  EXPECT_EQ(share_cpus({0, 1}, 3), (Shares{{0}, {1}, {0}}));
}

}  // namespace
}  // namespace smarl::experiments
