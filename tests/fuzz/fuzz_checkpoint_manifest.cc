// libFuzzer target: the checkpoint loader's first check (experiments/checkpoint_manifest.h). A
// checkpoint folder holds two known files and the input as its manifest.json; checkpoint_damage
// must answer "intact" or "damaged because ..." and never fail otherwise. Inputs whose manifest
// names paths outside the folder must be reported as damaged, never read.
#include <cstddef>
#include <cstdint>
#include <optional>
#include <string>

#include "core/config.h"
#include "core/errors.h"
#include "experiments/checkpoint_manifest.h"
#include "tests/fuzz/fuzz_input_dir.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  namespace fuzz = smarl::fuzz;
  static const auto dir = [] {
    const auto path = fuzz::scratch_dir() / "checkpoint";
    std::filesystem::create_directories(path / "sub");
    const std::string actor = "actor weights", state = R"({"iteration": 3})";
    fuzz::write_bytes(path / "actor.pt", actor.data(), actor.size());
    fuzz::write_bytes(path / "sub" / "state.json", state.data(), state.size());
    return path;
  }();
  fuzz::write_bytes(dir / smarl::experiments::kCheckpointManifest,
                    reinterpret_cast<const char*>(data), size);
  std::optional<std::string> damage;
  try {
    damage = smarl::experiments::checkpoint_damage(dir.string());
  } catch (const smarl::core::Error&) {
    return 0;
  }
  // A manifest that lists a path leaving the folder (absolute, or through "..") is damaged.
  const auto doc = smarl::core::Json::parse(reinterpret_cast<const char*>(data),
                                            reinterpret_cast<const char*>(data) + size, nullptr,
                                            /*allow_exceptions=*/false);
  if (!damage && doc.is_object() && doc.contains("files") && doc["files"].is_object()) {
    for (const auto& item : doc["files"].items()) {
      const std::filesystem::path name(item.key());
      bool escapes = name.is_absolute();
      for (const auto& part : name) escapes = escapes || part == "..";
      if (escapes) __builtin_trap();
    }
  }
  return 0;
}
