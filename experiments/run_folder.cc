#include "experiments/run_folder.h"

#include <algorithm>
#include <ctime>
#include <filesystem>

#include "core/errors.h"
#include "experiments/checkpoint_manifest.h"

namespace smarl::experiments {

namespace fs = std::filesystem;

std::string create_run_folder(const ExperimentSpec& spec) {
  char stamp[32];
  const std::time_t now = std::time(nullptr);
  std::strftime(stamp, sizeof(stamp), "%Y%m%d-%H%M%S", std::localtime(&now));
  const fs::path parent = fs::path(spec.train.runs_dir) / spec.name / spec.algo_id;
  fs::create_directories(parent);
  const std::string base = "seed" + std::to_string(spec.train.seed) + "_" + stamp;
  for (int suffix = 0;; ++suffix) {
    const fs::path candidate = parent / (suffix == 0 ? base : base + "_" + std::to_string(suffix));
    if (fs::create_directory(candidate)) return candidate.string();
  }
}

std::string checkpoint_dir(const std::string& run_dir, int64_t iteration) {
  return (fs::path(run_dir) / "checkpoints" / std::to_string(iteration)).string();
}

std::vector<int64_t> checkpoints_newest_first(const std::string& run_dir) {
  const fs::path root = fs::path(run_dir) / "checkpoints";
  std::vector<int64_t> out;
  if (!fs::is_directory(root)) return out;
  for (const auto& entry : fs::directory_iterator(root)) {
    const std::string name = entry.path().filename().string();
    if (!entry.is_directory() || name.empty() ||
        name.find_first_not_of("0123456789") != std::string::npos) {
      continue;  // temporaries of an interrupted write start with '.'
    }
    out.push_back(std::stoll(name));
  }
  std::sort(out.rbegin(), out.rend());
  return out;
}

std::optional<int64_t> latest_checkpoint(const std::string& run_dir) {
  const auto all = checkpoints_newest_first(run_dir);
  if (all.empty()) return std::nullopt;
  return all.front();
}

std::string intact_checkpoint_dir(const std::string& run_dir, int64_t iteration) {
  const std::string dir = checkpoint_dir(run_dir, iteration);
  if (!fs::is_directory(dir)) {
    const auto last = latest_checkpoint(run_dir);
    if (!last) throw core::CheckpointError(run_dir + ": the run has no checkpoint");
    throw core::CheckpointError(run_dir + ": no checkpoint " + std::to_string(iteration) +
                                " (latest: " + std::to_string(*last) + ")");
  }
  if (const auto damage = checkpoint_damage(dir)) {
    throw core::CheckpointError(run_dir + ": checkpoint " + std::to_string(iteration) +
                                " is damaged (" + *damage + ")");
  }
  return dir;
}

std::string done_marker_path(const std::string& run_dir) {
  return (fs::path(run_dir) / "done.json").string();
}

bool run_finished(const std::string& run_dir) {
  return fs::is_regular_file(done_marker_path(run_dir));
}

core::Json read_resolved_config(const std::string& run_dir) {
  const fs::path file = fs::path(run_dir) / "resolved_config.json";
  if (!fs::is_regular_file(file)) {
    throw core::CheckpointError(run_dir + ": not a run folder (no resolved_config.json)");
  }
  return core::read_json_file(file.string());
}

}  // namespace smarl::experiments
