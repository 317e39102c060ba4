// libFuzzer target: the experiment reader. Input: a --set assignment on the first line, the
// experiment file after it. The file is read with its "extends" chain (a fixed base.json sits
// beside it; "top.json" is the file itself, a cycle), the assignment applied, the sweep expanded,
// and every run's sections parsed into smarl's config structs (the train section, a LiDAR env, the
// DGPPO algo: the typed checks parse_experiment runs through the registries). Every way to fail
// must be a core::Error (a one-line message); anything else escaping is a finding.
#include <cstddef>
#include <cstdint>
#include <string>

#include "algos/dgppo/dgppo_config.h"
#include "core/config.h"
#include "core/errors.h"
#include "envs/lidar/lidar_config.h"
#include "experiments/sweep_expansion.h"
#include "experiments/train_config.h"
#include "tests/fuzz/fuzz_input_dir.h"

using smarl::core::Json;

namespace {

Json section(const Json& run, const char* key) {
  Json out = run.contains(key) ? run[key] : Json::object();
  if (out.is_object()) out.erase("id");
  return out;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace fuzz = smarl::fuzz;
  static const bool base_written = [] {
    const std::string base =
        R"({"recipe": {"use_rnn": false, "epoch_ppo": 4}, "train": {"iterations": 5},
            "env": {"id": "LidarSpread", "num_agents": 3}, "algo": {"id": "dgppo"}})";
    fuzz::write_bytes(fuzz::scratch_dir() / "base.json", base.data(), base.size());
    return true;
  }();
  (void)base_written;
  const std::string input(reinterpret_cast<const char*>(data), size);
  const size_t newline = input.find('\n');
  const std::string assignment = input.substr(0, newline);
  const std::string file_text = newline == std::string::npos ? "" : input.substr(newline + 1);
  const auto file = fuzz::scratch_dir() / "top.json";
  fuzz::write_bytes(file, file_text.data(), file_text.size());
  try {
    Json doc = smarl::core::read_json_with_extends(file.string());
    if (!assignment.empty()) smarl::core::apply_override(doc, assignment);
    for (const Json& run : smarl::experiments::expand_sweep(doc)) {
      if (!run.is_object()) continue;
      smarl::core::parse_config<smarl::experiments::TrainConfig>(section(run, "train"), "train");
      smarl::core::parse_config<smarl::envs::lidar::LidarConfig>(section(run, "env"), "env");
      smarl::core::parse_config<smarl::algos::DgppoConfig>(section(run, "algo"), "algo");
    }
  } catch (const smarl::core::Error&) {
    // A clean refusal.
  }
  return 0;
}
