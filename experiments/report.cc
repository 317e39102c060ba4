#include "experiments/report.h"

#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <limits>
#include <map>
#include <optional>
#include <set>
#include <sstream>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/install_paths.h"
#include "core/metrics.h"
#include "experiments/child_process.h"
#include "experiments/experiment_spec.h"
#include "experiments/report_numbers.h"
#include "experiments/report_verdict.h"
#include "experiments/run_folder.h"

namespace smarl::experiments {

namespace fs = std::filesystem;
using core::Json;

namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();
// The plot script's exit status when its python has no matplotlib.
constexpr int kNoMatplotlib = 4;

// The resolved config without what does not change the experiment: its seed and where and how fast
// it ran.
Json group_key(Json config) {
  config.erase("description");
  if (config.contains("train") && config["train"].is_object()) {
    for (const char* key : {"seed", "runs_dir", "num_threads", "device"}) config["train"].erase(key);
  }
  return config;
}

void flatten(const Json& value, const std::string& path, std::map<std::string, std::string>& out) {
  if (value.is_object() && !value.empty()) {
    for (const auto& item : value.items()) {
      flatten(item.value(), path.empty() ? item.key() : path + "." + item.key(), out);
    }
  } else {
    out[path] = value.is_string() ? value.get<std::string>() : value.dump();
  }
}

double number_or_nan(const core::MetricsRow& row, const char* key) {
  return row.has(key) ? row.get(key) : kNaN;
}

std::optional<RunSummary> summarize_run(const fs::path& dir, const Registries* registries) {
  RunSummary run;
  run.run_dir = dir.string();
  run.config = read_resolved_config(run.run_dir);
  if (registries) {
    try {
      run.config = parse_experiment(run.config, *registries).resolved();
    } catch (const core::Error&) {
      // A key this build no longer has (or an id it does not register): grouped as written.
    }
  }
  run.seed = run.config.value("train", Json::object()).value("seed", int64_t{0});
  run.finished = run_finished(run.run_dir);
  const auto rows = core::read_jsonl_metrics((dir / "metrics.jsonl").string());
  const core::MetricsRow* eval = nullptr;
  for (const auto& row : rows) {
    if (row.has("eval/reward") || row.has("eval/violation") || row.has("eval/safe_rate")) eval = &row;
  }
  if (!eval) return std::nullopt;
  run.eval_iteration = number_or_nan(*eval, "iteration");
  run.reward = number_or_nan(*eval, "eval/reward");
  run.violation = number_or_nan(*eval, "eval/violation");
  run.safe_rate = number_or_nan(*eval, "eval/safe_rate");
  run.goal_rate = number_or_nan(*eval, "eval/goal_rate");
  run.goal_rate_agent_radius = number_or_nan(*eval, "eval/goal_rate_agent_radius");
  run.env_steps = number_or_nan(rows.back(), "env_steps");
  run.extra_env_steps = number_or_nan(rows.back(), "extra_env_steps");
  run.wall_time = number_or_nan(rows.back(), "wall_time");
  return run;
}

// Labels every group: its algo id, then the algo parameters that differ among the groups of that
// algo id, then the other keys that differ among all groups.
void label_groups(std::vector<ConfigGroup>& groups) {
  std::vector<std::map<std::string, std::string>> flat(groups.size());
  for (size_t g = 0; g < groups.size(); ++g) flatten(group_key(groups[g].runs.front().config), "", flat[g]);
  auto differs = [&](const std::string& key, const std::vector<size_t>& members) {
    std::set<std::string> values;
    for (size_t g : members) {
      const auto it = flat[g].find(key);
      values.insert(it == flat[g].end() ? std::string("\x01<absent>") : it->second);
    }
    return values.size() > 1;
  };
  std::vector<size_t> all(groups.size());
  for (size_t g = 0; g < groups.size(); ++g) all[g] = g;
  for (size_t g = 0; g < groups.size(); ++g) {
    std::vector<size_t> same_algo;
    for (size_t h : all) {
      if (groups[h].algo_id == groups[g].algo_id) same_algo.push_back(h);
    }
    std::string label = groups[g].algo_id;
    std::string others;
    for (const auto& [key, value] : flat[g]) {
      if (key == "algo.id") continue;
      if (key.rfind("algo.", 0) == 0) {
        if (differs(key, same_algo)) label += " " + key.substr(5) + "=" + value;
      } else if (differs(key, all)) {
        others += " " + key + "=" + value;
      }
    }
    groups[g].label = label + others;
  }
}

std::string quoted_csv_field(const std::string& text) {
  if (text.find_first_of(",\"\n") == std::string::npos) return text;
  std::string quoted = "\"";
  for (char c : text) quoted += c == '"' ? std::string("\"\"") : std::string(1, c);
  return quoted + "\"";
}

std::string mean_std(const SeedStat& stat, const char* format) {
  return table_mean_std(stat.mean, stat.std, format);
}

Json stat_json(const SeedStat& stat, const std::vector<double>& values) {
  Json list = Json::array();
  for (double v : values) list.push_back(json_number(v));
  return {{"mean", json_number(stat.mean)}, {"std", json_number(stat.std)}, {"values", list}};
}

template <class F>
std::vector<double> values_of(const ConfigGroup& group, F field) {
  std::vector<double> values;
  for (const auto& run : group.runs) values.push_back(field(run));
  return values;
}

// Whether `program` (a path, or a name looked up on PATH) is an executable file.
bool runnable(const std::string& program) {
  if (program.find('/') != std::string::npos) return ::access(program.c_str(), X_OK) == 0;
  const char* path = std::getenv("PATH");
  std::istringstream dirs(path ? path : "");
  std::string dir;
  while (std::getline(dirs, dir, ':')) {
    if (!dir.empty() && ::access((fs::path(dir) / program).c_str(), X_OK) == 0) return true;
  }
  return false;
}

bool same_figure(double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); }

