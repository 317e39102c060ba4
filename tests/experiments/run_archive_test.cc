// smarl archive: what it keeps of a run (byte for byte, and only the rows the report reads), that the
// report of the archive equals the report of the runs, that a second archive changes nothing, that a
// changed run is refused, and that a run found both archived and live counts once.
#include "experiments/run_archive.h"

#include <filesystem>
#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/atomic_file.h"
#include "core/config.h"
#include "experiments/experiment_spec.h"
#include "experiments/registries.h"
#include "experiments/report.h"
#include "tests/experiments/smarl_process.h"
#include "tests/testing/test_dir.h"

namespace smarl::experiments {
namespace {

namespace fs = std::filesystem;
using core::Json;
using ::testing::ElementsAre;
using ::testing::HasSubstr;

class RunArchiveTest : public ::testing::Test {
 protected:
  void SetUp() override {
    root_ = testing::fresh_test_dir("smarl_run_archive_test");
    runs_ = root_ / "runs";
    dest_ = root_ / "archive";
    write_run("dgppo/seed0_a", "dgppo", 0, -5.0, 0.75, true);
    write_run("dgppo/seed1_a", "dgppo", 1, -7.0, 0.5, true);
    write_run("informarl/seed0_a", "informarl", 0, -3.0, 0.25, true);
    write_run("informarl/seed1_a", "informarl", 1, -4.0, 0.125, false);  // still running
  }
  void TearDown() override { fs::remove_all(root_); }

  static Json config(const std::string& algo, int seed) {
    return {{"name", "cmp"},
            {"env", {{"id", "LidarSpread"}}},
            {"algo", {{"id", algo}}},
            {"train", {{"iterations", 4}, {"seed", seed}}}};
  }

  // Rows 0..4 with evaluations at 0 and 4 (the final one); a running run's rows stop at 3. Every run
  // has a checkpoint folder and a train.log, which the archive leaves out.
  void write_run(const std::string& name, const std::string& algo, int seed, double reward, double safe,
                 bool done) {
    const fs::path folder = runs_ / name;
    core::write_file_atomic((folder / "resolved_config.json").string(), config(algo, seed).dump(2) + "\n");
    std::ostringstream rows;
    for (int it = 0; it <= (done ? 4 : 3); ++it) {
      Json row = {{"iteration", it}, {"env_steps", 100 * (it + 1)}, {"trained_env_steps", 100 * it},
                  {"wall_time", 1.5 * it}, {"policy/loss", 0.1 * it}};
      if (it == 0 || it == 4) {
        row["eval/reward"] = it == 0 ? -9.0 : reward;
        row["eval/safe_rate"] = it == 0 ? 0.0 : safe;
        row["eval/violation"] = 1.0;
      }
      rows << row.dump() << "\n";
    }
    core::write_file_atomic((folder / "metrics.jsonl").string(), rows.str());
    core::write_file_atomic((folder / "checkpoints" / "4" / "actor.pt").string(), "weights");
    core::write_file_atomic((folder / "train.log").string(), "log\n");
    if (done) core::write_file_atomic((folder / "done.json").string(), R"({"iterations": 4})" "\n");
  }

