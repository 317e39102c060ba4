// Checkpoints that can be trusted: the trainer writes manifest.json last into every checkpoint
// folder (before the folder is renamed into place), listing each file with its size in bytes and
// its FNV-1a 64 checksum (core/fnv1a.h, as 16 hex digits). A checkpoint is damaged when a listed
// file is missing or differs (a truncated or corrupted file, a partial copy) or the manifest
// itself cannot be read; `--resume` then falls back to the newest intact checkpoint and `smarl
// eval` says "damaged" instead of failing to load. A folder without a manifest (written before
// manifests existed) is not checked.
#pragma once

#include <optional>
#include <string>

namespace smarl::experiments {

inline constexpr const char* kCheckpointManifest = "manifest.json";

// Lists every regular file under `dir` (recursively, paths relative to it, sorted) but the manifest
// into dir/manifest.json. Throws core::IoError when a file cannot be read or written.
void write_checkpoint_manifest(const std::string& dir);

// What is wrong with the checkpoint folder `dir` ("actor.pt: 1024 bytes, the manifest says
// 51200"), or nullopt when it matches its manifest or has none.
std::optional<std::string> checkpoint_damage(const std::string& dir);

}  // namespace smarl::experiments
