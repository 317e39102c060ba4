#include "experiments/sweep_runner.h"

#include <signal.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <ostream>
#include <thread>

#include "core/atomic_file.h"
#include "core/distributed.h"
#include "core/errors.h"
#include "core/file_lock.h"
#include "core/stop_signals.h"
#include "core/thread_pool.h"
#include "core/timer.h"
#include "experiments/child_process.h"
#include "experiments/run_folder.h"
#include "experiments/sweep_state.h"

namespace smarl::experiments {

namespace fs = std::filesystem;
using core::Json;

namespace {

std::string format_value(const Json& value) {
  return value.is_string() ? value.get<std::string>() : value.dump();
}

// "key=value" for every swept key of expansion `index`, decoding the index like expand_sweep builds
// it (keys in the sweep object's order, the last varying fastest). An object value reads as its
// "id" followed by its other keys: "algo=informarl cost_weight=0.5".
std::string sweep_label(const Json& sweep, size_t index) {
  std::vector<std::pair<std::string, Json>> axes;
  for (const auto& item : sweep.items()) axes.emplace_back(item.key(), item.value());
  std::vector<std::string> parts(axes.size());
  for (size_t a = axes.size(); a-- > 0;) {
    const Json& values = axes[a].second;
    const Json& value = values[index % values.size()];
    index /= values.size();
    std::string part = axes[a].first + "=";
    if (value.is_object()) {
      std::string inner;
      if (value.contains("id")) inner = format_value(value["id"]);
      for (const auto& item : value.items()) {
        if (item.key() == "id") continue;
        inner += (inner.empty() ? "" : " ") + item.key() + "=" + format_value(item.value());
      }
      part += inner;
    } else {
      part += format_value(value);
    }
    parts[a] = part;
  }
  std::string label;
  for (const auto& part : parts) label += (label.empty() ? "" : " ") + part;
  return label;
}

// The line that says the grid changed since the folders were recorded ("" when it did not).
std::string renumbering_note(const SweepFolders& folders) {
  if (!folders.renumbered()) return "";
  std::vector<std::string> parts;
  if (folders.moved > 0) {
    parts.push_back(std::to_string(folders.moved) +
                    " run folder(s) found under another number, matched by configuration");
  }
  if (folders.restored > 0) {
    parts.push_back(std::to_string(folders.restored) +
                    " taken back from \"unmatched\" (their values are in the grid again)");
  }
  if (!folders.unmatched.empty()) {
    parts.push_back(std::to_string(folders.unmatched.size()) +
                    " belong to no run of the grid and are kept under \"unmatched\" in state.json");
  }
  std::string note = "the sweep's grid changed since its runs started: ";
  for (size_t i = 0; i < parts.size(); ++i) note += (i ? "; " : "") + parts[i];
  return note + "\n";
}

// "2 jobs x 1 thread": the runs' own thread counts (a file's num_threads, else the sweep's share
// of the cores), "1-2 threads" when the listed runs differ.
std::string budget_text(const SweepPlan& plan, const std::vector<int>& indices) {
  int low = 0, high = 0;
  for (const int index : indices) {
    const int threads = plan.runs[index].spec.train.num_threads;
    low = low == 0 ? threads : std::min(low, threads);
    high = std::max(high, threads);
  }
  if (indices.empty()) low = high = plan.threads_per_run;
  const std::string threads =
      low == high ? std::to_string(low) : std::to_string(low) + "-" + std::to_string(high);
  return std::to_string(plan.jobs) + (plan.jobs == 1 ? " job x " : " jobs x ") + threads +
         (high == 1 ? " thread" : " threads");
}

std::string fixed(double value, int digits) {
  if (!std::isfinite(value)) return "nan";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), "%.*f", digits, value);
  return buffer;
}

