#include "experiments/checkpoint_manifest.h"

#include <algorithm>
#include <cinttypes>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <vector>

#include "core/atomic_file.h"
#include "core/config.h"
#include "core/errors.h"
#include "core/fnv1a.h"

namespace smarl::experiments {

namespace fs = std::filesystem;

namespace {
// FNV-1a 64 over the file's bytes (core/fnv1a.h), streamed; nullopt if unreadable.
std::optional<std::string> file_checksum(const fs::path& file) {
  std::ifstream in(file, std::ios::binary);
  if (!in) return std::nullopt;
  uint64_t hash = core::kFnv1aOffset;
  std::vector<char> buffer(1 << 16);
  while (in) {
    in.read(buffer.data(), static_cast<std::streamsize>(buffer.size()));
    hash = core::fnv1a(std::string_view(buffer.data(), static_cast<size_t>(in.gcount())), hash);
  }
  if (in.bad()) return std::nullopt;
  char text[17];
  std::snprintf(text, sizeof(text), "%016" PRIx64, hash);
  return std::string(text);
}
}  // namespace

void write_checkpoint_manifest(const std::string& dir) {
  std::vector<std::string> names;
  for (const auto& entry : fs::recursive_directory_iterator(dir)) {
    if (!entry.is_regular_file()) continue;
    const std::string name = fs::relative(entry.path(), dir).generic_string();
    if (name != kCheckpointManifest) names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  core::Json files = core::Json::object();
  for (const auto& name : names) {
    const fs::path file = fs::path(dir) / name;
    const auto checksum = file_checksum(file);
    if (!checksum) throw core::IoError(file.string() + ": cannot read it for the manifest");
    files[name] = {{"bytes", fs::file_size(file)}, {"fnv1a64", *checksum}};
  }
  core::write_file_atomic((fs::path(dir) / kCheckpointManifest).string(),
                          core::Json{{"files", files}}.dump(1) + "\n");
}

std::optional<std::string> checkpoint_damage(const std::string& dir) {
  const fs::path manifest = fs::path(dir) / kCheckpointManifest;
  if (!fs::exists(manifest)) return std::nullopt;
  core::Json files;
  try {
    files = core::Json::parse(core::read_file(manifest.string())).at("files");
    if (!files.is_object()) return std::string(kCheckpointManifest) + ": no file list";
  } catch (const std::exception&) {
    return std::string(kCheckpointManifest) + " cannot be read";
  }
  for (const auto& [name, expected] : files.items()) {
    // Only files inside the folder are checked: a listed path that leaves it (absolute, or
    // through "..") is never read, and the manifest is damaged.
    const fs::path relative(name);
    bool escapes = relative.is_absolute() || relative.empty();
    for (const auto& part : relative) escapes = escapes || part == "..";
    if (escapes) return std::string(kCheckpointManifest) + ": lists a path outside the folder";
    const fs::path file = fs::path(dir) / relative;
    if (!fs::is_regular_file(file)) return name + ": missing";
    try {
      // A size must be a JSON unsigned integer: a number too large for one parses as a float,
      // whose conversion to uint64_t is undefined (found by the fuzz target:
      // tests/data/fuzz/checkpoint_manifest/regression_huge_size.json).
      const core::Json& size = expected.at("bytes");
      if (!size.is_number_unsigned()) {
        return std::string(kCheckpointManifest) + ": a bad entry for " + name;
      }
      const uint64_t bytes = fs::file_size(file), want = size.get<uint64_t>();
      if (bytes != want) {
        return name + ": " + std::to_string(bytes) + " bytes, the manifest says " +
               std::to_string(want);
      }
      const auto checksum = file_checksum(file);
      if (!checksum) return name + ": cannot be read";
      if (*checksum != expected.at("fnv1a64").get<std::string>()) {
        return name + ": its contents differ from the manifest's checksum";
      }
    } catch (const core::Json::exception&) {
      return std::string(kCheckpointManifest) + ": a bad entry for " + name;
    }
  }
  return std::nullopt;
}

}  // namespace smarl::experiments
