// Crash-safe writes: content goes to a temporary sibling first and is renamed into place, so a
// reader (or a resumed run) sees either the old or the new version, never a torn one.
#pragma once

#include <functional>
#include <string>

namespace smarl::core {

// Writes `content` to `path` atomically (temp file, fsync, rename). Creates parent folders.
void write_file_atomic(const std::string& path, const std::string& content);

// Builds a folder atomically: `fill(tmp_dir)` writes into an empty temporary sibling folder, which
// then replaces `path` (an existing `path` is removed only after the new one is complete).
void write_dir_atomic(const std::string& path, const std::function<void(const std::string&)>& fill);

// Reads a whole file; throws IoError if it cannot be read.
std::string read_file(const std::string& path);

}  // namespace smarl::core
