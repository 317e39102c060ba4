// What this build is and where its sources are. The values live in build_info.cc, which CMake
// generates from core/build_info.cc.in: a new commit or another clone folder recompiles that one
// file only, and ccache serves every other object of the clone (docs/building.md).
#pragma once

namespace smarl::core {
extern const char* const kVersion;
extern const char* const kGitCommit;
extern const char* const kSourceDir;  // the source tree this binary was built from
}  // namespace smarl::core
