// smarl eval's library side: a checkpoint evaluated as trained reproduces the trainer's final
// evaluation, more agents keep the trained densities on request, and bad requests fail clearly.
#include "experiments/evaluate_run.h"

#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <functional>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "experiments/checkpoint_averaging.h"
#include "experiments/checkpoint_manifest.h"
#include "experiments/checkpoint_selection.h"
#include "experiments/deployed_policy.h"
#include "experiments/run_folder.h"
#include "experiments/scaling_study.h"
#include "experiments/trainer.h"
#include "tests/experiments/smarl_process.h"

namespace smarl::experiments {
namespace {

using ::testing::HasSubstr;
namespace fs = std::filesystem;

class EvaluateRun : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    // One folder per process (a test binary may run beside another one on this suite).
    root_ = new fs::path(fs::temp_directory_path() /
                         ("smarl_evaluate_run_test_" + std::to_string(::getpid())));
    fs::remove_all(*root_);
    registries_ = new Registries(make_builtin_registries());
    core::Json doc = core::Json::parse(R"({
      "name": "gen",
      "env": {"id": "LidarSpread", "num_agents": 2, "num_obstacles": 1, "max_steps": 16},
      "algo": {"id": "dgppo", "batch_size": 32, "rnn_step": 8},
      "train": {"iterations": 1, "num_envs": 2, "eval_every": 1, "eval_episodes": 3,
                "save_every": 1, "seed": 3, "num_threads": 1}})");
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
  static fs::path* root_;
  static Registries* registries_;
  static std::string* run_;
};
fs::path* EvaluateRun::root_ = nullptr;
Registries* EvaluateRun::registries_ = nullptr;
std::string* EvaluateRun::run_ = nullptr;

TEST_F(EvaluateRun, AsTrainedItReproducesTheTrainersFinalEvaluation) {
  EvalRunOptions options;
  options.episodes = 3;  // the run's eval_episodes and seed: the trainer's fixed episodes
  options.seed = 3;
  const auto result = evaluate_run(*run_, options, *registries_);
  EXPECT_EQ(result.checkpoint, 1);
  EXPECT_EQ(result.num_agents, 2);
  const auto done = core::read_json_file(done_marker_path(*run_));
  EXPECT_EQ(result.eval.metrics.reward, done["eval/reward"].get<double>());
  EXPECT_EQ(result.eval.metrics.safe_rate, done["eval/safe_rate"].get<double>());
  // The trainer's evaluation rows carry eval/goal_rate too (done.json copies the final row's).
  ASSERT_TRUE(result.eval.metrics.goal_rate.has_value());
  EXPECT_EQ(*result.eval.metrics.goal_rate, done["eval/goal_rate"].get<double>());
  EXPECT_EQ(result.json_path, *run_ + "/eval/ckpt1_n2_ep3_seed3.json");  // not the default seed
  const auto written = core::read_json_file(result.json_path);
  EXPECT_EQ(written["episode_rewards"].size(), 3u);
  // The normalised cost: the task cost over the idle episodes' (the rewards are all negative here).
  ASSERT_EQ(written["episode_idle_rewards"].size(), 3u);
  double cost = 0, idle = 0;
  for (int e = 0; e < 3; ++e) {
    cost -= written["episode_rewards"][e].get<double>();
    idle -= written["episode_idle_rewards"][e].get<double>();
  }
  EXPECT_NEAR(written["metrics"]["normalized_cost"].get<double>(), cost / idle, 1e-12);
  EXPECT_DOUBLE_EQ(written["metrics"]["normalized_cost"].get<double>(), result.eval.normalized_cost);
  EXPECT_EQ(written["episode_goal_rates"].size(), 3u);
  EXPECT_EQ(written["metrics"]["goal_rate"].get<double>(), *result.eval.metrics.goal_rate);
  EXPECT_EQ(written["env"]["num_agents"], 2);
  // The idle episodes' safe rate, and the unsafe (episode, agent) pairs by first unsafe step:
  // the counts add up to the pairs safe_rate calls unsafe.
  EXPECT_EQ(written["metrics"]["idle_safe_rate"].get<double>(), result.eval.idle_safe_rate);
  EXPECT_GE(result.eval.idle_safe_rate, 0.0);
  const auto& onset = written["first_unsafe_steps"];
  EXPECT_EQ(onset["bin_edges"].get<std::vector<int64_t>>(),
            result.eval.metrics.first_unsafe_step_edges);
  int64_t unsafe_pairs = 0;
  for (const auto& count : onset["unsafe_agents"]) unsafe_pairs += count.get<int64_t>();
  EXPECT_DOUBLE_EQ(static_cast<double>(unsafe_pairs),
                   (1.0 - result.eval.metrics.safe_rate) * 3 * 2);
  // LiDAR agents move: their mean speed, within the double integrator's |v| <= 0.5 sqrt 2.
  ASSERT_TRUE(result.eval.metrics.mean_speed.has_value());
  EXPECT_EQ(written["metrics"]["mean_speed"].get<double>(), *result.eval.metrics.mean_speed);
  EXPECT_GT(*result.eval.metrics.mean_speed, 0.0);
  EXPECT_LE(*result.eval.metrics.mean_speed, 0.5 * std::sqrt(2.0) + 1e-6);
  EXPECT_EQ(written["metrics"]["first_unsafe_speed"].is_null(),
            !result.eval.metrics.first_unsafe_speed.has_value());
}