std::string final_figures(const std::string& run_dir) {
  try {
    const Json done = core::read_json_file(done_marker_path(run_dir));
    auto figure = [&](const char* key) {
      const auto it = done.find(key);
      return it != done.end() && it->is_number() ? fixed(it->get<double>(), 4) : std::string("nan");
    };
    return "reward " + figure("eval/reward") + ", violation " + figure("eval/violation") +
           ", safe rate " + figure("eval/safe_rate");
  } catch (const core::Error&) {
    return "no final figures";
  }
}

// Builds run `spec`'s algorithm (and one env, for its dimensions) as its training would, so that
// what only the algorithm checks (a batch size that does not split the envs, unequal RNN chunks)
// fails before the first run starts, naming the run. A configuration-only env or algorithm cannot
// train: an error, or validated only when `accept_configuration_only`.
// `context` names the run in the message: "sweep run algo=informarl train.seed=1".
void check_buildable(const ExperimentSpec& spec, const Registries& registries,
                     const std::string& context, bool accept_configuration_only) {
  const auto& algo_entry = registries.algos.get(spec.algo_id);
  const auto& env_entry = registries.envs.get(spec.env_id);
  if (!algo_entry.make || !env_entry.make) {
    if (accept_configuration_only) return;
    const bool algo_only = !algo_entry.make;
    throw core::ConfigError(algo_only ? "algo.id" : "env.id",
                            "'" + (algo_only ? spec.algo_id : spec.env_id) +
                                "' is configuration-only and cannot train (" + context + ")");
  }
  const auto env = env_entry.make(spec.env_config, envs::EnvBuildOptions{1, 1});
  try {
    algo_entry.make(spec.algo_config, algos::AlgoContext{env->spec(), spec.train.iterations,
                                                         static_cast<uint64_t>(spec.train.seed),
                                                         torch::kCPU, spec.train.num_envs});
  } catch (const core::ConfigError& e) {
    throw core::ConfigError(e.path(), e.message() + " (" + context + ")");
  }
}

}  // namespace

SweepPlan plan_sweep(const std::string& file, const SweepOptions& options,
                     const Registries& registries) {
  if (options.jobs < 1)
    throw core::ConfigError("--jobs", std::to_string(options.jobs) + " must be at least 1");
  SweepPlan plan;
  plan.registries = &registries;
  try {
    Json doc = core::read_json_with_extends(file);
    for (const auto& assignment : options.overrides) core::apply_override(doc, assignment);
    const ExperimentSpec first = parse_experiment(doc, registries);  // validates every expansion
    std::vector<Json> expansions = expand_sweep_axes(doc);
    // The command line wins over the sweep's values too: an object axis (e.g. "algo": [{...}])
    // replaces the whole object, so the overrides are applied again to every expansion. One on
    // an axis itself would make every run the same: an error.
    for (const auto& assignment : options.overrides) {
      const std::string path = assignment.substr(0, assignment.find('='));
      if (path == "sweep" || path.rfind("sweep.", 0) == 0) continue;
      if (first.sweep.contains(path)) {
        throw core::ConfigError(path, "--set " + assignment + " would override the sweep axis " +
                                          path + " in every run; change the sweep block instead");
      }
      for (auto& expansion : expansions) core::apply_override(expansion, assignment);
    }
    const int cores = options.cores > 0 ? options.cores : core::usable_cores();
    const int total = static_cast<int>(expansions.size());
    plan.name = first.name;
    plan.sweep_dir = (fs::path(first.train.runs_dir) / first.name / "sweep").string();
    for (const auto& axis : first.sweep.items()) plan.swept_keys.push_back(axis.key());
    plan.jobs = options.task ? 1 : std::min<int>(options.jobs, total);
    plan.threads_per_run = std::max(1, cores / plan.jobs);
    for (size_t i = 0; i < expansions.size(); ++i) {
      SweepRun run;
      run.index = static_cast<int>(i);
      run.spec = parse_experiment(expansions[i], registries);
      if (run.spec.train.num_threads == 0) run.spec.train.num_threads = plan.threads_per_run;
      run.resolved = run.spec.resolved();
      run.label = first.sweep.empty() ? run.spec.algo_id : sweep_label(first.sweep, i);
      check_buildable(run.spec, registries,
                      (first.sweep.empty() ? "run " : "sweep run ") + run.label,
                      options.accept_configuration_only);
      plan.runs.push_back(std::move(run));
    }
  } catch (const core::ConfigError& e) {
    throw e.in_file(file);
  }
  const int total = static_cast<int>(plan.runs.size());
  if (options.task && (*options.task < 0 || *options.task >= total)) {
    throw core::ConfigError(
        "--task",
        std::to_string(*options.task) + ": the sweep of " + file + " has " + std::to_string(total) +
            (total == 1 ? " run (#0)" : " runs (#0..#" + std::to_string(total - 1) + ")"));
  }
  return plan;
}