// Whether two runs of one configuration and seed end with the same figures (one is a copy of the
// other, e.g. its `smarl archive` copy).
bool same_result(const RunSummary& a, const RunSummary& b) {
  return a.finished == b.finished && same_figure(a.eval_iteration, b.eval_iteration) &&
         same_figure(a.reward, b.reward) && same_figure(a.violation, b.violation) &&
         same_figure(a.safe_rate, b.safe_rate) && same_figure(a.goal_rate, b.goal_rate) &&
         same_figure(a.goal_rate_agent_radius, b.goal_rate_agent_radius) &&
         same_figure(a.env_steps, b.env_steps) && same_figure(a.wall_time, b.wall_time);
}

// Adds `run` to its group, counting each seed once: of two runs of one seed the finished one (a rerun
// still going is left out), else the further one, else the one found first (of two copies, or of two
// finished runs with different results, e.g. on another device: then marked different_result).
void add_seed_run(ConfigGroup& group, RunSummary run, std::vector<Report::Duplicate>& duplicates) {
  auto same_seed = std::find_if(group.runs.begin(), group.runs.end(),
                                [&](const RunSummary& r) { return r.seed == run.seed; });
  if (same_seed == group.runs.end()) {
    group.runs.push_back(std::move(run));
    return;
  }
  const bool different = same_seed->finished && run.finished && !same_result(*same_seed, run);
  const bool replace = (run.finished && !same_seed->finished) ||
                       (!run.finished && !same_seed->finished && run.eval_iteration > same_seed->eval_iteration);
  duplicates.push_back({replace ? same_seed->run_dir : run.run_dir, replace ? run.run_dir : same_seed->run_dir,
                        run.seed, different});
  if (replace) *same_seed = std::move(run);
}

}  // namespace

SeedStat seed_stat(const std::vector<double>& values) {
  SeedStat stat{kNaN, kNaN};
  if (values.empty()) return stat;
  double sum = 0;
  for (double v : values) sum += v;
  stat.mean = sum / static_cast<double>(values.size());
  if (values.size() < 2) return stat;
  double squares = 0;
  for (double v : values) squares += (v - stat.mean) * (v - stat.mean);
  stat.std = std::sqrt(squares / static_cast<double>(values.size() - 1));
  return stat;
}

