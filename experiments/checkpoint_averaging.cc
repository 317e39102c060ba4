#include "experiments/checkpoint_averaging.h"

#include <filesystem>

#include "core/atomic_file.h"
#include "core/errors.h"
#include "experiments/checkpoint_manifest.h"
#include "experiments/checkpoint_selection.h"
#include "experiments/module_archive_average.h"
#include "experiments/report.h"
#include "experiments/run_folder.h"
#include "experiments/trainer.h"

namespace smarl::experiments {

namespace fs = std::filesystem;
using core::Json;

namespace {

constexpr const char* kAveragedFile = "averaged.json";
constexpr const char* kActorFile = "actor.pt";  // the only network averaged

std::string join(const std::vector<int64_t>& values) {
  std::string text;
  for (size_t i = 0; i < values.size(); ++i) {
    text += (i ? ", " : "") + std::to_string(values[i]);
  }
  return text;
}

}  // namespace

std::string averaged_dir(const std::string& run_dir) { return run_dir + "/averaged"; }

void write_averaged_checkpoint(const std::string& run_dir, const std::vector<int64_t>& checkpoints,
                               double from) {
  if (checkpoints.empty()) throw core::Error(run_dir + ": no checkpoint to average");
  std::vector<std::string> actors;
  for (int64_t k : checkpoints) {
    actors.push_back(intact_checkpoint_dir(run_dir, k) + "/" + kActorFile);  // throws if damaged
  }
  const std::string latest = checkpoint_dir(run_dir, checkpoints.back());
  core::write_dir_atomic(averaged_dir(run_dir), [&](const std::string& tmp) {
    for (const auto& entry : fs::directory_iterator(latest)) {
      const std::string name = entry.path().filename().string();
      if (name == kActorFile || name == kCheckpointManifest) continue;
      fs::copy(entry.path(), fs::path(tmp) / name, fs::copy_options::recursive);
    }
    average_module_archives(actors, tmp + "/" + kActorFile);
    const Json doc = {{"from", from},
                      {"checkpoints", checkpoints},
                      {"latest", checkpoints.back()},
                      {"averaged", kActorFile},
                      {"others", "the latest checkpoint's"}};
    core::write_file_atomic(tmp + "/" + kAveragedFile, doc.dump(2) + "\n");
    write_checkpoint_manifest(tmp);  // last, as the trainer's checkpoints
  });
}

Averaging average_checkpoints(const std::string& dir, const AveragingOptions& options,
                              const Registries& registries,
                              const std::function<void(const std::string&)>& progress) {
  if (!(options.from >= 0 && options.from <= 1)) {
    throw core::ConfigError("--from", "give a share of training from 0 to 1");
  }
  const Report report = build_report(dir, {}, &registries);
  Averaging averaging;
  for (const auto& group : report.groups) {
    for (const auto& run : group.runs) {
      const auto latest = latest_checkpoint(run.run_dir);
      if (!run.finished || !latest) {
        averaging.skipped.push_back(run.run_dir);
        continue;
      }
      const ExperimentSpec spec = load_run_spec(run.run_dir, registries);
      RunAverage entry;
      entry.run_dir = run.run_dir;
      entry.label = group.label;
      entry.seed = run.seed;
      entry.checkpoints =
          scheduled_candidates(run.run_dir, *latest, spec.train.save_every, options.from);
      averaging.runs.push_back(std::move(entry));
    }
  }
  if (averaging.runs.empty()) {
    throw core::Error(dir +
                      ": no finished run with checkpoints to average (archived runs have none)");
  }
  for (size_t i = 0; i < averaging.runs.size(); ++i) {
    const RunAverage& run = averaging.runs[i];
    progress("average " + std::to_string(i + 1) + "/" + std::to_string(averaging.runs.size()) +
             ": " + run.label + " seed " + std::to_string(run.seed) + ", checkpoints " +
             join(run.checkpoints));
    write_averaged_checkpoint(run.run_dir, run.checkpoints, options.from);
  }
  return averaging;
}

std::optional<std::vector<int64_t>> averaged_checkpoints(const std::string& run_dir) {
  const std::string dir = averaged_dir(run_dir);
  const std::string file = dir + "/" + kAveragedFile;
  if (!fs::is_directory(dir)) return std::nullopt;
  if (const auto damage = checkpoint_damage(dir)) {
    throw core::Error(dir + ": damaged (" + *damage + "); run `smarl average` again");
  }
  std::vector<int64_t> checkpoints;
  int64_t made_at = -1;
  try {
    const Json doc = Json::parse(core::read_file(file));
    checkpoints = doc.at("checkpoints").get<std::vector<int64_t>>();
    made_at = doc.at("latest").get<int64_t>();
  } catch (const std::exception& e) {
    throw core::Error(file + ": cannot be read (" + e.what() + "); run `smarl average` again");
  }
  const auto latest = latest_checkpoint(run_dir);
  if (checkpoints.empty() || !latest || made_at != *latest || checkpoints.back() != *latest) {
    throw core::Error(file + ": averages the checkpoints up to " + std::to_string(made_at) +
                      ", the run's latest is " +
                      (latest ? std::to_string(*latest) : std::string("none")) +
                      "; run `smarl average` again");
  }
  return checkpoints;
}

}  // namespace smarl::experiments