SweepResult run_sweep(const SweepPlan& plan, const SweepOptions& options, std::ostream& log) {
  SMARL_CHECK(!options.smarl_binary.empty(), "run_sweep needs the smarl binary");
  const std::optional<int> task = options.task;
  SMARL_CHECK(!task || (*task >= 0 && *task < static_cast<int>(plan.runs.size())),
              "sweep task " << *task << " is not in the plan");
  fs::create_directories(plan.sweep_dir);
  const auto sweep_lock = core::FileLock::try_lock(
      plan.sweep_dir + "/lock", task ? core::LockMode::kShared : core::LockMode::kExclusive);
  if (!sweep_lock) {
    throw core::Error(plan.sweep_dir +
                      (task ? ": a whole smarl sweep is running these runs (its lock is "
                              "held); tasks run only beside other tasks"
                            : ": another smarl sweep, or a task of one, is running "
                              "these runs (its lock is held)"));
  }
  std::optional<core::FileLock> task_lock;
  if (task) {
    const std::string path = plan.sweep_dir + "/" + std::to_string(*task) + ".lock";
    task_lock = core::FileLock::try_lock(path, core::LockMode::kExclusive);
    if (!task_lock) {
      throw core::Error("sweep run #" + std::to_string(*task) + " (" + plan.runs[*task].label +
                        "): another smarl sweep task is running it (" + path + " is held)");
    }
  }
  const SweepFolders folders = claim_sweep_folders(plan);

  std::vector<int> selected;
  for (const auto& run : plan.runs) {
    if (!task || run.index == *task) selected.push_back(run.index);
  }
  SweepResult result;
  result.total = static_cast<int>(selected.size());
  result.run_dirs.resize(plan.runs.size());
  std::vector<int> pending;
  for (const int index : selected) {
    result.run_dirs[index] = folders.run_dirs[index];
    if (!result.run_dirs[index].empty() && run_finished(result.run_dirs[index])) {
      ++result.skipped;
    } else {
      pending.push_back(index);
    }
  }
  const std::string of_what =
      task ? "run #" + std::to_string(*task) + " of " + std::to_string(plan.runs.size())
           : std::to_string(result.total) + " runs";
  log << "sweep " << plan.name << ": " << of_what << " (" << result.skipped << " finished, "
      << pending.size() << " to run), " << budget_text(plan, pending.empty() ? selected : pending)
      << "; sweep folder " << plan.sweep_dir << "\n";
  log << renumbering_note(folders);
  for (const int index : selected) {
    if (!result.run_dirs[index].empty() && run_finished(result.run_dirs[index])) {
      log << "skip   #" << index << " " << plan.runs[index].label << ": finished ("
          << result.run_dirs[index] << ")\n";
    }
  }
  log << std::flush;

  struct Active {
    int index;
    core::Stopwatch clock;
    core::FileLock run_lock;  // run_lock_path of its folder, held while it trains
  };
  std::map<pid_t, Active> active;
  auto progress = [&] {
    return "[" + std::to_string(result.skipped + result.completed) + "/" +
           std::to_string(result.total) + " done] ";
  };
  size_t next = 0;
  // A stop (SweepOptions::stop_signal) starts nothing more and forwards SIGTERM to the runs once.
  const auto stop_requested = [&] {
    if (result.stopped_by == 0 && options.stop_signal) {
      if (const int signal = options.stop_signal()) {
        result.stopped_by = signal;
        log << progress() << "stopping on " << core::stop_signal_name(signal) << ": "
            << active.size() << " running run(s) save a checkpoint and stop, "
            << pending.size() - next << " not started\n"
            << std::flush;
        for (const auto& entry : active) ::kill(entry.first, SIGTERM);
      }
    }
    return result.stopped_by != 0;
  };
  while ((next < pending.size() && !stop_requested()) || !active.empty()) {
    while (next < pending.size() && static_cast<int>(active.size()) < plan.jobs &&
           !stop_requested()) {
      const SweepRun& run = plan.runs[pending[next++]];
      std::string& run_dir = result.run_dirs[run.index];
      const bool resume = !run_dir.empty();
      if (!resume) run_dir = create_run_folder(run.spec);
      // The folder's own lock: a task of a differently numbered grid may drive it under another
      // number (sweep_state.h), so <index>.lock alone cannot keep two trainers out of one folder.
      std::optional<core::FileLock> run_lock =
          core::FileLock::try_lock(run_lock_path(run_dir), core::LockMode::kExclusive);
      if (!run_lock) {
        const std::string reason = "another smarl sweep task is training " + run_dir + " (" +
                                   run_lock_path(run_dir) + " is held)";
        if (task)
          throw core::Error("sweep run #" + std::to_string(run.index) + " (" + run.label +
                            "): " + reason);
        result.failed.push_back({run.index, run.label, run_dir, reason});
        log << progress() << "FAILED #" << run.index << " " << run.label << " (" << reason << ")\n"
            << std::flush;
        continue;
      }
      if (!resume) {
        core::write_file_atomic(run_dir + "/resolved_config.json", run.resolved.dump(2) + "\n");
        core::write_file_atomic(plan.sweep_dir + "/" + std::to_string(run.index) + ".json",
                                run.resolved.dump(2) + "\n");
        record_sweep_run(plan, run.index, run_dir);
      }
      ChildSpec child;
      child.argv = smarl_command(options.smarl_binary, options.plugins);
      for (const char* arg : {"train", "--no-progress", "--resume"}) child.argv.push_back(arg);
      child.argv.push_back(run_dir);
      child.log_file = run_dir + "/train.log";
      const std::string threads = std::to_string(run.spec.train.num_threads);
      // (The BLAS stays at smarl's one thread unless the user set OPENBLAS_NUM_THREADS:
      // core/blas_threads.h.)
      child.env = {{"OMP_NUM_THREADS", threads}};
      // Each run trains alone: a task of a Slurm job (or a sweep under torchrun) must not pass
      // its rank variables on, or the run would wait for a group that never forms.
      child.unset_env = core::launch_variables();
      const pid_t pid = start_child(child);
      active.emplace(pid, Active{run.index, core::Stopwatch(), std::move(*run_lock)});
      log << progress() << (resume ? "resume #" : "start  #") << run.index << " " << run.label
          << ": " << run_dir << " (log: " << child.log_file << ")\n"
          << std::flush;
    }
    if (active.empty()) continue;  // stopped before another run started
    std::optional<ChildExit> ended;
    while (!(ended = poll_child())) {
      stop_requested();
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    const ChildExit exit = *ended;
    const auto it = active.find(exit.pid);
    if (it == active.end()) continue;  // not one of ours
    const SweepRun& run = plan.runs[it->second.index];
    const std::string& run_dir = result.run_dirs[run.index];
    const double seconds = it->second.clock.seconds();
    active.erase(it);
    if (exit.exit_code == 0 && run_finished(run_dir)) {
      ++result.completed;
      log << progress() << "done   #" << run.index << " " << run.label << " in "
          << fixed(seconds, 1) << " s: " << final_figures(run_dir) << "\n";
    } else if (exit.exit_code == core::kStoppedExitCode) {
      ++result.stopped;
      log << progress() << "stopped #" << run.index << " " << run.label << " after "
          << fixed(seconds, 1) << " s with a checkpoint: " << last_log_line(run_dir + "/train.log")
          << "\n";
    } else {
      std::string reason = describe_exit(exit);
      if (exit.exit_code == 0) reason += " without writing done.json";
      const std::string line = last_log_line(run_dir + "/train.log");
      if (!line.empty()) reason += ": " + line;
      result.failed.push_back({run.index, run.label, run_dir, reason});
      log << progress() << "FAILED #" << run.index << " " << run.label << " (" << reason
          << "); log: " << run_dir << "/train.log\n";
    }
    log << std::flush;
  }
  const int finished = result.skipped + result.completed;
  log << "sweep " << plan.name << ": ";
  if (task) {
    log << "run #" << *task << " of " << plan.runs.size()
        << (finished == 1 ? " finished" : " failed");
  } else {
    log << finished << " of " << result.total << " runs finished";
  }
  if (!result.failed.empty()) {
    log << "; " << result.failed.size() << " failed:";
    for (const auto& failure : result.failed) {
      log << " #" << failure.index << " " << failure.label << " (" << failure.run_dir << ")"
          << (&failure == &result.failed.back() ? "" : ",");
    }
    log << "; rerun the sweep to resume them";
  }
  if (result.stopped_by != 0) {
    log << "; stopped by " << core::stop_signal_name(result.stopped_by) << " (" << result.stopped
        << " run(s) saved a checkpoint); rerun the sweep to resume";
  }
  log << "\n" << std::flush;
  return result;
}

void list_sweep(const SweepPlan& plan, std::ostream& out) {
  const SweepFolders folders = match_sweep_folders(plan);
  std::vector<std::string> lines;
  int finished = 0, unfinished = 0;
  for (const auto& run : plan.runs) {
    const std::string& run_dir = folders.run_dirs[run.index];
    std::string line = "#" + std::to_string(run.index) + " " + run.label + ": ";
    if (run_dir.empty()) {
      line += "not started";
    } else if (run_finished(run_dir)) {
      ++finished;
      line += "finished (" + run_dir + ")";
    } else {
      ++unfinished;
      line += "unfinished (" + run_dir + ")";
    }
    lines.push_back(line);
  }
  const int total = static_cast<int>(plan.runs.size());
  out << "sweep " << plan.name << ": " << total << (total == 1 ? " run (" : " runs (") << finished
      << " finished, " << unfinished << " unfinished, " << total - finished - unfinished
      << " not started); sweep folder " << plan.sweep_dir << "\n";
  out << renumbering_note(folders);
  for (const auto& line : lines) out << line << "\n";
  out << std::flush;
}

int parse_sweep_task(const std::string& text, const char* slurm_array_task_id) {
  std::string value = text;
  std::string source = text;
  if (text == "slurm") {
    if (slurm_array_task_id == nullptr) {
      throw core::ConfigError("--task",
                              "slurm: SLURM_ARRAY_TASK_ID is not set (run it as a task of "
                              "a Slurm job array: sbatch --array=0-<runs - 1> ...)");
    }
    value = slurm_array_task_id;
    source = "slurm: SLURM_ARRAY_TASK_ID '" + value + "'";
  }
  if (value.empty() || value.size() > 9 ||
      value.find_first_not_of("0123456789") != std::string::npos) {
    throw core::ConfigError("--task", source + " is not a run index (a number >= 0, or 'slurm')");
  }
  return std::stoi(value);
}

}  // namespace smarl::experiments
