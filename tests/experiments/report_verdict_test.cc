#include "experiments/report_verdict.h"

#include <cmath>
#include <limits>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace smarl::experiments {
namespace {

using core::Json;
using ::testing::HasSubstr;

constexpr double kOneSeed = std::numeric_limits<double>::quiet_NaN();  // no std over one seed

ConfigGroup group(const std::string& label, const std::string& env, const Json& algo, double safe,
                  double safe_std, double reward, double reward_std) {
  ConfigGroup g;
  g.label = label;
  g.algo_id = algo.at("id").get<std::string>();
  RunSummary run;
  run.config = {{"env", {{"id", env}}}, {"algo", algo}};
  g.runs = {run};
  g.safe_rate = {safe, safe_std};
  g.reward = {reward, reward_std};
  return g;
}

const EnvVerdict& verdict_of(const std::vector<EnvVerdict>& verdicts, const std::string& env) {
  for (const auto& v : verdicts) {
    if (v.env_id == env) return v;
  }
  ADD_FAILURE() << "no verdict for " << env;
  return verdicts.front();
}

// Numbers chosen by hand so that each claim sits on a known side of its threshold.
Report fixture() {
  Report r;
  // Env A: safety holds (DGPPO 0.5 vs the safest baseline 0.75 with σ = 0.25: exactly one σ
  // below), performance fails (task cost 0.625 vs 0.5, σ = max(0.0625, 0.03125) = 0.0625 < 0.125).
  r.groups.push_back(group("dgppo", "A", {{"id", "dgppo"}}, 0.5, 0.125, -0.625, 0.0625));
  r.groups.push_back(group("hcbfcrpo", "A", {{"id", "hcbfcrpo"}}, 0.75, 0.25, -1.0, 0.1));
  r.groups.push_back(group("informarl cost_weight=0.1", "A", {{"id", "informarl"}, {"cost_weight", 0.1}},
                           0.25, 0.0, -0.75, 0.0));
  r.groups.push_back(group("informarl cost_weight=0", "A", {{"id", "informarl"}, {"cost_weight", 0.0}},
                           0.125, 0.0, -0.5, 0.03125));
  // Env B: safety fails (0.5 vs 0.875, σ 0.125 < 0.375), performance holds (0.25 < 0.5); two
  // baselines tie on the safe rate and share rank 1.
  r.groups.push_back(group("dgppo", "B", {{"id", "dgppo"}}, 0.5, 0.125, -0.25, 0.0));
  r.groups.push_back(group("crpo", "B", {{"id", "crpo"}}, 0.875, 0.0, -2.0, 0.0));
  r.groups.push_back(group("informarl_lagr", "B", {{"id", "informarl_lagr"}}, 0.875, 0.0, -1.0, 0.0));
  r.groups.push_back(group("informarl cost_weight=0", "B", {{"id", "informarl"}, {"cost_weight", 0.0}},
                           0.0, 0.0, -0.5, 0.0));
  // Env C: two DGPPO configurations (an ablation): not judged.
  r.groups.push_back(group("dgppo alpha=1", "C", {{"id", "dgppo"}, {"alpha", 1.0}}, 1.0, 0.0, -1.0, 0.0));
  r.groups.push_back(group("dgppo alpha=10", "C", {{"id", "dgppo"}, {"alpha", 10.0}}, 0.5, 0.0, -1.0, 0.0));
  // Env D: one seed each (σ = 0): 0.875 against 0.9375 fails; no unconstrained row.
  r.groups.push_back(group("dgppo", "D", {{"id", "dgppo"}}, 0.875, kOneSeed, -1.0, kOneSeed));
  r.groups.push_back(group("crpo", "D", {{"id", "crpo"}}, 0.9375, kOneSeed, -1.0, kOneSeed));
  return r;
}

TEST(ReportVerdict, EachClaimHoldsOrFailsWhereItShould) {
  const auto verdicts = judge_paper_claims(fixture());
  ASSERT_EQ(verdicts.size(), 4u);
  EXPECT_EQ(verdicts[0].env_id, "A");  // sorted by env id
  const auto& a = verdict_of(verdicts, "A");
  EXPECT_EQ(a.safety.status, Claim::kHolds) << a.safety.detail;
  EXPECT_EQ(a.performance.status, Claim::kFails) << a.performance.detail;
  EXPECT_EQ(a.safety.detail,
            "DGPPO 0.500 ± 0.125 against the safest baseline, hcbfcrpo, 0.750 ± 0.250: less safe by "
            "0.250 ≤ σ 0.250");
  EXPECT_EQ(a.performance.detail,
            "DGPPO task cost 0.625 ± 0.062 against informarl cost_weight=0 0.500 ± 0.031: higher by "
            "0.125 > σ 0.062");
  const auto& b = verdict_of(verdicts, "B");
  EXPECT_EQ(b.safety.status, Claim::kFails);
  EXPECT_THAT(b.safety.detail, HasSubstr("less safe by 0.375 > σ 0.125"));
  EXPECT_EQ(b.performance.status, Claim::kHolds);
  EXPECT_THAT(b.performance.detail, HasSubstr("lower by 0.250"));
  const auto& c = verdict_of(verdicts, "C");
  EXPECT_EQ(c.safety.status, Claim::kUnavailable);
  EXPECT_EQ(c.performance.status, Claim::kUnavailable);
  EXPECT_THAT(c.safety.detail, HasSubstr("2 dgppo configurations"));
  const auto& d = verdict_of(verdicts, "D");
  EXPECT_EQ(d.safety.status, Claim::kFails);
  EXPECT_THAT(d.safety.detail, HasSubstr("DGPPO 0.875 (one seed)"));
  EXPECT_EQ(d.performance.status, Claim::kUnavailable);
  EXPECT_THAT(d.performance.detail, HasSubstr("no unconstrained InforMARL"));
}

TEST(ReportVerdict, RanksBySafeRateAndByTaskCostWithTies) {
  const auto verdicts = judge_paper_claims(fixture());
  const auto& a = verdict_of(verdicts, "A");
  ASSERT_EQ(a.ranks.size(), 4u);  // dgppo, hcbfcrpo, informarl 0.1, informarl 0 (report order)
  EXPECT_EQ(a.ranks[0].safe_rank, 2);
  EXPECT_EQ(a.ranks[1].safe_rank, 1);
  EXPECT_EQ(a.ranks[2].safe_rank, 3);
  EXPECT_EQ(a.ranks[3].safe_rank, 4);
  EXPECT_EQ(a.ranks[0].cost_rank, 2);  // task costs 0.625, 1.0, 0.75, 0.5
  EXPECT_EQ(a.ranks[1].cost_rank, 4);
  EXPECT_EQ(a.ranks[2].cost_rank, 3);
  EXPECT_EQ(a.ranks[3].cost_rank, 1);
  EXPECT_DOUBLE_EQ(a.ranks[0].task_cost, 0.625);
  const auto& b = verdict_of(verdicts, "B");
  EXPECT_EQ(b.ranks[1].safe_rank, 1);  // crpo and informarl_lagr tie at 0.875
  EXPECT_EQ(b.ranks[2].safe_rank, 1);
  EXPECT_EQ(b.ranks[0].safe_rank, 3);
  EXPECT_EQ(b.ranks[3].safe_rank, 4);
}

TEST(ReportVerdict, MarkdownStatesEveryEnvWithItsNumbers) {
  const std::string md = verdict_markdown(judge_paper_claims(fixture()));
  EXPECT_THAT(md, HasSubstr("## Verdict: the paper's claims"));
  EXPECT_THAT(md, HasSubstr("### A\n\n- safety: **holds** — DGPPO 0.500 ± 0.125"));
  EXPECT_THAT(md, HasSubstr("- performance: **fails** — DGPPO task cost 0.625"));
  EXPECT_THAT(md, HasSubstr("### C\n\n- safety: **not judged** — 2 dgppo configurations"));
  EXPECT_THAT(md, HasSubstr("| hcbfcrpo | 0.750 | 1 | 1.000 | 4 |"));
}

TEST(ReportVerdict, OfSeveralUnconstrainedRowsPerformanceIsJudgedAgainstTheCheapest) {
  Report r;
  // A 2x-budget sweep reported with the 1x one: task costs 0.5 (1x) and 0.375 (2x). DGPPO's 0.45
  // beats the first and loses to the second by 0.075 > σ 0.05; neither counts as a baseline.
  r.groups.push_back(group("dgppo", "E", {{"id", "dgppo"}}, 0.9, 0.0, -0.45, 0.05));
  r.groups.push_back(group("informarl cost_weight=0.0", "E", {{"id", "informarl"}, {"cost_weight", 0.0}},
                           0.1, 0.0, -0.5, 0.0));
  r.groups.push_back(group("informarl cost_weight=0.0 train.iterations=1000", "E",
                           {{"id", "informarl"}, {"cost_weight", 0.0}}, 0.2, 0.0, -0.375, kOneSeed));
  r.groups.push_back(group("crpo train.iterations=1000", "E", {{"id", "crpo"}}, 0.8, 0.0, -0.6, 0.0));
  const auto verdicts = judge_paper_claims(r);
  ASSERT_EQ(verdicts.size(), 1u);
  EXPECT_EQ(verdicts[0].performance.status, Claim::kFails);
  EXPECT_EQ(verdicts[0].performance.detail,
            "DGPPO task cost 0.450 ± 0.050 against informarl cost_weight=0.0 train.iterations=1000 "
            "0.375 (one seed): higher by 0.075 > σ 0.050");
  EXPECT_EQ(verdicts[0].safety.status, Claim::kHolds);
  EXPECT_THAT(verdicts[0].safety.detail, HasSubstr("safest baseline, crpo train.iterations=1000, 0.800"));
}

}  // namespace
}  // namespace smarl::experiments
