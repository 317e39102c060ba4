#include "experiments/checkpoint_selection.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "experiments/evaluate_run.h"
#include "experiments/report.h"
#include "experiments/report_numbers.h"
#include "experiments/run_folder.h"
#include "experiments/trainer.h"

namespace smarl::experiments {

namespace fs = std::filesystem;
using core::Json;

namespace {

constexpr const char* kRule =
    "highest safe rate, then lowest normalised cost, then latest checkpoint";

// A saved evaluation's metrics (RUN/eval/<name>.json) as a candidate's score.
CheckpointScore score_of(int64_t checkpoint, const Json& metrics) {
  CheckpointScore score;
  score.checkpoint = checkpoint;
  score.safe_rate = json_number_or_nan(metrics, "safe_rate");
  score.normalized_cost = json_number_or_nan(metrics, "normalized_cost");
  score.reward = json_number_or_nan(metrics, "reward");
  return score;
}

}  // namespace

int64_t choose_checkpoint(const std::vector<CheckpointScore>& scores) {
  if (scores.empty()) throw core::Error("choose_checkpoint: no candidate checkpoint");
  const auto safety = [](const CheckpointScore& s) {
    return std::isfinite(s.safe_rate) ? s.safe_rate : -HUGE_VAL;
  };
  const auto cost = [](const CheckpointScore& s) {
    return std::isfinite(s.normalized_cost) ? s.normalized_cost : HUGE_VAL;
  };
  const CheckpointScore* best = &scores.front();
  for (const auto& s : scores) {
    const bool better =
        safety(s) > safety(*best) ||
        (safety(s) == safety(*best) &&
         (cost(s) < cost(*best) || (cost(s) == cost(*best) && s.checkpoint > best->checkpoint)));
    if (better) best = &s;
  }
  return best->checkpoint;
}

int64_t first_candidate(double from, int64_t latest) {
  // Less a relative 1e-12, so a product that lands a rounding error above an integer
  // (0.55 * 100 = 55.000000000000007) keeps that integer.
  return static_cast<int64_t>(std::ceil(from * static_cast<double>(latest) * (1 - 1e-12)));
}

bool on_save_schedule(int64_t checkpoint, int64_t latest, int64_t save_every) {
  return checkpoint == latest || (save_every > 0 && checkpoint % save_every == 0);
}

std::vector<int64_t> scheduled_candidates(const std::string& run_dir, int64_t latest,
                                          int64_t save_every, double from) {
  const int64_t first = first_candidate(from, latest);
  std::vector<int64_t> checkpoints = checkpoints_newest_first(run_dir);
  std::sort(checkpoints.begin(), checkpoints.end());
  std::vector<int64_t> candidates;
  for (int64_t k : checkpoints) {
    if (k >= first && k <= latest && on_save_schedule(k, latest, save_every)) {
      candidates.push_back(k);
    }
  }
  return candidates;
}

std::string selection_file(const std::string& run_dir) { return run_dir + "/eval/selection.json"; }

Selection select_checkpoints(const std::string& dir, const SelectionOptions& options,
                             const Registries& registries,
                             const std::function<void(const std::string&)>& progress) {
  if (options.episodes < 1) throw core::ConfigError("--episodes", "give at least 1");
  if (!(options.from >= 0 && options.from <= 1)) {
    throw core::ConfigError("--from", "give a share of training from 0 to 1");
  }
  if (options.seed == EvalRunOptions{}.seed) {
    throw core::ConfigError("--seed", std::to_string(options.seed) +
                                          " is the seed `smarl eval` and `smarl scaling` "
                                          "evaluate on: choose on other episodes");
  }
  const Report report = build_report(dir, {}, &registries);
  Selection selection;
  struct Pending {
    size_t run = 0;        // index into selection.runs
    size_t candidate = 0;  // index into that run's candidates
    EvalRunOptions eval;
  };
  std::vector<Pending> pending;  // the candidates without a saved evaluation
  for (const auto& group : report.groups) {
    for (const auto& run : group.runs) {
      const auto latest = latest_checkpoint(run.run_dir);
      if (!run.finished || !latest) {
        selection.skipped.push_back(run.run_dir);
        continue;
      }
      RunSelection entry;
      entry.run_dir = run.run_dir;
      entry.label = group.label;
      entry.seed = run.seed;
      entry.latest = *latest;
      const ExperimentSpec spec = load_run_spec(run.run_dir, registries);
      for (int64_t k :
           scheduled_candidates(run.run_dir, *latest, spec.train.save_every, options.from)) {
        EvalRunOptions eval;
        eval.checkpoint = k;
        eval.episodes = options.episodes;
        eval.seed = options.seed;
        const Json env = eval_env_config(spec.env_config, eval);
        const std::string file = eval_json_path(run.run_dir, k, env.value("num_agents", 0), eval);
        if (const auto doc = read_saved_evaluation(file, k, options.episodes, env, options.seed)) {
          entry.candidates.push_back(score_of(k, doc->at("metrics")));
          ++selection.reused;
        } else {
          pending.push_back({selection.runs.size(), entry.candidates.size(), eval});
          entry.candidates.push_back(CheckpointScore{k});
        }
      }
      selection.runs.push_back(std::move(entry));
    }
  }
  if (selection.runs.empty()) {
    throw core::Error(dir +
                      ": no finished run with a checkpoint to choose from (archived runs "
                      "have none)");
  }
  for (size_t i = 0; i < pending.size(); ++i) {
    RunSelection& run = selection.runs[pending[i].run];
    progress("select " + std::to_string(i + 1) + "/" + std::to_string(pending.size()) + ": " +
             run.label + " seed " + std::to_string(run.seed) + " checkpoint " +
             std::to_string(pending[i].eval.checkpoint) + " (" + std::to_string(options.episodes) +
             " episodes)");
    const EvalRunResult result = evaluate_run(run.run_dir, pending[i].eval, registries);
    CheckpointScore& score = run.candidates[pending[i].candidate];
    score.safe_rate = result.eval.metrics.safe_rate;
    score.normalized_cost = result.eval.normalized_cost;
    score.reward = result.eval.metrics.reward;
  }
  selection.evaluated = static_cast<int>(pending.size());
  for (auto& run : selection.runs) {
    run.chosen = choose_checkpoint(run.candidates);
    Json candidates = Json::array();
    for (const auto& c : run.candidates) {
      candidates.push_back({{"checkpoint", c.checkpoint},
                            {"safe_rate", json_number(c.safe_rate)},
                            {"normalized_cost", json_number(c.normalized_cost)},
                            {"reward", json_number(c.reward)}});
    }
    const Json doc = {{"rule", kRule},          {"episodes", options.episodes},
                      {"seed", options.seed},   {"from", options.from},
                      {"agents", "as trained"}, {"latest", run.latest},
                      {"chosen", run.chosen},   {"candidates", candidates}};
    fs::create_directories(fs::path(selection_file(run.run_dir)).parent_path());
    core::write_file_atomic(selection_file(run.run_dir), doc.dump(2) + "\n");
  }
  return selection;
}

void write_selection_table(const Selection& selection, const SelectionOptions& options,
                           const std::string& dir, const ReportOrigin& origin) {
  std::ostringstream md;
  md << "# Checkpoint selection\n\nMade with `" << origin.command << "` on " << origin.made_at
     << "; machine: " << origin.machine << ".\n\n"
     << "Every scheduled checkpoint (every save_every iterations, and the final one) from "
     << table_number(options.from) << " of training on, evaluated at the trained agent count on "
     << options.episodes << " episodes of root seed " << options.seed
     << " (not those `smarl eval` and `smarl scaling` evaluate on); chosen: " << kRule
     << " (marked **). `smarl scaling DIR --checkpoints selected` evaluates the chosen ones.\n";
  for (const auto& run : selection.runs) {
    md << "\n## " << run.label << ", seed " << run.seed << ": checkpoint " << run.chosen << " of "
       << run.latest << "\n\n`" << fs::relative(run.run_dir, fs::weakly_canonical(dir)).string()
       << "`\n\n"
       << "| checkpoint | safe rate | normalised cost | reward |\n|---|---|---|---|\n";
    for (const auto& c : run.candidates) {
      const char* mark = c.checkpoint == run.chosen ? "**" : "";
      md << "| " << mark << c.checkpoint << mark << " | " << table_number(c.safe_rate) << " | "
         << table_number(c.normalized_cost) << " | " << table_number(c.reward) << " |\n";
    }
  }
  if (!selection.skipped.empty()) {
    md << "\nLeft out (unfinished, or no checkpoint):\n\n";
    for (const auto& run : selection.skipped) {
      md << "- `" << fs::relative(run, fs::weakly_canonical(dir)).string() << "`\n";
    }
  }
  core::write_file_atomic(dir + "/selection.md", md.str());
}

std::optional<int64_t> selected_checkpoint(const std::string& run_dir) {
  const std::string file = selection_file(run_dir);
  if (!fs::is_regular_file(file)) return std::nullopt;
  int64_t chosen = -1, chosen_among = -1;
  try {
    const Json doc = Json::parse(core::read_file(file));
    chosen = doc.at("chosen").get<int64_t>();
    chosen_among = doc.at("latest").get<int64_t>();
  } catch (const std::exception& e) {
    throw core::Error(file + ": cannot be read (" + e.what() + "); run `smarl select` again");
  }
  const auto latest = latest_checkpoint(run_dir);
  if (!latest || chosen_among != *latest) {
    throw core::Error(file + ": chosen among the checkpoints up to " +
                      std::to_string(chosen_among) + ", the run's latest is " +
                      (latest ? std::to_string(*latest) : std::string("none")) +
                      "; run `smarl select` again");
  }
  const auto all = checkpoints_newest_first(run_dir);
  if (std::find(all.begin(), all.end(), chosen) == all.end()) {
    throw core::Error(file + ": names checkpoint " + std::to_string(chosen) +
                      ", which the run does not have; run `smarl select` again");
  }
  return chosen;
}

}  // namespace smarl::experiments