TEST_F(EvaluateRun, MoreAgentsKeepTheTrainedDensitiesOnRequest) {
  EvalRunOptions options;
  options.episodes = 2;
  options.agents = 8;  // 4x the agents: area x2, obstacles x4
  options.keep_density = true;
  auto result = evaluate_run(*run_, options, *registries_);
  EXPECT_EQ(result.num_agents, 8);
  EXPECT_DOUBLE_EQ(result.env_config["area_size"].get<double>(), 3.0);
  EXPECT_EQ(result.env_config["num_obstacles"], 4);
  EXPECT_EQ(result.json_path, *run_ + "/eval/ckpt1_n8_ep2_density.json");
  EXPECT_EQ(result.eval.episode_safe_rates.size(), 2u);
  // An explicit obstacle count wins over the scaling; env overrides apply last.
  options.obstacles = 0;
  options.env_overrides = {"comm_radius=0.75"};
  result = evaluate_run(*run_, options, *registries_);
  EXPECT_EQ(result.env_config["num_obstacles"], 0);
  EXPECT_DOUBLE_EQ(result.env_config["comm_radius"].get<double>(), 0.75);
  EXPECT_THAT(result.json_path, HasSubstr("ckpt1_n8_ep2_obs0_density_set"));
  // Without keep_density only the count changes.
  EvalRunOptions plain;
  plain.episodes = 2;
  plain.agents = 8;
  result = evaluate_run(*run_, plain, *registries_);
  EXPECT_DOUBLE_EQ(result.env_config["area_size"].get<double>(), 1.5);
  EXPECT_EQ(result.env_config["num_obstacles"], 1);
}

// `smarl bench eval` (tools/cli/bench_eval.cc): one row per N in increasing order, at the kept
// densities (8 agents: area 3, 4 obstacles), with the time per agent-step consistent with its
// seconds, a peak memory above LibTorch's own, and nothing written to the run folder.
TEST_F(EvaluateRun, BenchEvalTimesEachAgentCountAndWritesNothing) {
  const auto before = fs::exists(*run_ + "/eval") ? std::distance(fs::directory_iterator(*run_ + "/eval"),
                                                                  fs::directory_iterator{})
                                                  : 0;
  const auto out = testing::run_smarl("bench eval " + *run_ + " --agents 8 --agents 2 --episodes 2");
  ASSERT_EQ(out.exit_code, 0) << out.output;
  const auto json = core::Json::parse(out.output.substr(out.output.find("{\n")));
  const auto& rows = json.at("results");
  ASSERT_EQ(rows.size(), 2u);
  EXPECT_EQ(rows[0]["N"], 2);
  EXPECT_EQ(rows[1]["N"], 8);
  EXPECT_DOUBLE_EQ(rows[1]["env"]["area_size"].get<double>(), 3.0);
  EXPECT_EQ(rows[1]["env"]["num_obstacles"], 4);
  for (const auto& row : rows) {
    const double agent_steps = 2.0 * 16 * row["N"].get<int>();  // episodes x steps x agents
    EXPECT_NEAR(row["us_per_agent_step"].get<double>(), row["seconds"].get<double>() * 1e6 / agent_steps, 1e-6);
    EXPECT_GT(row["seconds"].get<double>(), 0.0);
    EXPECT_GE(row["safe_rate"].get<double>(), 0.0);
  }
  EXPECT_GT(rows[0]["peak_rss_mib"].get<double>(), 50.0);  // LibTorch alone takes more
  const auto after = fs::exists(*run_ + "/eval") ? std::distance(fs::directory_iterator(*run_ + "/eval"),
                                                                 fs::directory_iterator{})
                                                 : 0;
  EXPECT_EQ(after, before);
}

TEST_F(EvaluateRun, BadRequestsFailNamingWhatIsWrong) {
  EvalRunOptions options;
  options.checkpoint = 9;
  try {
    evaluate_run(*run_, options, *registries_);
    FAIL();
  } catch (const core::CheckpointError& e) {
    EXPECT_THAT(e.what(), HasSubstr("no checkpoint 9 (latest: 1)"));
  }
  options = EvalRunOptions{};
  options.keep_density = true;
  EXPECT_THROW(evaluate_run(*run_, options, *registries_), core::ConfigError);
  options = EvalRunOptions{};
  options.env_overrides = {"bogus=1"};
  try {
    evaluate_run(*run_, options, *registries_);
    FAIL();
  } catch (const core::ConfigError& e) {
    EXPECT_EQ(e.path(), "env.bogus");
  }
}

