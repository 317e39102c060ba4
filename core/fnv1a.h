// FNV-1a, 64 bits: a stable hash of text (the same on every machine and build), for seeds derived
// from a purpose string, cross-rank agreement checks, short file-name tags and checkpoint
// checksums. `hash` continues a hash over earlier pieces (for data read in chunks).
#pragma once

#include <cstdint>
#include <string_view>

namespace smarl::core {

inline constexpr uint64_t kFnv1aOffset = 0xCBF29CE484222325ull;

inline uint64_t fnv1a(std::string_view text, uint64_t hash = kFnv1aOffset) {
  for (const char c : text) {
    hash ^= static_cast<unsigned char>(c);
    hash *= 0x100000001B3ull;
  }
  return hash;
}

}  // namespace smarl::core
