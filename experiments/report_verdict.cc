#include "experiments/report_verdict.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>
#include <sstream>

#include "experiments/report_numbers.h"

namespace smarl::experiments {

using core::Json;

namespace {

std::string env_of(const ConfigGroup& group) {
  const Json& config = group.runs.front().config;
  if (!config.contains("env") || !config["env"].is_object()) return "?";
  return config["env"].value("id", std::string("?"));
}

bool is_unconstrained_informarl(const ConfigGroup& group) {
  if (group.algo_id != "informarl") return false;
  const Json& config = group.runs.front().config;
  const auto algo = config.find("algo");
  if (algo == config.end() || !algo->is_object()) return false;
  const auto weight = algo->find("cost_weight");
  return weight != algo->end() && weight->is_number() && weight->get<double>() == 0.0;
}

double task_cost(const ConfigGroup& group) { return -group.reward.mean; }
double std_or_zero(double std) { return std::isfinite(std) ? std : 0.0; }

std::string mean_pm(double mean, double std) {
  return std::isfinite(std) ? table_number(mean) + " ± " + table_number(std)
                            : table_number(mean) + " (one seed)";
}

// 1 + the number of values strictly better (higher when `higher_is_better`); 0 for a missing value.
int rank_of(double value, const std::vector<double>& values, bool higher_is_better) {
  if (!std::isfinite(value)) return 0;
  int better = 0;
  for (double other : values) better += higher_is_better ? other > value : other < value;
  return 1 + better;
}

Claim judge_safety(const ConfigGroup& dgppo, const std::vector<const ConfigGroup*>& baselines) {
  Claim claim;
  const ConfigGroup* safest = nullptr;
  for (const auto* group : baselines) {
    if (!std::isfinite(group->safe_rate.mean)) continue;
    if (!safest || group->safe_rate.mean > safest->safe_rate.mean) safest = group;
  }
  if (!safest) {
    claim.detail = "no baseline configuration with a safe rate";
    return claim;
  }
  if (!std::isfinite(dgppo.safe_rate.mean)) {
    claim.detail = "DGPPO has no safe rate";
    return claim;
  }
  const double sigma = std::max(std_or_zero(dgppo.safe_rate.std), std_or_zero(safest->safe_rate.std));
  const double gap = dgppo.safe_rate.mean - safest->safe_rate.mean;  // > 0: DGPPO safer
  claim.status = gap >= -sigma ? Claim::kHolds : Claim::kFails;
  claim.detail = "DGPPO " + mean_pm(dgppo.safe_rate.mean, dgppo.safe_rate.std) +
                 " against the safest baseline, " + safest->label + ", " +
                 mean_pm(safest->safe_rate.mean, safest->safe_rate.std) + ": " +
                 (gap >= 0 ? "safer by " + table_number(gap)
                           : "less safe by " + table_number(-gap) +
                                 (gap >= -sigma ? " ≤ " : " > ") + "σ " + table_number(sigma));
  return claim;
}

Claim judge_performance(const ConfigGroup& dgppo, const ConfigGroup* unconstrained) {
  Claim claim;
  if (!unconstrained) {
    claim.detail = "no unconstrained InforMARL configuration (informarl with cost_weight 0)";
    return claim;
  }
  if (!std::isfinite(dgppo.reward.mean) || !std::isfinite(unconstrained->reward.mean)) {
    claim.detail = "a reward is missing";
    return claim;
  }
  const double sigma = std::max(std_or_zero(dgppo.reward.std), std_or_zero(unconstrained->reward.std));
  const double excess = task_cost(dgppo) - task_cost(*unconstrained);  // > 0: DGPPO costlier
  claim.status = excess <= sigma ? Claim::kHolds : Claim::kFails;
  claim.detail = "DGPPO task cost " + mean_pm(task_cost(dgppo), dgppo.reward.std) + " against " +
                 unconstrained->label + " " +
                 mean_pm(task_cost(*unconstrained), unconstrained->reward.std) + ": " +
                 (excess <= 0 ? "lower by " + table_number(-excess)
                              : "higher by " + table_number(excess) +
                                    (excess <= sigma ? " ≤ " : " > ") + "σ " + table_number(sigma));
  return claim;
}

EnvVerdict judge_env(const std::string& env_id, const std::vector<const ConfigGroup*>& groups) {
  EnvVerdict verdict;
  verdict.env_id = env_id;
  std::vector<const ConfigGroup*> dgppo, baselines;
  const ConfigGroup* unconstrained = nullptr;
  for (const auto* group : groups) {
    if (group->algo_id == "dgppo") {
      dgppo.push_back(group);
    } else if (is_unconstrained_informarl(*group)) {
      // Several (a 2x-budget sweep reported with the 1x one): the cheapest is the one to match.
      if (!unconstrained || task_cost(*group) < task_cost(*unconstrained)) unconstrained = group;
    } else {
      baselines.push_back(group);
    }
  }
  if (dgppo.size() == 1) {
    verdict.safety = judge_safety(*dgppo.front(), baselines);
    verdict.performance = judge_performance(*dgppo.front(), unconstrained);
  } else {
    const std::string why = dgppo.empty() ? "no dgppo configuration"
                                          : std::to_string(dgppo.size()) +
                                                " dgppo configurations (the claims need exactly one)";
    verdict.safety.detail = verdict.performance.detail = why;
  }
  std::vector<double> safe_rates, costs;
  for (const auto* group : groups) {
    safe_rates.push_back(group->safe_rate.mean);
    costs.push_back(task_cost(*group));
  }
  for (const auto* group : groups) {
    verdict.ranks.push_back({group->label, group->safe_rate.mean, task_cost(*group),
                             rank_of(group->safe_rate.mean, safe_rates, true),
                             rank_of(task_cost(*group), costs, false)});
  }
  return verdict;
}

const char* status_text(Claim::Status status) {
  switch (status) {
    case Claim::kHolds: return "holds";
    case Claim::kFails: return "fails";
    case Claim::kUnavailable: break;
  }
  return "not judged";
}

}  // namespace

std::vector<EnvVerdict> judge_paper_claims(const Report& report) {
  std::map<std::string, std::vector<const ConfigGroup*>> by_env;
  for (const auto& group : report.groups) by_env[env_of(group)].push_back(&group);
  std::vector<EnvVerdict> verdicts;
  for (const auto& [env_id, groups] : by_env) verdicts.push_back(judge_env(env_id, groups));
  return verdicts;
}

std::string verdict_markdown(const std::vector<EnvVerdict>& verdicts) {
  std::ostringstream md;
  md << "\n## Verdict: the paper's claims\n\n"
     << "Safety holds when DGPPO's mean eval safe rate is at least the safest baseline's minus σ; "
        "performance holds when DGPPO's mean eval task cost (−reward) is at most the unconstrained "
        "InforMARL row's (cost_weight 0; of several, the cheapest) plus σ. σ is the larger sample std over seeds of the two "
        "configurations compared (0 for one seed). Baselines: every configuration but DGPPO and "
        "the unconstrained rows. Ranks: 1 = safest, 1 = lowest task cost.\n";
  for (const auto& v : verdicts) {
    md << "\n### " << v.env_id << "\n\n"
       << "- safety: **" << status_text(v.safety.status) << "** — " << v.safety.detail << "\n"
       << "- performance: **" << status_text(v.performance.status) << "** — " << v.performance.detail
       << "\n\n"
       << "| configuration | safe rate | rank | task cost | rank |\n|---|---|---|---|---|\n";
    for (const auto& r : v.ranks) {
      auto rank = [](int value) { return value > 0 ? std::to_string(value) : std::string("n/a"); };
      md << "| " << r.label << " | " << table_number(r.safe_rate) << " | " << rank(r.safe_rank)
         << " | " << table_number(r.task_cost) << " | " << rank(r.cost_rank) << " |\n";
    }
  }
  return md.str();
}

}  // namespace smarl::experiments