// smarl scaling on the fixture's run: each count evaluated once as `smarl eval` would (same figures
// as evaluate_run with the same options), read back on a second study, and the table, CSV and plot
// written by the command.
TEST_F(EvaluateRun, ScalingStudyEvaluatesEachCountOnceAndTabulatesIt) {
  const std::string dir = (*root_ / "runs" / "gen").string();
  ScalingOptions options;
  options.agents = {2, 4};
  options.episodes = 2;
  std::vector<std::string> lines;
  const auto study = run_scaling_study(dir, options, *registries_, [&](const std::string& line) {
    lines.push_back(line);
  });
  EXPECT_EQ(study.evaluated + study.reused, 2);
  EXPECT_EQ(lines.size(), static_cast<size_t>(study.evaluated));
  ASSERT_EQ(study.rows.size(), 1u);
  const auto& row = study.rows[0];
  EXPECT_EQ(row.label, "dgppo");
  EXPECT_EQ(row.env_id, "LidarSpread");
  EXPECT_EQ(row.trained_agents, 2);
  ASSERT_EQ(row.points.size(), 2u);
  for (int c = 0; c < 2; ++c) {
    EvalRunOptions eval;
    eval.episodes = 2;
    eval.agents = options.agents[c];
    eval.keep_density = true;
    const auto direct = evaluate_run(*run_, eval, *registries_);
    const auto& point = row.points[c];
    EXPECT_EQ(point.agents, options.agents[c]);
    EXPECT_EQ(point.seeds, 1);
    EXPECT_DOUBLE_EQ(point.safe_rate.mean, direct.eval.metrics.safe_rate);
    EXPECT_DOUBLE_EQ(point.normalized_cost.mean, direct.eval.normalized_cost);
    EXPECT_DOUBLE_EQ(point.reward.mean, direct.eval.metrics.reward);
    EXPECT_DOUBLE_EQ(point.idle_safe_rate.mean, direct.eval.idle_safe_rate);
    EXPECT_DOUBLE_EQ(point.goal_rate_agent_radius.mean,
                     *direct.eval.metrics.goal_rate_agent_radius);
    EXPECT_TRUE(std::isnan(point.safe_rate.std));  // one seed
    // Which constraint the unsafe agents broke, by the env's cost names (sorted by name).
    const auto& names = direct.eval.metrics.cost_names;
    ASSERT_EQ(names, (std::vector<std::string>{"agent collisions", "obs collisions"}));
    ASSERT_EQ(point.unsafe_by_constraint.size(), names.size());
    for (size_t k = 0; k < names.size(); ++k) {
      const auto at =
          std::find_if(point.unsafe_by_constraint.begin(), point.unsafe_by_constraint.end(),
                       [&](const auto& entry) { return entry.first == names[k]; });
      ASSERT_NE(at, point.unsafe_by_constraint.end()) << names[k];
      EXPECT_DOUBLE_EQ(at->second.mean, direct.eval.metrics.unsafe_frac_by_cost[k]);
    }
  }
  EXPECT_EQ(row.points[0].area_size, "1.5");
  EXPECT_EQ(row.points[1].area_size, "2.121");  // 1.5 * sqrt(2)
  EXPECT_EQ(row.points[1].num_obstacles, "2");

  const auto again = run_scaling_study(dir, options, *registries_, [](const std::string&) {});
  EXPECT_EQ(again.evaluated, 0);
  EXPECT_EQ(again.reused, 2);
  EXPECT_DOUBLE_EQ(again.rows[0].points[1].normalized_cost.mean, row.points[1].normalized_cost.mean);
  EXPECT_EQ(again.rows[0].points[1].episodes, 2);

  // Fewer episodes at one count: that count is evaluated anew (1 episode), the other read back.
  ScalingOptions fewer = options;
  fewer.episodes_at = {{4, 1}};
  const auto at_four = run_scaling_study(dir, fewer, *registries_, [](const std::string&) {});
  EXPECT_EQ(at_four.evaluated, 1);
  EXPECT_EQ(at_four.reused, 1);
  EXPECT_EQ(at_four.rows[0].points[0].episodes, 2);
  EXPECT_EQ(at_four.rows[0].points[1].episodes, 1);
  {
    EvalRunOptions eval;
    eval.episodes = 1;
    eval.agents = 4;
    eval.keep_density = true;
    EXPECT_DOUBLE_EQ(at_four.rows[0].points[1].reward.mean,
                     evaluate_run(*run_, eval, *registries_).eval.metrics.reward);
  }
  ScalingOptions stray = options;
  stray.episodes_at = {{8, 1}};  // 8 is not one of the counts
  EXPECT_THROW(run_scaling_study(dir, stray, *registries_, [](const std::string&) {}),
               core::ConfigError);
  const auto bad = testing::run_smarl("scaling " + dir + " --agents 2 4 --episodes-at 4:1");
  EXPECT_NE(bad.exit_code, 0);
  EXPECT_THAT(bad.output, HasSubstr("AGENTS=EPISODES"));

  const auto out =
      testing::run_smarl("scaling " + dir + " --agents 2 4 --episodes 2 --episodes-at 4=1");
  ASSERT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("scaling: 1 configurations, 0 evaluations run, 2 read back"));
  const std::string csv = core::read_file(dir + "/scaling.csv");
  EXPECT_THAT(csv, HasSubstr("\ndgppo,dgppo,LidarSpread,2,4,2.121,2,1,1,"));  // 1 episode, 1 seed
  EXPECT_THAT(csv, HasSubstr("goal_rate_agent_radius_std,unsafe_frac_agent_collisions_mean,"
                             "unsafe_frac_agent_collisions_std,unsafe_frac_obs_collisions_mean,"
                             "unsafe_frac_obs_collisions_std\n"));
  const std::string md = core::read_file(dir + "/scaling.md");
  EXPECT_THAT(md,
              HasSubstr("| agents | area | obstacles | episodes | safe rate | normalised cost |"));
  EXPECT_THAT(md,
              HasSubstr("| goal rate at r | unsafe: agent collisions | unsafe: obs collisions |\n"
                        "|---|---|---|---|---|---|---|---|---|---|---|---|\n"));
  EXPECT_THAT(md, HasSubstr("--episodes 2 --episodes-at 4=1`"));
  EXPECT_GT(fs::file_size(dir + "/scaling.png"), 10000u);  // Debian's python3-matplotlib is a dependency

  // --set: every evaluation with the override, into files of their own; the plain study's stay.
  const auto clipped = testing::run_smarl("scaling " + dir +
                                          " --agents 4 --episodes 1 --set env.goal_edge_clip=0.5");
  ASSERT_EQ(clipped.exit_code, 0) << clipped.output;
  ScalingOptions with_clip;
  with_clip.env_overrides = {"goal_edge_clip=0.5"};
  const std::string stem = scaling_files_stem(with_clip);
  EXPECT_EQ(stem, "scaling_set" + overrides_tag({"goal_edge_clip=0.5"}));
  EXPECT_THAT(clipped.output, HasSubstr(stem + ".md"));
  EXPECT_THAT(core::read_file(dir + "/" + stem + ".md"),
              HasSubstr("--set env.goal_edge_clip=0.5`"));
  EXPECT_GT(fs::file_size(dir + "/" + stem + ".png"), 10000u);
  EXPECT_EQ(core::read_file(dir + "/scaling.md"), md);
  EvalRunOptions eval;
  eval.episodes = 1;
  eval.agents = 4;
  eval.keep_density = true;
  eval.env_overrides = with_clip.env_overrides;
  const auto doc = core::read_json_file(eval_json_path(*run_, 1, 4, eval));
  EXPECT_EQ(doc["env"]["goal_edge_clip"].get<double>(), 0.5);
  EXPECT_NE(testing::run_smarl("scaling " + dir + " --agents 4 --set train.seed=3").exit_code, 0);
  const auto counted = testing::run_smarl("scaling " + dir + " --agents 4 --set env.num_agents=8");
  EXPECT_NE(counted.exit_code, 0);
  EXPECT_THAT(counted.output, HasSubstr("at each agent count"));
}