Report build_report(const std::string& dir, const std::vector<std::string>& also,
                    const Registries* registries) {
  // Each folder's runs sorted, `dir`'s first: of two copies of one run the first found is kept.
  std::vector<fs::path> run_dirs;
  std::vector<std::string> roots{dir};
  roots.insert(roots.end(), also.begin(), also.end());
  for (const auto& root : roots) {
    if (!fs::is_directory(root)) throw core::IoError(root + ": not a folder");
    std::vector<fs::path> found;
    for (auto it = fs::recursive_directory_iterator(root); it != fs::recursive_directory_iterator(); ++it) {
      if (!it->is_directory()) continue;
      if (fs::is_regular_file(it->path() / "resolved_config.json") &&
          fs::is_regular_file(it->path() / "metrics.jsonl")) {
        found.push_back(fs::weakly_canonical(it->path()));
        it.disable_recursion_pending();  // checkpoints, eval, videos
      }
    }
    std::sort(found.begin(), found.end());
    for (auto& path : found) {
      if (std::find(run_dirs.begin(), run_dirs.end(), path) == run_dirs.end()) run_dirs.push_back(std::move(path));
    }
  }
  Report report;
  std::vector<std::pair<Json, ConfigGroup>> groups;
  for (const auto& run_dir : run_dirs) {
    auto run = summarize_run(run_dir, registries);
    if (!run) {
      report.skipped.push_back(run_dir.string());
      continue;
    }
    const Json key = group_key(run->config);
    auto it = std::find_if(groups.begin(), groups.end(), [&](const auto& g) { return g.first == key; });
    if (it == groups.end()) {
      groups.emplace_back(key, ConfigGroup{});
      it = std::prev(groups.end());
      it->second.algo_id = run->config.value("algo", Json::object()).value("id", std::string("?"));
    }
    add_seed_run(it->second, std::move(*run), report.duplicates);
  }
  if (groups.empty()) {
    throw core::Error(dir + (also.empty() ? "" : " (and the included folders)") + ": no run with an evaluation found (a run folder holds resolved_config.json "
                      "and metrics.jsonl)");
  }
  for (auto& [key, group] : groups) {
    std::stable_sort(group.runs.begin(), group.runs.end(),
                     [](const RunSummary& a, const RunSummary& b) { return a.seed < b.seed; });
    group.reward = seed_stat(values_of(group, [](const RunSummary& r) { return r.reward; }));
    group.violation = seed_stat(values_of(group, [](const RunSummary& r) { return r.violation; }));
    group.safe_rate = seed_stat(values_of(group, [](const RunSummary& r) { return r.safe_rate; }));
    group.goal_rate = seed_stat(values_of(group, [](const RunSummary& r) { return r.goal_rate; }));
    group.goal_rate_agent_radius =
        seed_stat(values_of(group, [](const RunSummary& r) { return r.goal_rate_agent_radius; }));
    group.env_steps = seed_stat(values_of(group, [](const RunSummary& r) { return r.env_steps; }));
    group.extra_env_steps =
        seed_stat(values_of(group, [](const RunSummary& r) { return r.extra_env_steps; }));
    const auto walls = values_of(group, [](const RunSummary& r) { return r.wall_time; });
    group.wall_time = seed_stat(walls);
    for (double w : walls) group.wall_time_total += w;
    for (const auto& run : group.runs) group.unfinished += run.finished ? 0 : 1;
    report.groups.push_back(std::move(group));
  }
  label_groups(report.groups);
  std::sort(report.groups.begin(), report.groups.end(),
            [](const ConfigGroup& a, const ConfigGroup& b) { return a.label < b.label; });
  return report;
}

// A run folder as report.md names it: relative to the report's folder.
std::string report_path(const std::string& run_dir, const std::string& dir) {
  return fs::relative(run_dir, fs::weakly_canonical(dir)).string();
}

