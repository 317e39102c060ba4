#include "experiments/scaling_study.h"

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <optional>
#include <sstream>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "experiments/checkpoint_averaging.h"
#include "experiments/checkpoint_selection.h"
#include "experiments/child_queue.h"
#include "experiments/episode_metrics.h"
#include "experiments/evaluate_run.h"
#include "experiments/report_numbers.h"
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
  // (the env's cost name, share): the eval's unsafe_frac_<cost name> metrics, in the file's
  // (alphabetical) key order.
  std::vector<std::pair<std::string, double>> unsafe_by_constraint;
  std::string area_size, num_obstacles;
};

constexpr const char* kUnsafeFracPrefix = "unsafe_frac_";

// "agent_collisions" -> "agent collisions": the env's cost name back from its metric key.
std::string constraint_name(const std::string& key_suffix) {
  std::string name = key_suffix;
  std::replace(name.begin(), name.end(), '_', ' ');
  return name;
}

template <typename Value>
using Named = std::vector<std::pair<std::string, Value>>;

// Appends each name of `list` that `names` does not hold yet (so names stay in first-seen order).
template <typename Value>
void add_names(const Named<Value>& list, std::vector<std::string>* names) {
  for (const auto& [name, value] : list) {
    if (std::find(names->begin(), names->end(), name) == names->end()) names->push_back(name);
  }
}

// The value of `name` in `list`, or `missing`.
template <typename Value>
Value value_named(const Named<Value>& list, const std::string& name, Value missing) {
  for (const auto& [entry, value] : list) {
    if (entry == name) return value;
  }
  return missing;
}

CountFigures figures_of(const Json& doc) {
  const Json& metrics = doc.at("metrics");
  CountFigures f;
  f.safe_rate = json_number_or_nan(metrics, "safe_rate");
  f.normalized_cost = json_number_or_nan(metrics, "normalized_cost");
  f.reward = json_number_or_nan(metrics, "reward");
  f.goal_rate = json_number_or_nan(metrics, "goal_rate");
  f.idle_safe_rate = json_number_or_nan(metrics, "idle_safe_rate");
  f.goal_rate_agent_radius = json_number_or_nan(metrics, "goal_rate_agent_radius");
  const std::string prefix = kUnsafeFracPrefix;
  for (const auto& [key, value] : metrics.items()) {
    if (key.size() > prefix.size() && key.compare(0, prefix.size(), prefix) == 0 &&
        value.is_number()) {
      f.unsafe_by_constraint.emplace_back(constraint_name(key.substr(prefix.size())),
                                          value.get<double>());
    }
  }
  f.area_size = env_config_value(doc.at("env"), "area_size");
  f.num_obstacles = env_config_value(doc.at("env"), "num_obstacles");
  return f;
}

// The saved evaluation's figures (read_saved_evaluation).
std::optional<CountFigures> saved_figures(const std::string& file, int64_t checkpoint, int episodes,
                                          const Json& env, const std::vector<int64_t>& averaged) {
  const auto doc =
      read_saved_evaluation(file, checkpoint, episodes, env, EvalRunOptions{}.seed, averaged);
  if (!doc) return std::nullopt;
  return figures_of(*doc);
}

// RUN/eval/<name>.json -> RUN/eval/<name>.log: the output of the `smarl eval` that writes it.
std::string log_path_of(const std::string& eval_file) {
  return fs::path(eval_file).replace_extension(".log").string();
}

// The `smarl eval` command line that writes evaluate_run(run_dir, eval)'s file.
std::vector<std::string> eval_command(const ScalingOptions& options, const std::string& run_dir,
                                      const EvalRunOptions& eval) {
  std::vector<std::string> argv = smarl_command(options.smarl_binary, options.plugins);
  argv.push_back("eval");
  argv.push_back(run_dir);
  if (eval.averaged) {
    argv.push_back("--averaged");
  } else {
    argv.push_back("--checkpoint");
    argv.push_back(std::to_string(eval.checkpoint));
  }
  for (const std::string& arg : {std::string("--episodes"), std::to_string(eval.episodes),
                                 std::string("--agents"), std::to_string(eval.agents)}) {
    argv.push_back(arg);
  }
  if (eval.keep_density) argv.push_back("--keep-density");
  for (const auto& assignment : eval.env_overrides) {
    argv.push_back("--set");
    argv.push_back("env." + assignment);
  }
  return argv;
}