// The rule alone, on hand-made scores: the safest; among equally safe the cheapest (an unknown
// cost counts as the highest); among equally cheap the latest.
TEST(CheckpointSelection, ChoosesTheSafestThenTheCheapestThenTheLatest) {
  const double nan = std::nan("");
  EXPECT_EQ(choose_checkpoint({{100, 0.90, 0.80, -1}, {200, 0.95, 0.99, -2}, {300, 0.94, 0.5, -1}}),
            200);
  EXPECT_EQ(choose_checkpoint({{100, 0.95, 0.90, -1}, {200, 0.95, 0.85, -1}, {300, 0.95, nan, -1}}),
            200);
  EXPECT_EQ(choose_checkpoint({{100, 0.95, 0.85, -1}, {200, 0.95, 0.85, -1}, {50, 0.95, 0.85, -1}}),
            200);
  EXPECT_EQ(choose_checkpoint({{100, 0.95, nan, -1}, {200, 0.95, nan, -1}}), 200);
  EXPECT_EQ(choose_checkpoint({{7, 0.5, 0.5, -1}}), 7);
  // An unknown safe rate loses to any known one, first in the list or not.
  EXPECT_EQ(choose_checkpoint({{100, nan, 0.1, -1}, {200, 0.1, 0.9, -1}}), 200);
  EXPECT_EQ(choose_checkpoint({{100, 0.1, 0.9, -1}, {200, nan, 0.1, -1}}), 100);
  EXPECT_THROW(choose_checkpoint({}), core::Error);
}

