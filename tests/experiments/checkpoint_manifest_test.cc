// The checkpoint manifest on hand-made folders: intact, and a manifest that lists paths outside its
// folder (found while writing the fuzz target's property for it,
// tests/data/fuzz/checkpoint_manifest/ regression_path_outside.json: such a path was read and
// checksummed, and a manifest naming
// "../<folder>/actor.pt" passed as intact) is damaged without reading them; sizes that are not
// unsigned integers (a fuzz finding: 6.7e46 bytes parsed as a float and converted to uint64_t,
// which is undefined) are a bad entry.
#include "experiments/checkpoint_manifest.h"

#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include <gtest/gtest.h>

#include "core/config.h"
#include "tests/testing/test_dir.h"

namespace smarl::experiments {
namespace {

namespace fs = std::filesystem;

TEST(CheckpointManifest, PathsOutsideTheFolderAreDamage) {
  const fs::path dir = testing::fresh_test_dir("smarl_manifest") / "checkpoint";
  fs::create_directories(dir / "sub");
  std::ofstream(dir / "actor.pt") << "actor weights";
  std::ofstream(dir / "sub" / "state.json") << "{}";
  write_checkpoint_manifest(dir.string());
  EXPECT_EQ(checkpoint_damage(dir.string()), std::nullopt);
  const auto manifest = core::read_json_file((dir / kCheckpointManifest).string());
  const core::Json actor = manifest["files"]["actor.pt"];
  for (const std::string& outside :
       std::vector<std::string>{"../checkpoint/actor.pt", (dir / "actor.pt").string(),
                                "sub/../../checkpoint/actor.pt"}) {
    core::Json edited = manifest;
    edited["files"][outside] = actor;  // the same bytes and checksum: only the path is wrong
    std::ofstream(dir / kCheckpointManifest) << edited.dump();
    EXPECT_EQ(checkpoint_damage(dir.string()),
              std::string("manifest.json: lists a path outside the folder"))
        << outside;
  }
}

TEST(CheckpointManifest, SizesThatAreNotUnsignedIntegersAreABadEntry) {
  const fs::path dir = testing::fresh_test_dir("smarl_manifest_sizes") / "checkpoint";
  fs::create_directories(dir);
  std::ofstream(dir / "actor.pt") << "actor weights";  // 13 bytes
  write_checkpoint_manifest(dir.string());
  const auto manifest = core::read_json_file((dir / kCheckpointManifest).string());
  ASSERT_EQ(manifest["files"]["actor.pt"]["bytes"].get<uint64_t>(), 13u);
  const std::vector<core::Json> sizes = {
      core::Json::parse("66666666666666666666666666666666666666666666699"), core::Json(-13),
      core::Json(13.0), core::Json("13"), core::Json(nullptr)};
  for (const core::Json& size : sizes) {
    core::Json edited = manifest;
    edited["files"]["actor.pt"]["bytes"] = size;
    std::ofstream(dir / kCheckpointManifest) << edited.dump();
    EXPECT_EQ(checkpoint_damage(dir.string()),
              std::string("manifest.json: a bad entry for actor.pt"))
        << size.dump();
  }
}

}  // namespace
}  // namespace smarl::experiments