  fs::path root_, runs_, dest_;
};

TEST_F(RunArchiveTest, KeepsTheConfigDoneAndTheEvaluationRowsOfFinishedRunsOnly) {
  const auto outcome = archive_runs(runs_.string(), dest_.string());
  EXPECT_THAT(outcome.archived, ElementsAre("dgppo/seed0_a", "dgppo/seed1_a", "informarl/seed0_a"));
  EXPECT_THAT(outcome.unfinished, ElementsAre("informarl/seed1_a"));
  EXPECT_TRUE(outcome.unchanged.empty());
  EXPECT_FALSE(fs::exists(dest_ / "informarl" / "seed1_a"));

  const fs::path run = runs_ / "dgppo" / "seed0_a", kept = dest_ / "dgppo" / "seed0_a";
  EXPECT_EQ(core::read_file((kept / "resolved_config.json").string()),
            core::read_file((run / "resolved_config.json").string()));
  EXPECT_EQ(core::read_file((kept / "done.json").string()), R"({"iterations": 4})" "\n");
  std::vector<std::string> files;
  for (const auto& entry : fs::directory_iterator(kept)) files.push_back(entry.path().filename().string());
  std::sort(files.begin(), files.end());
  EXPECT_THAT(files, ElementsAre("done.json", "metrics.jsonl", "resolved_config.json"));
  // Rows 0 and 4 of the five (the evaluations), without the training statistics.
  std::istringstream source(core::read_file((run / "metrics.jsonl").string()));
  std::vector<Json> rows;
  for (std::string line; std::getline(source, line);) rows.push_back(Json::parse(line));
  ASSERT_EQ(rows.size(), 5u);
  for (int r : {0, 4}) rows[r].erase("policy/loss");
  EXPECT_EQ(core::read_file((kept / "metrics.jsonl").string()), rows[0].dump() + "\n" + rows[4].dump() + "\n");
  EXPECT_EQ(rows[4]["eval/reward"], -5.0);
}

TEST_F(RunArchiveTest, TheLastRowIsKeptWhenItHasNoEvaluation) {
  const fs::path file = root_ / "metrics.jsonl";
  // Row 1 has an eval/ key that is a training statistic (DGPPO's eval/safe_data), not an evaluation.
  core::write_file_atomic(file.string(),
                          "{\"iteration\": 0, \"eval/reward\": -2, \"policy/loss\": 1}\n"
                          "{\"iteration\": 1, \"eval/safe_data\": 0.5}\n\n"
                          "{\"iteration\": 2, \"env_steps\": 20, \"Vl/loss\": 3}\n");
  EXPECT_THAT(archived_metrics_lines(file.string()),
              ElementsAre("{\"eval/reward\":-2,\"iteration\":0}", "{\"env_steps\":20,\"iteration\":2}"));
  core::write_file_atomic(file.string(), "{\"iteration\": 0}\n[1, 2]\n");
  try {
    archived_metrics_lines(file.string());
    FAIL() << "a row that is not an object was accepted";
  } catch (const core::Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("metrics.jsonl:2: not a JSON object"));
  }
}

TEST_F(RunArchiveTest, TheArchiveReportsAsTheRunsDo) {
  archive_runs(runs_.string(), dest_.string());
  fs::remove_all(runs_ / "informarl" / "seed1_a");  // the archive has only finished runs
  const Report live = build_report(runs_.string());
  const Report archived = build_report(dest_.string());
  ASSERT_EQ(live.groups.size(), 2u);
  ASSERT_EQ(archived.groups.size(), 2u);
  for (size_t g = 0; g < 2; ++g) {
    EXPECT_EQ(archived.groups[g].label, live.groups[g].label);
    EXPECT_EQ(archived.groups[g].runs.size(), live.groups[g].runs.size());
    EXPECT_DOUBLE_EQ(archived.groups[g].reward.mean, live.groups[g].reward.mean);
    EXPECT_DOUBLE_EQ(archived.groups[g].safe_rate.mean, live.groups[g].safe_rate.mean);
    EXPECT_DOUBLE_EQ(archived.groups[g].env_steps.mean, live.groups[g].env_steps.mean);
    EXPECT_DOUBLE_EQ(archived.groups[g].wall_time_total, live.groups[g].wall_time_total);
  }
  EXPECT_DOUBLE_EQ(archived.groups[0].reward.mean, -6.0);  // dgppo: (-5 - 7) / 2
  EXPECT_DOUBLE_EQ(archived.groups[0].wall_time_total, 12.0);  // 2 runs x 1.5 x 4
  EXPECT_EQ(archived.groups[0].unfinished, 0);
}

TEST_F(RunArchiveTest, ASecondArchiveChangesNothingAndAChangedRunIsRefused) {
  archive_runs(runs_.string(), dest_.string());
  const std::string before = core::read_file((dest_ / "dgppo" / "seed1_a" / "metrics.jsonl").string());
  write_run("informarl/seed1_a", "informarl", 1, -4.0, 0.125, true);  // it finished since
  const auto again = archive_runs(runs_.string(), dest_.string());
  EXPECT_THAT(again.archived, ElementsAre("informarl/seed1_a"));
  EXPECT_THAT(again.unchanged, ElementsAre("dgppo/seed0_a", "dgppo/seed1_a", "informarl/seed0_a"));
  EXPECT_TRUE(again.unfinished.empty());

  write_run("dgppo/seed1_a", "dgppo", 1, -6.5, 0.5, true);  // a different result under the same name
  try {
    archive_runs(runs_.string(), dest_.string());
    FAIL() << "a changed run overwrote or passed its archived copy";
  } catch (const core::Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("dgppo/seed1_a: already archived with another metrics.jsonl"));
  }
  EXPECT_EQ(core::read_file((dest_ / "dgppo" / "seed1_a" / "metrics.jsonl").string()), before);
}

TEST_F(RunArchiveTest, TheArchiveMayNotLieInsideTheRuns) {
  try {
    archive_runs(runs_.string(), (runs_ / "kept").string());
    FAIL() << "an archive inside the runs folder was accepted";
  } catch (const core::Error& e) {
    EXPECT_THAT(e.what(), HasSubstr("the archive cannot lie inside"));
  }
  EXPECT_FALSE(fs::exists(runs_ / "kept"));
}