// Candidates are the checkpoints the trainer writes on schedule, not those of a stop.
TEST(CheckpointSelection, OnlyScheduledCheckpointsAreCandidates) {
  EXPECT_TRUE(on_save_schedule(300, 500, 100));
  EXPECT_TRUE(on_save_schedule(500, 500, 100));
  EXPECT_FALSE(on_save_schedule(348, 500, 100));  // a SIGTERM's checkpoint
  EXPECT_TRUE(on_save_schedule(460, 460, 100));   // the final one, whatever the schedule
  EXPECT_FALSE(on_save_schedule(100, 500, 0));    // no periodic checkpoints
  EXPECT_TRUE(on_save_schedule(500, 500, 0));
}

// The candidates' first iteration: ceil(from * latest), not one step later where the product
// lands a rounding error above an integer (0.55 * 100 = 55.000000000000007 in doubles).
TEST(CheckpointSelection, FirstCandidateIsTheCeilingOfTheShare) {
  EXPECT_EQ(first_candidate(0.55, 100), 55);
  EXPECT_EQ(first_candidate(0.55, 200), 110);
  EXPECT_EQ(first_candidate(0.5, 500), 250);
  EXPECT_EQ(first_candidate(0.5, 1), 1);
  EXPECT_EQ(first_candidate(0.555, 100), 56);
  EXPECT_EQ(first_candidate(0, 1000), 0);
  EXPECT_EQ(first_candidate(1, 1000), 1000);
}

// smarl select on the fixture's run (checkpoints 0 and 1): every candidate scored as `smarl eval
// --seed` scores it, the choice written to RUN/eval/selection.json, read back on a second call;
// `smarl scaling --checkpoints selected` evaluates the checkpoint that file names (set by hand to
// the other one here) into files of its own; a missing or stale selection fails the study.
TEST_F(EvaluateRun, SelectChoosesOnHeldOutEpisodesAndScalingEvaluatesTheChoice) {
  const std::string dir = (*root_ / "runs" / "gen").string();
  SelectionOptions options;
  options.episodes = 3;
  options.from = 0;
  const auto selection = select_checkpoints(dir, options, *registries_, [](const std::string&) {});
  ASSERT_EQ(selection.runs.size(), 1u);
  const RunSelection& run = selection.runs[0];
  EXPECT_EQ(run.latest, 1);
  ASSERT_EQ(run.candidates.size(), 2u);
  for (int64_t k = 0; k < 2; ++k) {
    EvalRunOptions eval;
    eval.checkpoint = k;
    eval.episodes = 3;
    eval.seed = options.seed;
    const auto direct = evaluate_run(*run_, eval, *registries_);
    EXPECT_EQ(run.candidates[k].checkpoint, k);
    EXPECT_DOUBLE_EQ(run.candidates[k].safe_rate, direct.eval.metrics.safe_rate);
    EXPECT_DOUBLE_EQ(run.candidates[k].normalized_cost, direct.eval.normalized_cost);
    EXPECT_DOUBLE_EQ(run.candidates[k].reward, direct.eval.metrics.reward);
  }
  // The chosen one: no candidate safer, none as safe and cheaper.
  const auto& best = run.candidates[run.chosen];
  for (const auto& c : run.candidates) {
    EXPECT_LE(c.safe_rate, best.safe_rate);
    if (c.safe_rate == best.safe_rate) EXPECT_GE(c.normalized_cost, best.normalized_cost);
  }
  EXPECT_EQ(selected_checkpoint(*run_), run.chosen);
  const auto again = select_checkpoints(dir, options, *registries_, [](const std::string&) {});
  EXPECT_EQ(again.evaluated, 0);
  EXPECT_EQ(again.reused, 2);
  EXPECT_EQ(again.runs[0].chosen, run.chosen);
  // From half of training on: only checkpoint 1 (ceil(0.5 * 1)).
  SelectionOptions late = options;
  late.from = 0.5;
  const auto from_half = select_checkpoints(dir, late, *registries_, [](const std::string&) {});
  ASSERT_EQ(from_half.runs[0].candidates.size(), 1u);
  EXPECT_EQ(from_half.runs[0].chosen, 1);
  SelectionOptions on_eval_seed = options;
  on_eval_seed.seed = EvalRunOptions{}.seed;
  EXPECT_THROW(select_checkpoints(dir, on_eval_seed, *registries_, [](const std::string&) {}),
               core::ConfigError);

  // The file decides: checkpoint 0 written by hand, as selection.json has it.
  core::Json doc = core::read_json_file(selection_file(*run_));
  EXPECT_EQ(doc["chosen"].get<int64_t>(), 1);
  EXPECT_EQ(doc["seed"].get<uint64_t>(), options.seed);
  doc["chosen"] = 0;
  core::write_file_atomic(selection_file(*run_), doc.dump());
  ScalingOptions scaling;
  scaling.agents = {3};
  scaling.episodes = 2;
  scaling.checkpoints = ScalingCheckpoints::kSelected;
  EXPECT_EQ(scaling_files_stem(scaling), "scaling_selected");
  EvalRunOptions at_three;
  at_three.checkpoint = 0;
  at_three.episodes = 2;
  at_three.agents = 3;
  at_three.keep_density = true;
  const std::string ckpt0_file = eval_json_path(*run_, 0, 3, at_three);
  fs::remove(ckpt0_file);
  const auto study = run_scaling_study(dir, scaling, *registries_, [](const std::string&) {});
  EXPECT_EQ(study.evaluated, 1);
  EXPECT_EQ(core::read_json_file(ckpt0_file)["checkpoint"].get<int64_t>(), 0);
  ASSERT_EQ(study.rows.size(), 1u);
  EXPECT_EQ(study.rows[0].checkpoints, (std::vector<int64_t>{0}));
  {
    EvalRunOptions eval;
    eval.checkpoint = 0;
    eval.episodes = 2;
    eval.agents = 3;
    eval.keep_density = true;
    const auto direct = evaluate_run(*run_, eval, *registries_);
    EXPECT_DOUBLE_EQ(study.rows[0].points[0].safe_rate.mean, direct.eval.metrics.safe_rate);
    EXPECT_DOUBLE_EQ(study.rows[0].points[0].reward.mean, direct.eval.metrics.reward);
  }
  // As `smarl eval` processes: the new count's evaluation of checkpoint 0 too.
  const auto out = testing::run_smarl("scaling " + dir +
                                      " --agents 3 4 --episodes 2 --checkpoints selected --jobs 2");
  ASSERT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("1 evaluations run, 1 read back"));
  EXPECT_THAT(out.output, HasSubstr("scaling_selected.md"));
  at_three.agents = 4;
  EXPECT_EQ(
      core::read_json_file(eval_json_path(*run_, 0, 4, at_three))["checkpoint"].get<int64_t>(), 0);
  EXPECT_THAT(core::read_file(dir + "/scaling_selected.md"), HasSubstr("` (checkpoint 0)\n"));
  EXPECT_EQ(core::read_json_file(dir + "/scaling_selected.json")["rows"][0]["checkpoints"],
            core::Json::array({0}));

  core::write_file_atomic(selection_file(*run_), "[1, 2]");
  EXPECT_THROW(run_scaling_study(dir, scaling, *registries_, [](const std::string&) {}),
               core::Error);
  doc["latest"] = 7;  // chosen before the run went on: stale
  core::write_file_atomic(selection_file(*run_), doc.dump());
  EXPECT_THROW(run_scaling_study(dir, scaling, *registries_, [](const std::string&) {}),
               core::Error);
  fs::remove(selection_file(*run_));
  try {
    run_scaling_study(dir, scaling, *registries_, [](const std::string&) {});
    ADD_FAILURE() << "a run without a selection was evaluated";
  } catch (const core::Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("run `smarl select " + dir + "` first"));
  }
  const auto cli = testing::run_smarl("select " + dir + " --episodes 3 --from 0");
  ASSERT_EQ(cli.exit_code, 0) << cli.output;
  EXPECT_THAT(cli.output, HasSubstr("select: 1 runs, 0 evaluations run, 2 read back"));
  EXPECT_THAT(core::read_file(dir + "/selection.md"), HasSubstr("--seed 4242 --from 0`"));
  fs::remove(selection_file(*run_));
}

