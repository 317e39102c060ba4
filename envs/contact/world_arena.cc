#include "envs/contact/world_arena.h"

#include <algorithm>
#include <cstdlib>
#include <mutex>
#include <new>

#include <LinearMath/btAlignedAllocator.h>

namespace smarl::envs::contact {

namespace {
constexpr std::size_t kHeader = 16;  // [size][owner | 1] just before every arena block
constexpr std::size_t kChunkBytes = 64 * 1024;
constexpr std::size_t kLine = 64;

// The open scope's arena. initial-exec: one load from the thread pointer instead of a
// __tls_get_addr call (the shared library's default) at every Bullet allocation and scope.
[[gnu::tls_model("initial-exec")]] thread_local WorldArena* t_arena = nullptr;

std::size_t round_up(std::size_t n, std::size_t to) { return (n + to - 1) / to * to; }

// Bullet's default aligned allocation (btAlignedAllocator.cpp): the malloc'd pointer just before
// the aligned block.
void* heap_allocate(std::size_t size, std::size_t alignment) {
  char* real = static_cast<char*>(std::malloc(size + sizeof(void*) + (alignment - 1)));
  if (real == nullptr) return nullptr;
  auto aligned = round_up(reinterpret_cast<std::uintptr_t>(real) + sizeof(void*), alignment);
  char* block = reinterpret_cast<char*>(aligned);
  reinterpret_cast<void**>(block)[-1] = real;
  return block;
}

void* hook_allocate(std::size_t size, int alignment) {
  const std::size_t align = std::max<std::size_t>(static_cast<std::size_t>(alignment), 16);
  if (t_arena != nullptr) return t_arena->allocate(size, align);
  return heap_allocate(size, align);
}

void hook_free(void* block) {
  if (block == nullptr) return;
  const auto tag = reinterpret_cast<std::uintptr_t*>(block)[-1];
  if (tag & 1u) {
    WorldArena::release(block);
  } else {
    std::free(reinterpret_cast<void*>(tag));
  }
}

void install_hook() {
  static std::once_flag once;
  std::call_once(once, [] { btAlignedAllocSetCustomAligned(&hook_allocate, &hook_free); });
}
}  // namespace

void* bullet_aligned_allocate(std::size_t size, int alignment) {
  void* block = btAlignedAlloc(size, alignment);
  if (block == nullptr) throw std::bad_alloc();
  return block;
}
void bullet_aligned_free(void* block) { btAlignedFree(block); }

WorldArena::WorldArena() { install_hook(); }

WorldArena::~WorldArena() {
  for (Chunk& chunk : chunks_) std::free(chunk.begin);
}

WorldArena::Scope::Scope(WorldArena* arena) : previous_(t_arena) { t_arena = arena; }
WorldArena::Scope::~Scope() { t_arena = previous_; }

std::size_t WorldArena::bytes_used() const {
  std::size_t bytes = 0;
  for (const Chunk& chunk : chunks_) bytes += chunk.used;
  return bytes;
}

void* WorldArena::allocate(std::size_t size, std::size_t alignment) {
  const std::size_t rounded = round_up(std::max<std::size_t>(size, 1), 16);
  if (alignment == 16) {
    FreeList& list = free_list(static_cast<std::uint32_t>(rounded));
    if (list.head != nullptr) {
      void* block = list.head;
      list.head = *static_cast<void**>(block);
      ++live_blocks_;
      return block;
    }
  }
  auto fits = [&](Chunk& chunk) -> char* {
    const std::uintptr_t start = reinterpret_cast<std::uintptr_t>(chunk.begin) + chunk.used;
    const std::uintptr_t block = round_up(start + kHeader, alignment);
    const std::uintptr_t end = block + rounded;
    if (end > reinterpret_cast<std::uintptr_t>(chunk.begin) + chunk.size) return nullptr;
    chunk.used = end - reinterpret_cast<std::uintptr_t>(chunk.begin);
    return reinterpret_cast<char*>(block);
  };
  char* block = chunks_.empty() ? nullptr : fits(chunks_.back());
  if (block == nullptr) {
    Chunk chunk;
    chunk.size = round_up(std::max(kChunkBytes, rounded + kHeader + alignment), 4096);
    chunk.begin = static_cast<char*>(std::aligned_alloc(4096, chunk.size));
    if (chunk.begin == nullptr) throw std::bad_alloc();
    chunks_.push_back(chunk);
    block = fits(chunks_.back());
  }
  auto* header = reinterpret_cast<std::uintptr_t*>(block);
  header[-2] = rounded;
  header[-1] = reinterpret_cast<std::uintptr_t>(this) | 1u;
  ++live_blocks_;
  return block;
}

void WorldArena::release(void* block) {
  auto* header = static_cast<std::uintptr_t*>(block);
  auto* arena = reinterpret_cast<WorldArena*>(header[-1] & ~std::uintptr_t{1});
  const auto rounded = static_cast<std::uint32_t>(header[-2]);
  --arena->live_blocks_;
  FreeList& list = arena->free_list(rounded);
  *static_cast<void**>(block) = list.head;
  list.head = block;
}

WorldArena::FreeList& WorldArena::free_list(std::uint32_t size) {
  for (FreeList& list : free_lists_) {
    if (list.size == size) return list;
  }
  return free_lists_.emplace_back(FreeList{size, nullptr});
}

void WorldArena::skip_in_prefetch(const void* begin, const void* end) {
  // Whole lines inside the range only.
  const std::uintptr_t first = round_up(reinterpret_cast<std::uintptr_t>(begin), kLine) / kLine;
  const std::uintptr_t last = reinterpret_cast<std::uintptr_t>(end) / kLine;
  if (first < last) skipped_.emplace_back(first, last);
  runs_bytes_ = static_cast<std::size_t>(-1);
}

void WorldArena::build_line_runs() const {
  line_runs_.clear();
  run_lines_ = 0;
  for (const Chunk& chunk : chunks_) {
    const std::size_t n = (chunk.used + kLine - 1) / kLine;
    for (std::size_t l = 0; l < n; ++l) {
      const char* line = chunk.begin + l * kLine;  // chunks are page-aligned
      const std::uintptr_t index = reinterpret_cast<std::uintptr_t>(line) / kLine;
      bool skip = false;
      for (const auto& [first, last] : skipped_) skip |= index >= first && index < last;
      if (skip) continue;
      if (!line_runs_.empty() &&
          line_runs_.back().begin + line_runs_.back().lines * kLine == line) {
        ++line_runs_.back().lines;
      } else {
        line_runs_.push_back({line, 1});
      }
      ++run_lines_;
    }
  }
  runs_bytes_ = bytes_used();
}

std::size_t WorldArena::prefetched_lines() const {
  if (bytes_used() != runs_bytes_) build_line_runs();
  return run_lines_;
}

std::size_t WorldArena::prefetch(int part, int parts) const {
  if (bytes_used() != runs_bytes_) build_line_runs();
  // Spread the lines evenly over `parts` calls.
  const std::size_t from = run_lines_ * part / parts, to = run_lines_ * (part + 1) / parts;
  std::size_t seen = 0, issued = 0;
  for (const LineRun& run : line_runs_) {
    const std::size_t lo = std::max(from, seen), hi = std::min(to, seen + run.lines);
    for (std::size_t l = lo; l < hi; ++l) __builtin_prefetch(run.begin + (l - seen) * kLine, 0, 2);
    issued += hi > lo ? hi - lo : 0;
    seen += run.lines;
    if (seen >= to) break;
  }
  return issued;
}

}  // namespace smarl::envs::contact