std::string format_stat(const SeedStat& stat) { return table_mean_std(stat.mean, stat.std); }

std::string format_full(double value) { return format_number(value, "%.10g"); }

Json stat_json(const SeedStat& stat) {
  return {{"mean", json_number(stat.mean)}, {"std", json_number(stat.std)}};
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
    if (episodes < 1 || episodes > 100000) {
      throw core::ConfigError("--episodes-at", "at " + std::to_string(count) +
                                                   " agents: " + std::to_string(episodes) +
                                                   " episodes (give 1 to 100000)");
    }
  }
  const auto episodes_at = [&](int count) {
    const auto it = options.episodes_at.find(count);
    return it == options.episodes_at.end() ? options.episodes : it->second;
  };
  const Report report = build_report(dir, {}, &registries);
  ScalingStudy study;
  study.checkpoints = options.checkpoints;
  // Every (run, count) of the study in table order; those without a saved evaluation are run
  // below, then every figure is read from its file.
  struct Evaluation {
    size_t row = 0, count = 0;
    std::string run_dir, label;
    int seed = 0;
    EvalRunOptions options;
    std::string file;
    std::optional<CountFigures> figures;
  };
  std::vector<Evaluation> evaluations;
  std::vector<ScalingRow> rows;
  for (const auto& group : report.groups) {
    ScalingRow row;
    row.label = group.label;
    for (const auto& run : group.runs) {
      auto checkpoint = latest_checkpoint(run.run_dir);
      if (!run.finished || !checkpoint) {
        study.skipped.push_back(run.run_dir);
        continue;
      }
      std::vector<int64_t> averaged;  // with kAveraged
      if (options.checkpoints == ScalingCheckpoints::kSelected) {
        checkpoint = selected_checkpoint(run.run_dir);
        if (!checkpoint) {
          throw core::Error(run.run_dir + ": no checkpoint chosen (" + selection_file(run.run_dir) +
                            "); run `smarl select " + dir + "` first");
        }
      } else if (options.checkpoints == ScalingCheckpoints::kAveraged) {
        const auto mean = averaged_checkpoints(run.run_dir);  // throws if stale or damaged
        if (!mean) {
          throw core::Error(run.run_dir + ": no averaged checkpoint (" + averaged_dir(run.run_dir) +
                            "); run `smarl average " + dir + "` first");
        }
        averaged = *mean;
        checkpoint = averaged.back();
        row.averaged.push_back(averaged);
      }
      row.runs.push_back(run.run_dir);
      row.checkpoints.push_back(*checkpoint);
      row.env_id = run.config.value("env", Json::object()).value("id", std::string("?"));
      row.trained_agents = run.config.value("env", Json::object()).value("num_agents", 0);
      const ExperimentSpec spec = load_run_spec(run.run_dir, registries);
      const Json& trained_env = spec.env_config;
      for (size_t c = 0; c < counts.size(); ++c) {
        Evaluation e;
        e.row = rows.size();
        e.count = c;
        e.run_dir = run.run_dir;
        e.label = group.label;
        e.seed = run.seed;
        e.options.averaged = !averaged.empty();
        e.options.checkpoint = e.options.averaged ? -1 : *checkpoint;
        e.options.episodes = episodes_at(counts[c]);
        e.options.agents = counts[c];
        e.options.keep_density = options.keep_density;
        e.options.env_overrides = options.env_overrides;
        const Json env = eval_env_config(trained_env, e.options);
        // An agent count the env refuses fails the study here, before anything is evaluated.
        registries.envs.get(spec.env_id).validate(env, "env");
        e.file =
            eval_json_path(run.run_dir, *checkpoint, env.value("num_agents", counts[c]), e.options);
        e.figures = saved_figures(e.file, *checkpoint, e.options.episodes, env, averaged);
        evaluations.push_back(std::move(e));
      }
    }
    if (!row.runs.empty()) rows.push_back(std::move(row));
  }
  std::vector<Evaluation*> missing;
  for (auto& e : evaluations) {
    if (e.figures) {
      ++study.reused;
    } else {
      missing.push_back(&e);
    }
  }
  const auto announce = [&](size_t i) {
    const Evaluation& e = *missing[i];
    progress("scaling " + std::to_string(i + 1) + "/" + std::to_string(missing.size()) + ": " +
             e.label + " seed " + std::to_string(e.seed) + " at " +
             std::to_string(counts[e.count]) + " agents (" + std::to_string(e.options.episodes) +
             " episodes)" + (options.jobs > 1 ? "; log: " + log_path_of(e.file) : ""));
  };
  if (options.jobs <= 1) {
    for (size_t i = 0; i < missing.size(); ++i) {
      announce(i);
      evaluate_run(missing[i]->run_dir, missing[i]->options, registries);  // writes its file
    }
  } else {
    std::vector<ChildSpec> children;
    for (const Evaluation* e : missing) {
      fs::create_directories(fs::path(e->file).parent_path());
      ChildSpec child;
      child.argv = eval_command(options, e->run_dir, e->options);
      child.log_file = log_path_of(e->file);
      child.end_with_parent = true;  // none is left evaluating when the study is killed
      children.push_back(std::move(child));
    }
    const auto exits = run_child_queue(children, options.jobs, announce);
    for (size_t i = 0; i < missing.size(); ++i) {
      Evaluation& e = *missing[i];
      if (!exits[i]) continue;  // not started after an earlier failure, which throws below
      if (exits[i]->exit_code == 0 && fs::is_regular_file(e.file)) continue;
      const std::string line = last_log_line(children[i].log_file);
      const std::string how = exits[i]->exit_code == 0 ? "it ended without writing " + e.file
                                                       : describe_exit(*exits[i]);
      throw core::Error("scaling: the evaluation of " + e.run_dir + " at " +
                        std::to_string(counts[e.count]) + " agents failed (" + how +
                        (line.empty() ? "" : ": " + line) + "); log: " + children[i].log_file);
    }
  }
  for (Evaluation* e : missing) e->figures = figures_of(Json::parse(core::read_file(e->file)));
  study.evaluated = static_cast<int>(missing.size());
  for (size_t r = 0; r < rows.size(); ++r) {
    ScalingRow& row = rows[r];
    std::vector<std::vector<CountFigures>> per_count(counts.size());
    for (const auto& e : evaluations) {
      if (e.row == r) per_count[e.count].push_back(*e.figures);
    }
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
      std::vector<std::string> constraints;
      for (const auto& f : per_count[c]) add_names(f.unsafe_by_constraint, &constraints);
      for (const std::string& name : constraints) {
        std::vector<double> shares;  // NaN for a seed whose evaluation lacks it (seed_stat: n/a)
        for (const auto& f : per_count[c]) {
          shares.push_back(value_named(f.unsafe_by_constraint, name, std::nan("")));
        }
        point.unsafe_by_constraint.emplace_back(name, seed_stat(shares));
      }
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
        "with every action 0. Goal rate: within dist2goal; at r: within the agent radius. Unsafe: "
        "<constraint>: the share of agents that broke that constraint (an agent may break "
        "several).\n";
  if (study.checkpoints == ScalingCheckpoints::kSelected) {
    md << "\nEach run's checkpoint is the one `smarl select` chose (RUN/eval/selection.json, "
          "named in the runs' lists), not its latest.\n";
  } else if (study.checkpoints == ScalingCheckpoints::kAveraged) {
    md << "\nEach run's policy is its actor averaged over the checkpoints named in the runs' "
          "lists (`smarl average`, RUN/averaged), not its latest checkpoint.\n";
  }
  csv << "config,algo,env,trained_agents,agents,area_size,num_obstacles,episodes,seeds,"
         "safe_rate_mean,safe_rate_std,normalized_cost_mean,normalized_cost_std,reward_mean,"
         "reward_std,goal_rate_mean,goal_rate_std,idle_safe_rate_mean,idle_safe_rate_std,"
         "goal_rate_agent_radius_mean,goal_rate_agent_radius_std";
  std::vector<std::string> constraints;  // of every row, for the CSV's columns
  for (const auto& row : study.rows) {
    for (const auto& p : row.points) add_names(p.unsafe_by_constraint, &constraints);
  }
  for (const std::string& name : constraints) {
    const std::string column = unsafe_frac_key(name);
    csv << "," << column << "_mean," << column << "_std";
  }
  csv << "\n";
  Json rows = Json::array();
  for (const auto& row : study.rows) {
    const std::string algo = row.label.substr(0, row.label.find(' '));
    md << "\n## " << row.label << " (" << row.env_id << ", trained on " << row.trained_agents
       << " agents, " << row.runs.size() << " seed" << (row.runs.size() == 1 ? "" : "s") << ")\n\n"
       << "| agents | area | obstacles | episodes | safe rate | normalised cost | reward "
          "| goal rate | standing still: safe rate | goal rate at r |";
    std::vector<std::string> row_constraints;
    for (const auto& p : row.points) add_names(p.unsafe_by_constraint, &row_constraints);
    for (const std::string& name : row_constraints) md << " unsafe: " << name << " |";
    md << "\n|---|---|---|---|---|---|---|---|---|---|";
    for (size_t k = 0; k < row_constraints.size(); ++k) md << "---|";
    md << "\n";
    Json points = Json::array();
    for (const auto& p : row.points) {
      md << "| " << p.agents << " | " << p.area_size << " | " << p.num_obstacles << " | "
         << p.episodes << " | " << format_stat(p.safe_rate) << " | "
         << format_stat(p.normalized_cost) << " | " << format_stat(p.reward) << " | "
         << format_stat(p.goal_rate) << " | " << format_stat(p.idle_safe_rate) << " | "
         << format_stat(p.goal_rate_agent_radius) << " |";
      const auto share_of = [&](const std::string& name) {
        return value_named(p.unsafe_by_constraint, name, SeedStat{std::nan(""), std::nan("")});
      };
      for (const std::string& name : row_constraints)
        md << " " << format_stat(share_of(name)) << " |";
      md << "\n";
      csv << csv_field(row.label) << "," << csv_field(algo) << "," << csv_field(row.env_id) << ","
          << row.trained_agents << "," << p.agents << "," << csv_field(p.area_size) << ","
          << csv_field(p.num_obstacles) << "," << p.episodes << "," << p.seeds;
      for (const SeedStat* stat : {&p.safe_rate, &p.normalized_cost, &p.reward, &p.goal_rate,
                                   &p.idle_safe_rate, &p.goal_rate_agent_radius}) {
        csv << "," << format_full(stat->mean) << "," << format_full(stat->std);
      }
      for (const std::string& name : constraints) {
        const SeedStat stat = share_of(name);
        csv << "," << format_full(stat.mean) << "," << format_full(stat.std);
      }
      Json unsafe = Json::object();  // the point's own constraints; null where a seed lacks one
      for (const auto& [name, stat] : p.unsafe_by_constraint) unsafe[name] = stat_json(stat);
      csv << "\n";
      points.push_back({{"agents", p.agents},
                        {"episodes", p.episodes},
                        {"seeds", p.seeds},
                        {"safe_rate", stat_json(p.safe_rate)},
                        {"normalized_cost", stat_json(p.normalized_cost)},
                        {"reward", stat_json(p.reward)},
                        {"goal_rate", stat_json(p.goal_rate)},
                        {"idle_safe_rate", stat_json(p.idle_safe_rate)},
                        {"goal_rate_agent_radius", stat_json(p.goal_rate_agent_radius)},
                        {"unsafe_by_constraint", unsafe}});
    }
    md << "\nRuns:\n\n";
    for (size_t r = 0; r < row.runs.size(); ++r) {
      md << "- `" << fs::relative(row.runs[r], fs::weakly_canonical(dir)).string() << "`";
      if (study.checkpoints == ScalingCheckpoints::kSelected) {
        md << " (checkpoint " << row.checkpoints[r] << ")";
      } else if (study.checkpoints == ScalingCheckpoints::kAveraged) {
        md << " (averaged over checkpoints " << row.averaged[r].front() << "-"
           << row.averaged[r].back() << ", " << row.averaged[r].size() << ")";
      }
      md << "\n";
    }
    rows.push_back({{"label", row.label},
                    {"algo", algo},
                    {"env", row.env_id},
                    {"trained_agents", row.trained_agents},
                    {"points", points}});
    if (study.checkpoints == ScalingCheckpoints::kSelected) {
      rows.back()["checkpoints"] = row.checkpoints;
    } else if (study.checkpoints == ScalingCheckpoints::kAveraged) {
      rows.back()["averaged_checkpoints"] = row.averaged;
    }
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
  const char* stem = options.checkpoints == ScalingCheckpoints::kSelected   ? "scaling_selected"
                     : options.checkpoints == ScalingCheckpoints::kAveraged ? "scaling_averaged"
                                                                            : "scaling";
  return std::string(stem) +
         (options.env_overrides.empty() ? "" : "_set" + overrides_tag(options.env_overrides));
}

}  // namespace smarl::experiments