// smarl average on the fixture's run (checkpoints 0 and 1): RUN/averaged holds the mean of the
// two actors, tensor by tensor; an average of checkpoint 1 alone evaluates exactly as checkpoint 1;
// `smarl scaling --checkpoints averaged` evaluates RUN/averaged into files of its own (through
// `smarl eval --averaged` processes too); a stale, damaged or missing average fails the study.
TEST_F(EvaluateRun, AverageMeansTheActorsAndScalingEvaluatesTheMean) {
  const std::string dir = (*root_ / "runs" / "gen").string();
  AveragingOptions options;
  options.from = 0;
  const auto averaging = average_checkpoints(dir, options, *registries_, [](const std::string&) {});
  ASSERT_EQ(averaging.runs.size(), 1u);
  EXPECT_EQ(averaging.runs[0].checkpoints, (std::vector<int64_t>{0, 1}));
  EXPECT_EQ(averaged_checkpoints(*run_), (std::vector<int64_t>{0, 1}));
  {
    torch::serialize::InputArchive a, b, mean;
    a.load_from(checkpoint_dir(*run_, 0) + "/actor.pt");
    b.load_from(checkpoint_dir(*run_, 1) + "/actor.pt");
    mean.load_from(averaged_dir(*run_) + "/actor.pt");
    size_t floats = 0;
    std::function<void(torch::serialize::InputArchive&, torch::serialize::InputArchive&,
                       torch::serialize::InputArchive&)>
        compare = [&](auto& x, auto& y, auto& m) {
          for (const auto& key : m.keys()) {
            torch::Tensor tx, ty, tm;
            if (m.try_read(key, tm)) {
              x.read(key, tx);
              y.read(key, ty);
              if (!tm.is_floating_point()) continue;
              ++floats;
              const auto want =
                  ((tx.to(torch::kFloat64) + ty.to(torch::kFloat64)) / 2).to(tm.dtype());
              EXPECT_TRUE(torch::equal(tm, want)) << key;
              continue;
            }
            torch::serialize::InputArchive nx, ny, nm;
            m.read(key, nm);
            x.read(key, nx);
            y.read(key, ny);
            compare(nx, ny, nm);
          }
        };
    compare(a, b, mean);
    EXPECT_GT(floats, 4u);
  }
  // The critics and the rest are the latest checkpoint's.
  EXPECT_EQ(core::read_file(averaged_dir(*run_) + "/Vl.pt"),
            core::read_file(checkpoint_dir(*run_, 1) + "/Vl.pt"));

  // The mean of checkpoint 1 alone is checkpoint 1.
  write_averaged_checkpoint(*run_, {1}, 1.0);
  EvalRunOptions plain;
  plain.episodes = 3;
  plain.checkpoint = 1;
  EvalRunOptions mean = plain;
  mean.checkpoint = -1;
  mean.averaged = true;
  const auto direct = evaluate_run(*run_, plain, *registries_);
  const auto of_mean = evaluate_run(*run_, mean, *registries_);
  EXPECT_EQ(of_mean.checkpoint, 1);
  EXPECT_EQ(of_mean.averaged_checkpoints, (std::vector<int64_t>{1}));
  EXPECT_DOUBLE_EQ(of_mean.eval.metrics.reward, direct.eval.metrics.reward);
  EXPECT_DOUBLE_EQ(of_mean.eval.metrics.safe_rate, direct.eval.metrics.safe_rate);
  EXPECT_EQ(of_mean.json_path, *run_ + "/eval/avg1_n2_ep3.json");
  EXPECT_EQ(core::read_json_file(of_mean.json_path)["averaged_checkpoints"],
            core::Json::array({1}));
  // It deploys as a checkpoint of its run: the same actions as checkpoint 1, the run's env.
  {
    auto deployed = DeployedPolicy::load(averaged_dir(*run_));
    auto of_one = DeployedPolicy::load(checkpoint_dir(*run_, 1));
    EXPECT_EQ(deployed.env_id(), std::optional<std::string>("LidarSpread"));
    const EvalSetup setup = prepare_evaluation(*run_, plain, *registries_);
    std::vector<uint64_t> seeds = {1, 2, 3};
    const core::GraphBatch graph = setup.env->reset(seeds);
    EXPECT_TRUE(torch::equal(deployed.act(graph), of_one.act(graph)));
  }
  EXPECT_THROW(
      {
        EvalRunOptions both = mean;
        both.checkpoint = 1;
        evaluate_run(*run_, both, *registries_);
      },
      core::ConfigError);

  // Scaling over the two-checkpoint mean: its own files, the averaged checkpoints listed.
  average_checkpoints(dir, options, *registries_, [](const std::string&) {});
  ScalingOptions scaling;
  scaling.agents = {3};
  scaling.episodes = 2;
  scaling.checkpoints = ScalingCheckpoints::kAveraged;
  EXPECT_EQ(scaling_files_stem(scaling), "scaling_averaged");
  const auto study = run_scaling_study(dir, scaling, *registries_, [](const std::string&) {});
  EXPECT_EQ(study.evaluated, 1);
  ASSERT_EQ(study.rows.size(), 1u);
  EXPECT_EQ(study.rows[0].averaged, (std::vector<std::vector<int64_t>>{{0, 1}}));
  EvalRunOptions at_three = mean;
  at_three.episodes = 2;
  at_three.agents = 3;
  at_three.keep_density = true;
  const auto at_three_direct = evaluate_run(*run_, at_three, *registries_);
  EXPECT_DOUBLE_EQ(study.rows[0].points[0].safe_rate.mean, at_three_direct.eval.metrics.safe_rate);
  EXPECT_DOUBLE_EQ(study.rows[0].points[0].reward.mean, at_three_direct.eval.metrics.reward);
  // The mean of checkpoint 1 alone, saved under the same name, is not read back for this one.
  write_averaged_checkpoint(*run_, {1}, 1.0);
  EXPECT_EQ(run_scaling_study(dir, scaling, *registries_, [](const std::string&) {}).evaluated, 1);
  // Back to the two-checkpoint mean, as `smarl eval --averaged` processes: 3 agents again (the
  // file holds the one-checkpoint mean's figures now) and 4.
  average_checkpoints(dir, options, *registries_, [](const std::string&) {});
  const auto out = testing::run_smarl("scaling " + dir +
                                      " --agents 3 4 --episodes 2 --checkpoints averaged --jobs 2");
  ASSERT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("2 evaluations run, 0 read back"));
  EXPECT_DOUBLE_EQ(
      core::read_json_file(at_three_direct.json_path)["metrics"]["safe_rate"].get<double>(),
      at_three_direct.eval.metrics.safe_rate);
  EXPECT_THAT(core::read_file(dir + "/scaling_averaged.md"),
              HasSubstr("` (averaged over checkpoints 0-1, 2)\n"));
  EXPECT_EQ(core::read_json_file(dir + "/scaling_averaged.json")["rows"][0]["averaged_checkpoints"],
            core::Json::parse("[[0, 1]]"));
  const auto both = testing::run_smarl("eval " + *run_ + " --averaged --checkpoint 1");
  EXPECT_EQ(both.exit_code, 2) << both.output;

  const auto cli = testing::run_smarl("average " + dir + " --from 0");
  ASSERT_EQ(cli.exit_code, 0) << cli.output;
  EXPECT_THAT(cli.output, HasSubstr("(checkpoints 0-1, 2)"));
  EXPECT_THAT(cli.output, HasSubstr("average: 1 runs"));
  EXPECT_EQ(testing::run_smarl("average " + dir + " --from 1.5").exit_code, 2);

  // Stale (made before the run went on), damaged, missing.
  const std::string file = averaged_dir(*run_) + "/averaged.json";
  core::Json doc = core::read_json_file(file);
  doc["latest"] = 0;
  core::write_file_atomic(file, doc.dump());
  write_checkpoint_manifest(averaged_dir(*run_));
  EXPECT_THROW(run_scaling_study(dir, scaling, *registries_, [](const std::string&) {}),
               core::Error);
  average_checkpoints(dir, options, *registries_, [](const std::string&) {});
  core::write_file_atomic(averaged_dir(*run_) + "/actor.pt", "torn");
  try {
    averaged_checkpoints(*run_);
    ADD_FAILURE() << "a damaged average was read";
  } catch (const core::Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("damaged"));
  }
  fs::remove_all(averaged_dir(*run_));
  EXPECT_EQ(averaged_checkpoints(*run_), std::nullopt);
  try {
    run_scaling_study(dir, scaling, *registries_, [](const std::string&) {});
    ADD_FAILURE() << "a run without an average was evaluated";
  } catch (const core::Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("run `smarl average " + dir + "` first"));
  }
}

