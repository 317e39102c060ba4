#include "experiments/scaling_study.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <sstream>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "experiments/evaluate_run.h"
#include "experiments/run_folder.h"
#include "experiments/trainer.h"

namespace smarl::experiments {

namespace fs = std::filesystem;
using core::Json;

namespace {

// What one evaluation of one run at one count gives the table.
struct CountFigures {
  double safe_rate = 0, normalized_cost = 0, reward = 0, goal_rate = 0;
  double idle_safe_rate = 0, goal_rate_agent_radius = 0;
  std::string area_size, num_obstacles;
};

double number_or_nan(const Json& metrics, const char* key) {
  const auto it = metrics.find(key);
  return it != metrics.end() && it->is_number() ? it->get<double>() : std::nan("");
}

CountFigures figures_of(const Json& doc) {
  const Json& metrics = doc.at("metrics");
  CountFigures f;
  f.safe_rate = number_or_nan(metrics, "safe_rate");
  f.normalized_cost = number_or_nan(metrics, "normalized_cost");
  f.reward = number_or_nan(metrics, "reward");
  f.goal_rate = number_or_nan(metrics, "goal_rate");
  f.idle_safe_rate = number_or_nan(metrics, "idle_safe_rate");
  f.goal_rate_agent_radius = number_or_nan(metrics, "goal_rate_agent_radius");
  f.area_size = env_config_value(doc.at("env"), "area_size");
  f.num_obstacles = env_config_value(doc.at("env"), "num_obstacles");
  return f;
}

// The saved evaluation when it is there, whole, of this checkpoint, episode count and env, and has
// the normalised cost (older ones do not).
std::optional<CountFigures> saved_figures(const std::string& file, int64_t checkpoint, int episodes,
                                          const Json& env) {
  if (!fs::is_regular_file(file)) return std::nullopt;
  try {
    const Json doc = Json::parse(core::read_file(file));
    if (!doc.contains("metrics") || !doc["metrics"].contains("normalized_cost")) return std::nullopt;
    if (doc.value("checkpoint", int64_t{-1}) != checkpoint || doc.value("episodes", -1) != episodes ||
        doc.value("env", Json()) != env || doc.value("stochastic", true)) {
      return std::nullopt;
    }
    return figures_of(doc);
  } catch (const std::exception&) {
    return std::nullopt;  // torn or foreign: evaluated again (and rewritten atomically)
  }
}

std::string format_stat(const SeedStat& stat) {
  if (!std::isfinite(stat.mean)) return "n/a";
  char buffer[64];
  if (std::isfinite(stat.std)) {
    std::snprintf(buffer, sizeof(buffer), "%.3f ± %.3f", stat.mean, stat.std);
  } else {
    std::snprintf(buffer, sizeof(buffer), "%.3f", stat.mean);
  }
  return buffer;
}

std::string format_full(double value) {
  if (!std::isfinite(value)) return "";
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%.10g", value);
  return buffer;
}

Json stat_json(const SeedStat& stat) {
  return {{"mean", std::isfinite(stat.mean) ? Json(stat.mean) : Json(nullptr)},
          {"std", std::isfinite(stat.std) ? Json(stat.std) : Json(nullptr)}};
}

}  // namespace

ScalingStudy run_scaling_study(const std::string& dir, const ScalingOptions& options,
                               const Registries& registries,
                               const std::function<void(const std::string&)>& progress) {
  if (options.agents.empty()) throw core::ConfigError("--agents", "give at least one agent count");
  std::vector<int> counts = options.agents;  // increasing, each once
  std::sort(counts.begin(), counts.end());
  counts.erase(std::unique(counts.begin(), counts.end()), counts.end());
  for (const auto& [count, episodes] : options.episodes_at) {
    if (!std::binary_search(counts.begin(), counts.end(), count)) {
      throw core::ConfigError("--episodes-at", std::to_string(count) + " is not one of --agents");
    }
    if (episodes < 1) {
      throw core::ConfigError("--episodes-at", "at " + std::to_string(count) +
                                                   " agents: " + std::to_string(episodes) +
                                                   " episodes (give >= 1)");
    }
  }
  const auto episodes_at = [&](int count) {
    const auto it = options.episodes_at.find(count);
    return it == options.episodes_at.end() ? options.episodes : it->second;
  };
  const Report report = build_report(dir, {}, &registries);
  ScalingStudy study;
  int total = 0, done = 0;
  for (const auto& group : report.groups) {
    for (const auto& run : group.runs) {
      if (run.finished && latest_checkpoint(run.run_dir)) total += static_cast<int>(counts.size());
    }
  }
  for (const auto& group : report.groups) {
    ScalingRow row;
    row.label = group.label;
    std::vector<std::vector<CountFigures>> per_count(counts.size());
    for (const auto& run : group.runs) {
      const auto checkpoint = latest_checkpoint(run.run_dir);
      if (!run.finished || !checkpoint) {
        study.skipped.push_back(run.run_dir);
        continue;
      }
      row.runs.push_back(run.run_dir);
      row.env_id = run.config.value("env", Json::object()).value("id", std::string("?"));
      row.trained_agents = run.config.value("env", Json::object()).value("num_agents", 0);
      const Json trained_env = load_run_spec(run.run_dir, registries).env_config;
      for (size_t c = 0; c < counts.size(); ++c) {
        EvalRunOptions eval;
        eval.checkpoint = *checkpoint;
        eval.episodes = episodes_at(counts[c]);
        eval.agents = counts[c];
        eval.keep_density = options.keep_density;
        eval.env_overrides = options.env_overrides;
        ++done;
        const Json env = eval_env_config(trained_env, eval);
        const std::string file = eval_json_path(run.run_dir, *checkpoint, env.value("num_agents", counts[c]), eval);
        if (auto saved = saved_figures(file, *checkpoint, eval.episodes, env)) {
          per_count[c].push_back(*saved);
          ++study.reused;
          continue;
        }
        progress("scaling " + std::to_string(done) + "/" + std::to_string(total) + ": " +
                 group.label + " seed " + std::to_string(run.seed) + " at " +
                 std::to_string(counts[c]) + " agents (" + std::to_string(eval.episodes) +
                 " episodes)");
        const EvalRunResult result = evaluate_run(run.run_dir, eval, registries);
        per_count[c].push_back(figures_of(Json::parse(core::read_file(result.json_path))));
        ++study.evaluated;
      }
    }
    if (row.runs.empty()) continue;
    for (size_t c = 0; c < counts.size(); ++c) {
      ScalingPoint point;
      point.agents = counts[c];
      point.episodes = episodes_at(counts[c]);
      point.seeds = static_cast<int>(per_count[c].size());
      point.area_size = per_count[c].front().area_size;
      point.num_obstacles = per_count[c].front().num_obstacles;
      std::vector<double> safe, cost, reward, goal, idle_safe, goal_agent;
      for (const auto& f : per_count[c]) {
        safe.push_back(f.safe_rate);
        cost.push_back(f.normalized_cost);
        reward.push_back(f.reward);
        goal.push_back(f.goal_rate);
        idle_safe.push_back(f.idle_safe_rate);
        goal_agent.push_back(f.goal_rate_agent_radius);
      }
      point.safe_rate = seed_stat(safe);
      point.normalized_cost = seed_stat(cost);
      point.reward = seed_stat(reward);
      point.goal_rate = seed_stat(goal);
      point.idle_safe_rate = seed_stat(idle_safe);
      point.goal_rate_agent_radius = seed_stat(goal_agent);
      row.points.push_back(point);
    }
    study.rows.push_back(std::move(row));
  }
  if (study.rows.empty()) {
    throw core::Error(dir + ": no finished run with a checkpoint to evaluate (archived runs have none)");
  }
  return study;
}

void write_scaling_files(const ScalingStudy& study, const std::string& dir,
                         const ReportOrigin& origin, const std::string& stem) {
  std::ostringstream md, csv;
  md << "# Scaling study\n\nMade with `" << origin.command << "` on " << origin.made_at
     << "; machine: " << origin.machine << ".\n\n"
     << "Each finished run evaluated with `smarl eval` at every agent count, at the trained agent "
        "and "
        "obstacle densities where `--keep-density` was on. Mean ± sample std over seeds. "
        "Normalised "
        "cost: the task cost over the same episodes' task cost with every action 0 (1 = no better "
        "than standing still; docs/glossary.md). Standing still: the safe rate of those episodes "
        "with every action 0. Goal rate: within dist2goal; at r: within the agent radius.\n";
  csv << "config,algo,env,trained_agents,agents,area_size,num_obstacles,episodes,seeds,"
         "safe_rate_mean,safe_rate_std,normalized_cost_mean,normalized_cost_std,reward_mean,"
         "reward_std,goal_rate_mean,goal_rate_std,idle_safe_rate_mean,idle_safe_rate_std,"
         "goal_rate_agent_radius_mean,goal_rate_agent_radius_std\n";
  Json rows = Json::array();
  for (const auto& row : study.rows) {
    const std::string algo = row.label.substr(0, row.label.find(' '));
    md << "\n## " << row.label << " (" << row.env_id << ", trained on " << row.trained_agents
       << " agents, " << row.runs.size() << " seed" << (row.runs.size() == 1 ? "" : "s") << ")\n\n"
       << "| agents | area | obstacles | episodes | safe rate | normalised cost | reward "
          "| goal rate | standing still: safe rate | goal rate at r |\n"
       << "|---|---|---|---|---|---|---|---|---|---|\n";
    Json points = Json::array();
    for (const auto& p : row.points) {
      md << "| " << p.agents << " | " << p.area_size << " | " << p.num_obstacles << " | "
         << p.episodes << " | " << format_stat(p.safe_rate) << " | "
         << format_stat(p.normalized_cost) << " | " << format_stat(p.reward) << " | "
         << format_stat(p.goal_rate) << " | " << format_stat(p.idle_safe_rate) << " | "
         << format_stat(p.goal_rate_agent_radius) << " |\n";
      csv << csv_field(row.label) << "," << csv_field(algo) << "," << csv_field(row.env_id) << ","
          << row.trained_agents << "," << p.agents << "," << csv_field(p.area_size) << ","
          << csv_field(p.num_obstacles) << "," << p.episodes << "," << p.seeds;
      for (const SeedStat* stat : {&p.safe_rate, &p.normalized_cost, &p.reward, &p.goal_rate,
                                   &p.idle_safe_rate, &p.goal_rate_agent_radius}) {
        csv << "," << format_full(stat->mean) << "," << format_full(stat->std);
      }
      csv << "\n";
      points.push_back({{"agents", p.agents},
                        {"episodes", p.episodes},
                        {"seeds", p.seeds},
                        {"safe_rate", stat_json(p.safe_rate)},
                        {"normalized_cost", stat_json(p.normalized_cost)},
                        {"reward", stat_json(p.reward)},
                        {"goal_rate", stat_json(p.goal_rate)},
                        {"idle_safe_rate", stat_json(p.idle_safe_rate)},
                        {"goal_rate_agent_radius", stat_json(p.goal_rate_agent_radius)}});
    }
    md << "\nRuns:\n\n";
    for (const auto& run : row.runs) {
      md << "- `" << fs::relative(run, fs::weakly_canonical(dir)).string() << "`\n";
    }
    rows.push_back({{"label", row.label},
                    {"algo", algo},
                    {"env", row.env_id},
                    {"trained_agents", row.trained_agents},
                    {"points", points}});
  }
  if (!study.skipped.empty()) {
    md << "\nLeft out (unfinished, or no checkpoint):\n\n";
    for (const auto& run : study.skipped) {
      md << "- `" << fs::relative(run, fs::weakly_canonical(dir)).string() << "`\n";
    }
  }
  core::write_file_atomic(dir + "/" + stem + ".md", md.str());
  core::write_file_atomic(dir + "/" + stem + ".csv", csv.str());
  core::write_file_atomic(dir + "/" + stem + ".json", Json{{"rows", rows}}.dump(2) + "\n");
}

PlotOutcome draw_scaling_plot(const std::string& dir, const std::string& python,
                              const std::string& stem) {
  return run_plot_script("tools/scaling_plot.py", dir + "/" + stem + ".json", python);
}

std::string scaling_files_stem(const ScalingOptions& options) {
  return options.env_overrides.empty() ? "scaling"
                                       : "scaling_set" + overrides_tag(options.env_overrides);
}

}  // namespace smarl::experiments