TEST_F(RunArchiveTest, ARunBothArchivedAndLiveCountsOnce) {
  archive_runs(runs_.string(), dest_.string());
  const Report both = build_report(runs_.string(), {dest_.string()});
  ASSERT_EQ(both.groups.size(), 2u);
  EXPECT_EQ(both.groups[0].runs.size(), 2u);  // dgppo seeds 0 and 1, not 4 runs
  EXPECT_EQ(both.groups[1].runs.size(), 2u);  // informarl seed 0 (once) and the running seed 1
  EXPECT_EQ(both.groups[1].unfinished, 1);
  // Each seed is the live folder where both are there (the report's own folder comes first).
  for (const auto& group : both.groups) {
    for (const auto& run : group.runs) EXPECT_THAT(run.run_dir, HasSubstr("/runs/"));
  }
  EXPECT_EQ(both.duplicates.size(), 3u);
}

TEST_F(RunArchiveTest, OfTwoDifferentResultsOfOneSeedTheFirstFoundCountsAndTheOtherIsMarked) {
  archive_runs(runs_.string(), dest_.string());
  fs::remove_all(runs_ / "dgppo" / "seed0_a");
  write_run("dgppo/seed0_b", "dgppo", 0, -5.5, 0.75, true);  // seed 0 again, another result
  const Report differing = build_report(runs_.string(), {dest_.string()});
  ASSERT_EQ(differing.groups[0].runs.size(), 2u);  // seeds 0 and 1, each once
  EXPECT_DOUBLE_EQ(differing.groups[0].reward.mean, -6.25);  // the report folder's seed 0 (-5.5) and -7
  int marked = 0;
  for (const auto& d : differing.duplicates) {
    if (!d.different_result) continue;
    ++marked;
    EXPECT_THAT(d.left_out, HasSubstr("archive/dgppo/seed0_a"));
    EXPECT_THAT(d.counted, HasSubstr("runs/dgppo/seed0_b"));
    EXPECT_EQ(d.seed, 0);
  }
  EXPECT_EQ(marked, 1);
  // A finished run is kept over an unfinished one of the same seed (a rerun still going).
  fs::remove_all(runs_ / "dgppo" / "seed0_b");
  write_run("dgppo/seed0_c", "dgppo", 0, -1.0, 1.0, false);
  const Report report = build_report(runs_.string(), {dest_.string()});
  EXPECT_DOUBLE_EQ(report.groups[0].reward.mean, -6.0);
  EXPECT_EQ(report.groups[0].unfinished, 0);
}

// A run of an earlier build whose resolved config lacks a key that now has a default (here DGPPO's
// cbf_eps at its default) is the same configuration: with the registries the report resolves each
// config again and groups both seeds; as written they are two rows.
TEST_F(RunArchiveTest, ARunFromBeforeADefaultedKeyGroupsWithTodaysRuns) {
  const Registries registries = make_builtin_registries();
  for (const std::string name : {"dgppo/seed0_a", "dgppo/seed1_a"}) {
    const int seed = name == "dgppo/seed0_a" ? 0 : 1;
    Json resolved = parse_experiment(config("dgppo", seed), registries).resolved();
    if (seed == 1) {
      ASSERT_TRUE(resolved["algo"].contains("cbf_eps"));
      resolved["algo"].erase("cbf_eps");
    }
    core::write_file_atomic((runs_ / name / "resolved_config.json").string(), resolved.dump(2));
  }
  fs::remove_all(runs_ / "informarl");
  EXPECT_EQ(build_report(runs_.string()).groups.size(), 2u);
  const Report report = build_report(runs_.string(), {}, &registries);
  ASSERT_EQ(report.groups.size(), 1u);
  EXPECT_EQ(report.groups[0].runs.size(), 2u);
  EXPECT_DOUBLE_EQ(report.groups[0].reward.mean, -6.0);
  EXPECT_EQ(report.groups[0].runs[1].config["algo"]["cbf_eps"],
            report.groups[0].runs[0].config["algo"]["cbf_eps"]);  // filled in with the default
}

// The command line: what it prints, and exit 2 with the named run when a run changed.
TEST_F(RunArchiveTest, TheCommandPrintsWhatItDidAndExitsTwoOnAChangedRun) {
  const std::string args = "archive " + runs_.string() + " " + dest_.string();
  const auto first = testing::run_smarl(args);
  EXPECT_EQ(first.exit_code, 0) << first.output;
  EXPECT_THAT(first.output, HasSubstr("archived dgppo/seed0_a"));
  EXPECT_THAT(first.output, HasSubstr("note: informarl/seed1_a is unfinished (no done.json); left out"));
  EXPECT_THAT(first.output, HasSubstr("archive: 3 runs archived, 0 already there, 1 unfinished"));
  write_run("dgppo/seed0_a", "dgppo", 0, -4.0, 0.75, true);
  const auto changed = testing::run_smarl(args);
  EXPECT_EQ(changed.exit_code, 2) << changed.output;
  EXPECT_THAT(changed.output, HasSubstr("dgppo/seed0_a: already archived with another metrics.jsonl"));
}

}  // namespace
}  // namespace smarl::experiments