void write_report_files(const Report& report, const std::string& dir, const ReportOrigin& origin) {
  const char* kFull = "%.10g";
  std::ostringstream csv;
  csv << "config,algo,seeds,unfinished,reward_mean,reward_std,violation_mean,violation_std,safe_"
         "rate_mean,"
         "safe_rate_std,goal_rate_mean,goal_rate_std,env_steps_mean,wall_time_mean_s,wall_time_"
         "total_s,"
         "goal_rate_agent_radius_mean,goal_rate_agent_radius_std,extra_env_steps_mean\n";
  for (const auto& g : report.groups) {
    csv << quoted_csv_field(g.label) << "," << quoted_csv_field(g.algo_id) << "," << g.runs.size() << ","
        << g.unfinished;
    for (const SeedStat* stat : {&g.reward, &g.violation, &g.safe_rate, &g.goal_rate}) {
      csv << "," << format_number(stat->mean, kFull) << "," << format_number(stat->std, kFull);
    }
    csv << "," << format_number(g.env_steps.mean, kFull) << ","
        << format_number(g.wall_time.mean, kFull) << "," << format_number(g.wall_time_total, kFull)
        << "," << format_number(g.goal_rate_agent_radius.mean, kFull) << ","
        << format_number(g.goal_rate_agent_radius.std, kFull) << ","
        << format_number(g.extra_env_steps.mean, kFull) << "\n";
  }
  core::write_file_atomic(dir + "/report.csv", csv.str());

  std::ostringstream md;
  double wall_total = 0;
  size_t runs = 0;
  for (const auto& g : report.groups) {
    wall_total += g.wall_time_total;
    runs += g.runs.size();
  }
  md << "# Report: " << dir << "\n\n"
     << "Made with `" << origin.command << "` on " << origin.made_at
     << "; machine: " << origin.machine << ". The " << runs
     << " runs' wall time in all: " << format_number(wall_total, "%.0f") << " s ("
     << format_number(wall_total / 3600.0, "%.1f") << " h), as each run's trainer measured it.\n\n"
     << "Final evaluation of each run (the last metrics row with eval/* figures), mean ± sample "
        "std "
        "(n − 1) over seeds; env steps and wall time are per run (mean); extra env steps are those "
        "of the rollouts an update collects beyond the training ones (DGPPO's deterministic "
        "rollout; n/a for runs from before they were logged).\n\n"
     << "| configuration | seeds | eval reward | eval violation | eval safe rate | eval goal rate "
        "| "
        "goal rate, agent radius | env steps | extra env steps | wall time (s) |\n"
     << "|---|---|---|---|---|---|---|---|---|---|\n";
  for (const auto& g : report.groups) {
    md << "| " << g.label << " | " << g.runs.size();
    if (g.unfinished > 0) md << " (" << g.unfinished << " unfinished)";
    md << " | " << mean_std(g.reward, "%.3f") << " | " << mean_std(g.violation, "%.3f") << " | "
       << mean_std(g.safe_rate, "%.3f") << " | " << mean_std(g.goal_rate, "%.3f") << " | "
       << mean_std(g.goal_rate_agent_radius, "%.3f") << " | "
       << format_number(g.env_steps.mean, "%.0f") << " | "
       << (std::isfinite(g.extra_env_steps.mean) ? format_number(g.extra_env_steps.mean, "%.0f")
                                                 : std::string("n/a"))
       << " | " << format_number(g.wall_time.mean, "%.1f") << " |\n";
  }
  md << verdict_markdown(judge_paper_claims(report));
  md << "\n## Runs\n";
  for (const auto& g : report.groups) {
    md << "\n**" << g.label << "**\n\n";
    for (const auto& run : g.runs) {
      md << "- seed " << run.seed << ": `" << report_path(run.run_dir, dir) << "` — reward "
         << format_number(run.reward, "%.3f") << ", violation " << format_number(run.violation, "%.3f")
         << ", safe rate " << format_number(run.safe_rate, "%.3f");
      if (std::isfinite(run.goal_rate)) md << ", goal rate " << format_number(run.goal_rate, "%.3f");
      md << " at iteration " << format_number(run.eval_iteration, "%.0f") << (run.finished ? "" : " (unfinished)")
         << "\n";
    }
  }
  if (!report.skipped.empty()) {
    md << "\nSkipped (no evaluation row yet):\n\n";
    for (const auto& run_dir : report.skipped) md << "- `" << report_path(run_dir, dir) << "`\n";
  }
  if (!report.duplicates.empty()) {
    md << "\nLeft out (another run of the configuration and seed counts, e.g. its archived copy):\n\n";
    for (const auto& d : report.duplicates) {
      md << "- `" << report_path(d.left_out, dir) << "` (seed " << d.seed << "; `"
         << report_path(d.counted, dir) << "` counts"
         << (d.different_result ? "; **its final figures differ**" : "") << ")\n";
    }
  }
  core::write_file_atomic(dir + "/report.md", md.str());

  Json groups = Json::array();
  for (const auto& g : report.groups) {
    Json runs = Json::array(), seeds = Json::array();
    for (const auto& run : g.runs) {
      runs.push_back(report_path(run.run_dir, dir));
      seeds.push_back(run.seed);
    }
    groups.push_back({{"label", g.label},
                      {"algo", g.algo_id},
                      {"runs", runs},
                      {"seeds", seeds},
                      {"reward", stat_json(g.reward, values_of(g, [](const RunSummary& r) { return r.reward; }))},
                      {"violation", stat_json(g.violation, values_of(g, [](const RunSummary& r) { return r.violation; }))},
                      {"safe_rate", stat_json(g.safe_rate,
                                              values_of(g, [](const RunSummary& r) { return r.safe_rate; }))},
                      {"goal_rate", stat_json(g.goal_rate,
                                              values_of(g, [](const RunSummary& r) { return r.goal_rate; }))},
                      {"goal_rate_agent_radius",
                       stat_json(g.goal_rate_agent_radius,
                                 values_of(g, [](const RunSummary& r) { return r.goal_rate_agent_radius; }))}});
  }
  core::write_file_atomic(dir + "/report.json", Json{{"groups", groups}}.dump(2) + "\n");
}

