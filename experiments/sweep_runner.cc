#include "experiments/sweep_runner.h"

#include <fcntl.h>
#include <sys/file.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <ostream>
#include <thread>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/timer.h"
#include "experiments/child_process.h"
#include "experiments/run_folder.h"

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

Json without_threads(Json doc) {
  if (doc.contains("train") && doc["train"].is_object()) doc["train"].erase("num_threads");
  return doc;
}

// The last non-empty line of a log file ("" when there is none).
std::string last_line(const std::string& file) {
  std::ifstream in(file);
  std::string line, last;
  while (std::getline(in, line)) {
    if (line.find_first_not_of(" \t\r") != std::string::npos) last = line;
  }
  return last;
}

// Holds an exclusive flock on <dir>/lock for its lifetime.
class SweepLock {
 public:
  explicit SweepLock(const std::string& dir) {
    const std::string path = dir + "/lock";
    fd_ = ::open(path.c_str(), O_RDWR | O_CREAT | O_CLOEXEC, 0644);
    if (fd_ < 0) throw core::IoError(path + ": cannot open: " + std::strerror(errno));
    if (::flock(fd_, LOCK_EX | LOCK_NB) != 0) {
      ::close(fd_);
      throw core::Error(dir + ": another smarl sweep is running these runs (its lock is held)");
    }
  }
  ~SweepLock() { ::close(fd_); }
  SweepLock(const SweepLock&) = delete;
  SweepLock& operator=(const SweepLock&) = delete;

 private:
  int fd_ = -1;
};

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
    return "reward " + figure("eval/reward") + ", cost " + figure("eval/cost") + ", safe rate " +
           figure("eval/safe_rate");
  } catch (const core::Error&) {
    return "no final figures";
  }
}

// Builds run `spec`'s algorithm (and one env, for its dimensions) as its training would, so that
// what only the algorithm checks (a batch size that does not split the envs, unequal RNN chunks,
// an algorithm that cannot train) fails before the first run starts, naming the run.
void check_buildable(const ExperimentSpec& spec, const Registries& registries,
                     const std::string& label) {
  const auto& algo_entry = registries.algos.get(spec.algo_id);
  if (!algo_entry.make) {
    throw core::ConfigError(
        "algo.id",
        "'" + spec.algo_id + "' is configuration-only and cannot train (sweep run " + label + ")");
  }
  const auto env =
      registries.envs.get(spec.env_id).make(spec.env_config, envs::EnvBuildOptions{1, 1});
  try {
    algo_entry.make(spec.algo_config, algos::AlgoContext{env->spec(), spec.train.iterations,
                                                         static_cast<uint64_t>(spec.train.seed),
                                                         torch::kCPU, spec.train.num_envs});
  } catch (const core::ConfigError& e) {
    throw core::ConfigError(e.path(), e.message() + " (sweep run " + label + ")");
  }
}

}  // namespace

SweepPlan plan_sweep(const std::string& file, const SweepOptions& options,
                     const Registries& registries) {
  if (options.jobs < 1)
    throw core::ConfigError("--jobs", std::to_string(options.jobs) + " must be at least 1");
  SweepPlan plan;
  try {
    Json doc = core::read_json_with_extends(file);
    for (const auto& assignment : options.overrides) core::apply_override(doc, assignment);
    const ExperimentSpec first = parse_experiment(doc, registries);  // validates every expansion
    std::vector<Json> expansions = expand_sweep(doc);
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
    const int cores = options.cores > 0
                          ? options.cores
                          : static_cast<int>(std::max(1u, std::thread::hardware_concurrency()));
    plan.name = first.name;
    plan.sweep_dir = (fs::path(first.train.runs_dir) / first.name / "sweep").string();
    plan.jobs = std::min<int>(options.jobs, static_cast<int>(expansions.size()));
    plan.threads_per_run = std::max(1, cores / plan.jobs);
    for (size_t i = 0; i < expansions.size(); ++i) {
      SweepRun run;
      run.index = static_cast<int>(i);
      run.spec = parse_experiment(expansions[i], registries);
      if (run.spec.train.num_threads == 0) run.spec.train.num_threads = plan.threads_per_run;
      run.resolved = run.spec.resolved();
      run.label = first.sweep.empty() ? run.spec.algo_id : sweep_label(first.sweep, i);
      check_buildable(run.spec, registries, run.label);
      plan.runs.push_back(std::move(run));
    }
  } catch (const core::ConfigError& e) {
    throw e.in_file(file);
  }
  return plan;
}

