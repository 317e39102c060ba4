// `smarl scaling DIR --agents N...` (the paper's scalability study, docs/experiments.md): every
// finished run under DIR, grouped into configurations as `smarl report` groups them, evaluated
// with `smarl eval` at each agent count at the trained agent and obstacle densities, and the table
// of safe rate, normalised cost (EvalResult::normalized_cost), reward and goal rate against the
// agent count, as mean ± sample std over seeds: DIR/scaling.md, scaling.csv, scaling.json and the
// plot scaling.png (tools/scaling_plot.py).
//
// An evaluation already on disk (RUN/eval/<the name evaluate_run gives it>) of the same checkpoint,
// episode count and env config, with a normalised cost, is read back instead of run again, so a
// study that was stopped resumes where it was.
#pragma once

#include <functional>
#include <map>
#include <string>
#include <utility>
#include <vector>

#include "experiments/registries.h"
#include "experiments/report.h"
#include "experiments/report_origin.h"

namespace smarl::experiments {

enum class ScalingCheckpoints { kLatest, kSelected, kAveraged };

struct ScalingOptions {
  std::vector<int> agents;   // the agent counts, e.g. 8, 16, ..., 512 (tabulated sorted, each once)
  int episodes = 32;         // per run and count
  // Per-count episode counts that replace `episodes` at that count (4096 -> 8): evaluate_run steps
  // all episodes as one batch of envs, so memory grows with agents x episodes. Every key must be
  // one of `agents`.
  std::map<int, int> episodes_at;
  bool keep_density = true;  // scale the arena and obstacles with N (EvalRunOptions::keep_density)
  // "key=value" on the env of every evaluation (EvalRunOptions::env_overrides, smarl eval --set).
  std::vector<std::string> env_overrides;
  // Evaluations at a time. 1: in this process, one after another. More: as `smarl eval` processes
  // of smarl_binary (with the plugins), each writing the file evaluate_run would and its output
  // beside it (RUN/eval/<name>.log); the same figures, since an evaluation is deterministic.
  int jobs = 1;
  // Which checkpoint of each run: its latest; the one `smarl select` chose
  // (RUN/eval/selection.json, experiments/checkpoint_selection.h), files scaling_selected*; or the
  // actor `smarl average` averaged (RUN/averaged, experiments/checkpoint_averaging.h), files
  // scaling_averaged*. A run without the selection or average (or with a stale one) fails the
  // study.
  ScalingCheckpoints checkpoints = ScalingCheckpoints::kLatest;
  std::string smarl_binary;
  std::vector<std::string> plugins;
};

// The study's file names without extension: "scaling", "scaling_selected" with the selected
// checkpoints or "scaling_averaged" with the averaged ones, then "_set<h>" with env overrides (h:
// overrides_tag), so each variant keeps the plain study's files.
std::string scaling_files_stem(const ScalingOptions& options);

struct ScalingPoint {
  int agents = 0;
  int episodes = 0;                      // per run at this count
  std::string area_size, num_obstacles;  // as the env config has them ("-" where it has none)
  SeedStat safe_rate, normalized_cost, reward, goal_rate;
  // The same episodes with every action 0 (n/a in evaluations saved before it existed), and the
  // goal rate within the agent radius.
  SeedStat idle_safe_rate, goal_rate_agent_radius;
  // (the env's cost name, share of agents that broke that constraint), by name: the evaluations'
  // unsafe_frac_<cost name> metrics, which constraint the unsafe agents broke (none in evaluations
  // saved before they existed; n/a where one seed's lacks it).
  std::vector<std::pair<std::string, SeedStat>> unsafe_by_constraint;
  int seeds = 0;
};

struct ScalingRow {
  std::string label;   // the report's label of the configuration
  std::string env_id;
  int trained_agents = 0;
  std::vector<std::string> runs;      // run folders, by seed
  std::vector<int64_t> checkpoints;   // the checkpoint evaluated of each run (averaged: the last)
  std::vector<std::vector<int64_t>> averaged;  // with kAveraged: the checkpoints of each run's mean
  std::vector<ScalingPoint> points;   // by increasing agent count
};

struct ScalingStudy {
  std::vector<ScalingRow> rows;
  std::vector<std::string> skipped;  // run folders without a final checkpoint (unfinished, archived)
  int evaluated = 0, reused = 0;     // evaluations run now / read back
  ScalingCheckpoints checkpoints = ScalingCheckpoints::kLatest;  // ScalingOptions::checkpoints
};

// `progress` gets one line before each evaluation it runs. Throws core::Error when DIR has no
// finished run, or for an agent count an env refuses (its ConfigError) before evaluating anything,
// or when an evaluation process fails (after the running ones end; none starts after it).
ScalingStudy run_scaling_study(const std::string& dir, const ScalingOptions& options,
                               const Registries& registries,
                               const std::function<void(const std::string&)>& progress);

// DIR/scaling.md (origin, one table per configuration, the runs), DIR/scaling.csv (config, algo,
// env, trained_agents, agents, area_size, num_obstacles, seeds, safe_rate_mean, safe_rate_std,
// normalized_cost_mean, normalized_cost_std, reward_mean, reward_std, goal_rate_mean,
// goal_rate_std, idle_safe_rate_mean, idle_safe_rate_std, goal_rate_agent_radius_mean,
// goal_rate_agent_radius_std, then unsafe_frac_<cost>_mean and _std for every constraint of any
// row, empty where a row's env has no such constraint) and DIR/scaling.json (the same, read by
// tools/scaling_plot.py). With another stem (scaling_files_stem), DIR/<stem>.md, .csv and .json.
void write_scaling_files(const ScalingStudy& study, const std::string& dir,
                         const ReportOrigin& origin, const std::string& stem = "scaling");

// tools/scaling_plot.py DIR/<stem>.json -> DIR/<stem>.png: safe rate and normalised cost against
// the agent count (log scale), one line per configuration with a ± std band.
PlotOutcome draw_scaling_plot(const std::string& dir, const std::string& python,
                              const std::string& stem = "scaling");

}  // namespace smarl::experiments