// smarl scaling --jobs 2: the missing evaluations as `smarl eval` processes, two at a time, each
// with its log beside its file; the figures are those of the same evaluation in this process. A
// run whose checkpoint is damaged fails the study, naming the run and its evaluation's log.
TEST_F(EvaluateRun, ScalingJobsRunEvalProcessesWithTheSameFigures) {
  const fs::path copy_root = *root_ / "runs_jobs" / "gen";
  fs::create_directories(copy_root);
  const fs::path copy = copy_root / fs::path(*run_).filename();
  fs::copy(*run_, copy, fs::copy_options::recursive);
  fs::remove_all(copy / "eval");  // nothing to read back
  const auto out =
      testing::run_smarl("scaling " + copy_root.string() + " --agents 2 3 4 --episodes 2 --jobs 2");
  ASSERT_EQ(out.exit_code, 0) << out.output;
  EXPECT_THAT(out.output, HasSubstr("scaling: 1 configurations, 3 evaluations run, 0 read back"));
  EXPECT_THAT(out.output, HasSubstr("scaling 3/3: dgppo seed 3 at 4 agents (2 episodes); log: "));
  for (int n : {2, 3, 4}) {
    EvalRunOptions eval;
    eval.episodes = 2;
    eval.agents = n;
    eval.keep_density = true;
    const std::string file = eval_json_path(copy.string(), 1, n, eval);
    ASSERT_TRUE(fs::is_regular_file(file)) << file;
    EXPECT_TRUE(fs::is_regular_file(fs::path(file).replace_extension(".log")));
    const auto doc = core::read_json_file(file);
    const auto direct = evaluate_run(*run_, eval, *registries_);
    EXPECT_DOUBLE_EQ(doc["metrics"]["safe_rate"].get<double>(), direct.eval.metrics.safe_rate);
    EXPECT_DOUBLE_EQ(doc["metrics"]["reward"].get<double>(), direct.eval.metrics.reward);
    EXPECT_DOUBLE_EQ(doc["metrics"]["normalized_cost"].get<double>(), direct.eval.normalized_cost);
  }

  // A damaged checkpoint: its evaluations fail in their processes, and so does the study.
  fs::remove_all(copy / "eval");
  for (const auto& entry : fs::recursive_directory_iterator(copy / "checkpoints" / "1")) {
    if (entry.is_regular_file() && entry.path().extension() == ".pt") {
      core::write_file_atomic(entry.path().string(), "not a checkpoint");
    }
  }
  const auto broken = testing::run_smarl("scaling " + copy_root.string() +
                                         " --agents 2 3 4 5 --episodes 2 --jobs 2");
  EXPECT_NE(broken.exit_code, 0);
  int logs = 0;  // the first two started together and failed; no further one started
  for (const auto& entry : fs::directory_iterator(copy / "eval")) {
    logs += entry.path().extension() == ".log";
  }
  EXPECT_EQ(logs, 2);
  EXPECT_THAT(broken.output, HasSubstr("scaling: the evaluation of " + copy.string() +
                                       " at 2 agents failed (exit"));
  EXPECT_THAT(broken.output, HasSubstr("log: " + copy.string() + "/eval/"));
}

}  // namespace
}  // namespace smarl::experiments
