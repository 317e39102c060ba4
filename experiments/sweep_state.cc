#include "experiments/sweep_state.h"

#include <filesystem>
#include <optional>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/file_lock.h"
#include "experiments/run_folder.h"

namespace smarl::experiments {

namespace fs = std::filesystem;
using core::Json;

namespace {

std::string state_file(const SweepPlan& plan) { return plan.sweep_dir + "/state.json"; }

Json read_state(const SweepPlan& plan) {
  const std::string file = state_file(plan);
  if (!fs::is_regular_file(file)) return {{"experiment", plan.name}, {"runs", Json::object()}};
  Json state = core::read_json_file(file);
  if (!state.contains("runs") || !state["runs"].is_object()) {
    throw core::Error(file + ": not a sweep state file (no \"runs\" object)");
  }
  if (state.contains("unmatched") && !state["unmatched"].is_array()) {
    throw core::Error(file + ": \"unmatched\" is not an array of run folders");
  }
  return state;
}

// One folder state.json records: under an expansion number, or under "unmatched" (index -1).
struct Recorded {
  int index = -1;
  std::string run_dir;  // sweep folder + the recorded relative path, normalised
  Json configuration;   // training_configuration of its resolved_config.json
  bool claimed = false;
};

// The training configuration `run_dir` was started with, resolved again with the plan's registries
// so that a run written before a key with a default existed is still the same configuration.
Json started_configuration(const SweepPlan& plan, const std::string& run_dir) {
  Json started = read_resolved_config(run_dir);
  if (plan.registries) {
    try {
      started = parse_experiment(started, *plan.registries).resolved();
    } catch (const core::Error&) {
      // A key this build no longer has: compared as written (and so a different configuration).
    }
  }
  return training_configuration(std::move(started));
}

std::vector<Recorded> recorded_folders(const SweepPlan& plan, const Json& state) {
  std::vector<Recorded> recorded;
  auto add = [&](int index, const Json& path) {
    Recorded entry;
    entry.index = index;
    entry.run_dir =
        (fs::path(plan.sweep_dir) / path.get<std::string>()).lexically_normal().string();
    // A deleted folder (or one without its config) is no run: its expansion starts afresh.
    if (!fs::is_regular_file(fs::path(entry.run_dir) / "resolved_config.json")) return;
    entry.configuration = started_configuration(plan, entry.run_dir);
    recorded.push_back(std::move(entry));
  };
  for (const auto& item : state["runs"].items()) {
    const std::string& key = item.key();
    if (key.empty() || key.size() > 9 || key.find_first_not_of("0123456789") != std::string::npos ||
        !item.value().is_string()) {
      throw core::Error(state_file(plan) + ": \"runs\" entry '" + key +
                        "' is not <expansion number>: <run folder>");
    }
    add(std::stoi(key), item.value());
  }
  if (state.contains("unmatched")) {
    for (const auto& path : state["unmatched"]) {
      if (!path.is_string())
        throw core::Error(state_file(plan) + ": \"unmatched\" holds a non-path");
      add(-1, path);
    }
  }
  return recorded;
}

SweepFolders match(const SweepPlan& plan, const Json& state) {
  std::vector<Recorded> recorded = recorded_folders(plan, state);
  const size_t total = plan.runs.size();
  std::vector<Json> wanted(total);
  for (size_t i = 0; i < total; ++i) wanted[i] = training_configuration(plan.runs[i].resolved);
  std::vector<Recorded*> owner(total, nullptr);
  auto claim = [&](size_t i, Recorded& entry) {
    entry.claimed = true;
    owner[i] = &entry;
  };
  for (auto& entry : recorded) {  // each expansion's own number first
    if (entry.index >= 0 && static_cast<size_t>(entry.index) < total &&
        entry.configuration == wanted[entry.index]) {
      claim(entry.index, entry);
    }
  }
  for (size_t i = 0; i < total; ++i) {  // then a folder recorded under another number
    for (auto& entry : recorded) {
      if (owner[i] || entry.claimed || entry.configuration != wanted[i]) continue;
      claim(i, entry);
    }
  }
  SweepFolders folders;
  folders.run_dirs.resize(total);
  for (size_t i = 0; i < total; ++i) {
    if (owner[i]) {
      folders.run_dirs[i] = owner[i]->run_dir;
      if (owner[i]->index != static_cast<int>(i)) ++folders.moved;
      continue;
    }
    for (const auto& entry : recorded) {
      if (entry.claimed || entry.index != static_cast<int>(i)) continue;
      const SweepRun& run = plan.runs[i];
      throw core::Error("sweep run #" + std::to_string(run.index) + " (" + run.label +
                        "): " + entry.run_dir +
                        " was started with a different configuration (did the experiment file or "
                        "--set change?); move " +
                        plan.sweep_dir + " away to start the sweep afresh");
    }
  }
  for (const auto& entry : recorded) {
    if (entry.claimed) continue;
    folders.unmatched.push_back(entry.run_dir);
    if (entry.index >= 0) ++folders.unnumbered;
  }
  return folders;
}

std::string relative_to_sweep(const SweepPlan& plan, const std::string& run_dir) {
  return fs::relative(run_dir, plan.sweep_dir).string();
}

void rewrite_state(const SweepPlan& plan, const SweepFolders& folders) {
  // The <index>.json copies of the old numbering go first (an index of no run, or beyond the grid).
  for (const auto& file : fs::directory_iterator(plan.sweep_dir)) {
    const std::string stem = file.path().stem().string();
    if (file.path().extension() == ".json" && !stem.empty() &&
        stem.find_first_not_of("0123456789") == std::string::npos) {
      fs::remove(file.path());
    }
  }
  Json state = {{"experiment", plan.name}, {"runs", Json::object()}};
  for (size_t i = 0; i < folders.run_dirs.size(); ++i) {
    if (folders.run_dirs[i].empty()) continue;
    state["runs"][std::to_string(i)] = relative_to_sweep(plan, folders.run_dirs[i]);
    core::write_file_atomic(plan.sweep_dir + "/" + std::to_string(i) + ".json",
                            read_resolved_config(folders.run_dirs[i]).dump(2) + "\n");
  }
  if (!folders.unmatched.empty()) {
    state["unmatched"] = Json::array();
    for (const auto& dir : folders.unmatched) {
      state["unmatched"].push_back(relative_to_sweep(plan, dir));
    }
  }
  core::write_file_atomic(state_file(plan), state.dump(2) + "\n");
}

}  // namespace

Json training_configuration(Json resolved) {
  if (resolved.contains("train") && resolved["train"].is_object()) {
    resolved["train"].erase("num_threads");
  }
  resolved.erase("description");
  return resolved;
}

SweepFolders match_sweep_folders(const SweepPlan& plan) { return match(plan, read_state(plan)); }

SweepFolders claim_sweep_folders(const SweepPlan& plan) {
  fs::create_directories(plan.sweep_dir);
  const auto guard =
      core::FileLock::lock(plan.sweep_dir + "/state.lock", core::LockMode::kExclusive);
  SweepFolders folders = match(plan, read_state(plan));
  if (folders.renumbered()) rewrite_state(plan, folders);
  return folders;
}

void record_sweep_run(const SweepPlan& plan, int index, const std::string& run_dir) {
  const auto guard =
      core::FileLock::lock(plan.sweep_dir + "/state.lock", core::LockMode::kExclusive);
  Json state = read_state(plan);
  state["runs"][std::to_string(index)] = relative_to_sweep(plan, run_dir);
  core::write_file_atomic(state_file(plan), state.dump(2) + "\n");
}

}  // namespace smarl::experiments
