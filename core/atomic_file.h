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

// A full disk or an I/O error (ENOSPC, EIO, also reported late by fsync) makes write_file_atomic
// throw IoError naming the file and the system's reason, after removing its temporary file: the
// target keeps its old content and nothing half-written is left behind (write_dir_atomic likewise
// removes its temporary folder).
//
// Removes from folder `dir` (not below it) the temporary files and folders that writes of this
// file's functions left when their process was killed mid-write; a missing `dir` is fine.
void remove_interrupted_writes(const std::string& dir);

// Test seam: while `fail` is set, a write_file_atomic whose target path it accepts writes half of
// its content and then fails as a full disk does (errno ENOSPC). Pass {} to clear it.
void set_write_fault_for_testing(std::function<bool(const std::string& path)> fail);

}  // namespace smarl::core