void link_report_plots(const std::string& dir) {
  const std::string file = dir + "/report.md";
  core::write_file_atomic(file, core::read_file(file) +
                                    "\n## Plots\n\n![learning curves](curves.png)\n\n"
                                    "![safe rate vs task cost](safety_vs_cost.png)\n");
}

std::string find_python(const std::string& python) {
  if (!python.empty()) return python;
  if (::access("/usr/bin/python3", X_OK) == 0) return "/usr/bin/python3";
  return "python3";
}

std::string csv_field(const std::string& text) { return quoted_csv_field(text); }

PlotOutcome draw_report_plots(const std::string& dir, const std::string& python) {
  return run_plot_script("tools/report_plots.py", dir + "/report.json", python);
}

PlotOutcome run_plot_script(const std::string& relative_script, const std::string& json_file,
                            const std::string& python) {
  const std::string script = core::data_path(relative_script);
  if (!fs::is_regular_file(script)) return {PlotOutcome::kSkipped, script + " not found"};
  const std::string interpreter = find_python(python);
  if (!runnable(interpreter)) return {PlotOutcome::kSkipped, "no python: cannot run " + interpreter + " (pass --python)"};
  const ChildExit exit = run_child(ChildSpec{{interpreter, script, json_file}, "", {}, {}});
  if (exit.exit_code == 0) return {PlotOutcome::kDrawn, ""};
  if (exit.exit_code == kExecFailed) {
    return {PlotOutcome::kSkipped, "no python: cannot run " + interpreter + " (pass --python)"};
  }
  if (exit.exit_code == kNoMatplotlib) {
    return {PlotOutcome::kSkipped,
            interpreter + " has no matplotlib (install python3-matplotlib or pass --python)"};
  }
  return {PlotOutcome::kFailed, script + " failed (" + describe_exit(exit) + ")"};
}

}  // namespace smarl::experiments