SweepResult run_sweep(const SweepPlan& plan, const SweepOptions& options, std::ostream& log) {
  SMARL_CHECK(!options.smarl_binary.empty(), "run_sweep needs the smarl binary");
  fs::create_directories(plan.sweep_dir);
  const SweepLock lock(plan.sweep_dir);
  const std::string state_file = plan.sweep_dir + "/state.json";
  Json state = {{"experiment", plan.name}, {"runs", Json::object()}};
  if (fs::is_regular_file(state_file)) {
    state = core::read_json_file(state_file);
    if (!state.contains("runs") || !state["runs"].is_object()) {
      throw core::Error(state_file + ": not a sweep state file (no \"runs\" object)");
    }
  }
  auto save_state = [&] { core::write_file_atomic(state_file, state.dump(2) + "\n"); };

  SweepResult result;
  result.total = static_cast<int>(plan.runs.size());
  result.run_dirs.resize(plan.runs.size());
  std::vector<int> pending;
  for (const auto& run : plan.runs) {
    const std::string key = std::to_string(run.index);
    if (const auto it = state["runs"].find(key); it != state["runs"].end()) {
      const std::string run_dir =
          (fs::path(plan.sweep_dir) / it->get<std::string>()).lexically_normal().string();
      if (fs::is_regular_file(fs::path(run_dir) / "resolved_config.json")) {
        if (without_threads(read_resolved_config(run_dir)) != without_threads(run.resolved)) {
          throw core::Error(
              "sweep run #" + key + " (" + run.label + "): " + run_dir +
              " was started with a different configuration (did the experiment file or "
              "--set change?); move " +
              plan.sweep_dir + " away to start the sweep afresh");
        }
        result.run_dirs[run.index] = run_dir;
      }
    }
    if (!result.run_dirs[run.index].empty() && run_finished(result.run_dirs[run.index])) {
      ++result.skipped;
    } else {
      pending.push_back(run.index);
    }
  }
  log << "sweep " << plan.name << ": " << result.total << " runs (" << result.skipped
      << " finished, " << pending.size() << " to run), " << plan.jobs
      << (plan.jobs == 1 ? " job" : " jobs") << " x " << plan.threads_per_run
      << (plan.threads_per_run == 1 ? " thread" : " threads") << "; sweep folder " << plan.sweep_dir
      << "\n";
  for (const auto& run : plan.runs) {
    if (!result.run_dirs[run.index].empty() && run_finished(result.run_dirs[run.index])) {
      log << "skip   #" << run.index << " " << run.label << ": finished ("
          << result.run_dirs[run.index] << ")\n";
    }
  }
  log << std::flush;

  struct Active {
    int index;
    core::Stopwatch clock;
  };
  std::map<pid_t, Active> active;
  auto progress = [&] {
    return "[" + std::to_string(result.skipped + result.completed) + "/" +
           std::to_string(result.total) + " done] ";
  };
  size_t next = 0;
  while (next < pending.size() || !active.empty()) {
    while (next < pending.size() && static_cast<int>(active.size()) < plan.jobs) {
      const SweepRun& run = plan.runs[pending[next++]];
      std::string& run_dir = result.run_dirs[run.index];
      const bool resume = !run_dir.empty();
      if (!resume) {
        run_dir = create_run_folder(run.spec);
        core::write_file_atomic(run_dir + "/resolved_config.json", run.resolved.dump(2) + "\n");
        core::write_file_atomic(plan.sweep_dir + "/" + std::to_string(run.index) + ".json",
                                run.resolved.dump(2) + "\n");
        state["runs"][std::to_string(run.index)] = fs::relative(run_dir, plan.sweep_dir).string();
        save_state();
      }
      ChildSpec child;
      child.argv = {options.smarl_binary};
      for (const auto& plugin : options.plugins) {
        child.argv.push_back("--plugin");
        child.argv.push_back(plugin);
      }
      for (const char* arg : {"train", "--no-progress", "--resume"}) child.argv.push_back(arg);
      child.argv.push_back(run_dir);
      child.log_file = run_dir + "/train.log";
      const std::string threads = std::to_string(run.spec.train.num_threads);
      child.env = {{"OMP_NUM_THREADS", threads}, {"OPENBLAS_NUM_THREADS", threads}};
      const pid_t pid = start_child(child);
      active.emplace(pid, Active{run.index, core::Stopwatch()});
      log << progress() << (resume ? "resume #" : "start  #") << run.index << " " << run.label
          << ": " << run_dir << " (log: " << child.log_file << ")\n"
          << std::flush;
    }
    const ChildExit exit = wait_child(-1);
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
    } else {
      std::string reason = describe_exit(exit);
      if (exit.exit_code == 0) reason += " without writing done.json";
      const std::string line = last_line(run_dir + "/train.log");
      if (!line.empty()) reason += ": " + line;
      result.failed.push_back({run.index, run.label, run_dir, reason});
      log << progress() << "FAILED #" << run.index << " " << run.label << " (" << reason
          << "); log: " << run_dir << "/train.log\n";
    }
    log << std::flush;
  }
  const int finished = result.skipped + result.completed;
  log << "sweep " << plan.name << ": " << finished << " of " << result.total << " runs finished";
  if (!result.failed.empty()) {
    log << "; " << result.failed.size() << " failed:";
    for (const auto& failure : result.failed) {
      log << " #" << failure.index << " " << failure.label << " (" << failure.run_dir << ")"
          << (&failure == &result.failed.back() ? "" : ",");
    }
    log << "; rerun the sweep to resume them";
  }
  log << "\n" << std::flush;
  return result;
}

}  // namespace smarl::experiments
