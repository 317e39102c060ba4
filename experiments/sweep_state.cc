#include "experiments/sweep_state.h"

#include <filesystem>
#include <set>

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
  for (const auto& item : state["runs"].items()) {
    const std::string& key = item.key();
    if (key.empty() || key.size() > 9 || key.find_first_not_of("0123456789") != std::string::npos ||
        !item.value().is_string()) {
      throw core::Error(file + ": \"runs\" entry '" + key +
                        "' is not \"<expansion number>\": \"<run folder>\"");
    }
  }
  if (state.contains("unmatched")) {
    if (!state["unmatched"].is_array()) {
      throw core::Error(file + ": \"unmatched\" is not an array of run folders");
    }
    for (const auto& path : state["unmatched"]) {
      if (!path.is_string()) throw core::Error(file + ": \"unmatched\" holds a non-path");
    }
  }
  return state;
}

std::string absolute_run_dir(const SweepPlan& plan, const Json& recorded_path) {
  return (fs::path(plan.sweep_dir) / recorded_path.get<std::string>()).lexically_normal().string();
}

std::string relative_to_sweep(const SweepPlan& plan, const std::string& run_dir) {
  return fs::relative(run_dir, plan.sweep_dir).string();
}

// What a run trains with: its resolved config without train.num_threads (the sweep's budget) and
// the description (prose: a corrected description does not make finished runs stale).
Json training_configuration(Json resolved) {
  if (resolved.contains("train") && resolved["train"].is_object()) {
    resolved["train"].erase("num_threads");
  }
  resolved.erase("description");
  return resolved;
}

// One folder state.json records: under an expansion number, or under "unmatched" (index -1).
struct Recorded {
  int index = -1;
  std::string run_dir;  // normalised
  Json configuration;   // training_configuration of its resolved_config.json
  bool finished = false;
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
  std::set<std::string> seen;
  auto add = [&](int index, const Json& path) {
    Recorded entry;
    entry.index = index;
    entry.run_dir = absolute_run_dir(plan, path);
    // A deleted folder (or one without its config) is no run: its expansion starts afresh. A
    // folder recorded twice counts once, under its first entry.
    if (!fs::is_regular_file(fs::path(entry.run_dir) / "resolved_config.json")) return;
    if (!seen.insert(entry.run_dir).second) return;
    entry.configuration = started_configuration(plan, entry.run_dir);
    entry.finished = run_finished(entry.run_dir);
    recorded.push_back(std::move(entry));
  };
  for (const auto& item : state["runs"].items()) add(std::stoi(item.key()), item.value());
  if (state.contains("unmatched")) {
    for (const auto& path : state["unmatched"]) add(-1, path);
  }
  return recorded;
}

// `configuration` without the swept keys: what every expansion of the grid shares.
Json outside_sweep(Json configuration, const std::vector<std::string>& swept_keys) {
  for (const auto& key : swept_keys) {
    Json* node = &configuration;
    size_t start = 0;
    for (size_t dot; node != nullptr && (dot = key.find('.', start)) != std::string::npos;
         start = dot + 1) {
      const auto it = node->find(key.substr(start, dot - start));
      node = it != node->end() && it->is_object() ? &*it : nullptr;
    }
    if (node != nullptr) node->erase(key.substr(start));
  }
  return configuration;
}

// Where `a` first differs from `b`, as a JSON pointer ("/train/eval_episodes").
std::string first_difference(const Json& a, const Json& b) {
  const Json patch = Json::diff(b, a);
  return patch.empty() ? std::string("?") : patch[0].value("path", std::string("?"));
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
  for (const bool finished_only : {true, false}) {  // then a folder recorded elsewhere
    for (size_t i = 0; i < total; ++i) {
      for (auto& entry : recorded) {
        if (owner[i] || entry.claimed || (finished_only && !entry.finished) ||
            entry.configuration != wanted[i]) {
          continue;
        }
        claim(i, entry);
      }
    }
  }
  SweepFolders folders;
  folders.run_dirs.resize(total);
  for (size_t i = 0; i < total; ++i) {
    if (!owner[i]) continue;
    folders.run_dirs[i] = owner[i]->run_dir;
    if (owner[i]->index < 0) {
      ++folders.restored;
    } else if (owner[i]->index != static_cast<int>(i)) {
      ++folders.moved;
    }
  }
  const Json shared = total > 0 ? outside_sweep(wanted[0], plan.swept_keys) : Json();
  for (const auto& entry : recorded) {
    if (entry.claimed) continue;
    const Json own = outside_sweep(entry.configuration, plan.swept_keys);
    if (own != shared) {
      throw core::Error(
          entry.run_dir + " was started with a different configuration than the sweep's runs (at " +
          first_difference(own, shared) +
          ", which the sweep does not vary): did the experiment file or --set "
          "change? Remove its entry from " +
          state_file(plan) + " or move " + plan.sweep_dir + " away to start the sweep afresh");
    }
    folders.unmatched.push_back(entry.run_dir);
    if (entry.index >= 0) ++folders.newly_unmatched;
  }
  return folders;
}

void write_state(const SweepPlan& plan, const Json& state) {
  core::write_file_atomic(state_file(plan), state.dump(2) + "\n");
}

void rewrite_state(const SweepPlan& plan, const SweepFolders& folders) {
  // The <index>.json copies of the old numbering go first (an index of no run, or beyond the grid);
  // state.json is replaced last, so a crash in between leaves the old numbering, redone next time.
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
  write_state(plan, state);
}

}  // namespace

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
  const std::string key = std::to_string(index);
  const std::string path = relative_to_sweep(plan, run_dir);
  const auto it = state["runs"].find(key);
  if (it != state["runs"].end() &&
      absolute_run_dir(plan, *it) != fs::path(run_dir).lexically_normal().string()) {
    if (!state.contains("unmatched")) state["unmatched"] = Json::array();
    state["unmatched"].push_back(*it);
  }
  state["runs"][key] = path;
  write_state(plan, state);
}

std::string run_lock_path(const std::string& run_dir) { return run_dir + "/sweep.lock"; }

}  // namespace smarl::experiments
