// The paper's claims as a verdict on a `smarl report` (docs/cli.md#smarl-report), per env:
//   safety       DGPPO's eval safe rate against the safest baseline's: holds when DGPPO's mean is
//                at least the baseline's mean minus one standard deviation;
//   performance  DGPPO's eval task cost (−reward, docs/glossary.md) against the unconstrained
//                InforMARL row's (informarl with cost_weight 0): holds when DGPPO's mean is at most
//                that row's mean plus one standard deviation (of several such rows, e.g. a
//                2x-budget sweep reported with the 1x one, the one with the lowest task cost);
// with σ the larger of the two configurations' sample stds over seeds (0 for a single seed), and
// every configuration's rank by safe rate (1 = safest) and by task cost (1 = cheapest); tied
// means share a rank. The baselines are every configuration but DGPPO and the unconstrained rows.
#pragma once

#include <string>
#include <vector>

#include "experiments/report.h"

namespace smarl::experiments {

struct Claim {
  enum Status { kHolds, kFails, kUnavailable } status = kUnavailable;
  std::string detail;  // the numbers compared, or why the claim could not be judged
};

struct ConfigRank {
  std::string label;
  double safe_rate = 0, task_cost = 0;  // means over seeds
  int safe_rank = 0, cost_rank = 0;
};

struct EnvVerdict {
  std::string env_id;
  Claim safety;
  Claim performance;
  std::vector<ConfigRank> ranks;  // in the report's group order
};

// One verdict per env id found in the report's runs (sorted by id).
std::vector<EnvVerdict> judge_paper_claims(const Report& report);

// The "## Verdict" section of report.md.
std::string verdict_markdown(const std::vector<EnvVerdict>& verdicts);

}  // namespace smarl::experiments
