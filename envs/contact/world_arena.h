// Where one Bullet world's objects live. While a WorldArena::Scope is open on a thread, every
// allocation Bullet makes on that thread (btAlignedAlloc: bodies, shapes, the world and solver
// objects, their arrays, pools, manifolds, broadphase nodes and pairs) comes from that arena's
// own chunks instead of the process heap, and a block Bullet frees returns to the arena it came
// from (on any thread, in a scope or not). So the few hundred cache lines a world's step reads lie
// together on a few pages, and the world before it in a batch can prefetch them (prefetch()).
//
// The hook is Bullet's process-wide btAlignedAllocSetCustomAligned, installed when the first arena
// is made. Outside a scope it allocates as Bullet's own default does (the real pointer of a
// malloc'd block stored just before the aligned block), so blocks from before the hook, or from
// code that never opens a scope (the LiDAR envs' broadphase), are freed as Bullet would.
// Blocks are reused by size within an arena; its chunks go back to the heap with the arena, which
// must outlive every Bullet object allocated in it.
#pragma once

#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

namespace smarl::envs::contact {

// Allocates through Bullet's hook: inside a WorldArena::Scope from the scope's arena, else the
// heap.
void* bullet_aligned_allocate(std::size_t size, int alignment);
void bullet_aligned_free(void* block);

// A std allocator through that hook, so the world's own containers lie in its arena too.
template <class T>
struct ArenaAllocator {
  static_assert(alignof(T) <= 16, "ArenaAllocator aligns to 16 bytes");
  using value_type = T;
  ArenaAllocator() = default;
  template <class U>
  ArenaAllocator(const ArenaAllocator<U>&) {}  // NOLINT: converting, as std allocators are
  T* allocate(std::size_t n) { return static_cast<T*>(bullet_aligned_allocate(n * sizeof(T), 16)); }
  void deallocate(T* p, std::size_t) { bullet_aligned_free(p); }
  template <class U>
  bool operator==(const ArenaAllocator<U>&) const {
    return true;
  }
  template <class U>
  bool operator!=(const ArenaAllocator<U>&) const {
    return false;
  }
};

class WorldArena {
 public:
  WorldArena();
  ~WorldArena();
  WorldArena(const WorldArena&) = delete;
  WorldArena& operator=(const WorldArena&) = delete;

  // Routes the thread's Bullet allocations to `arena` (nullptr: the heap) until destroyed.
  class Scope {
   public:
    explicit Scope(WorldArena* arena);
    ~Scope();
    Scope(const Scope&) = delete;
    Scope& operator=(const Scope&) = delete;

   private:
    WorldArena* previous_;
  };

  // Bytes of the arena's chunks handed out so far, live or free for reuse.
  std::size_t bytes_used() const;
  // Blocks allocated and not yet freed.
  std::int64_t live_blocks() const { return live_blocks_; }

  // Issues a prefetch (into L2) for part `part` of `parts` of the cache lines handed out so far
  // (less the skipped ones) and returns how many it issued. Although const, it builds a cache of
  // those lines: no other thread may allocate in this arena or prefetch it at the same time (a
  // batch has the thread that steps a world prefetch the next world of its own block).
  std::size_t prefetch(int part, int parts) const;

  // Lines one round of prefetch(0 .. parts - 1) issues: those handed out, less the skipped ones.
  std::size_t prefetched_lines() const;

  // Leaves [begin, end) out of prefetch(): bytes of an arena block that a step seldom reads.
  void skip_in_prefetch(const void* begin, const void* end);

  void* allocate(std::size_t size, std::size_t alignment);
  static void release(void* block);

 private:
  struct Chunk {
    char* begin = nullptr;
    std::size_t used = 0, size = 0;
  };
  struct FreeList {
    std::uint32_t size = 0;
    void* head = nullptr;
  };
  // The list of freed blocks of `size` bytes (rounded), made empty on first use.
  FreeList& free_list(std::uint32_t size);

  std::vector<Chunk> chunks_;
  std::vector<FreeList> free_lists_;
  std::int64_t live_blocks_ = 0;
  std::vector<std::pair<std::uintptr_t, std::uintptr_t>> skipped_;  // line ranges [first, last)

  // The lines prefetch() issues, as runs of consecutive lines with the skipped ranges cut out,
  // built when first needed after the arena grew or a range was skipped (so prefetch() is a plain
  // loop of prefetches).
  struct LineRun {
    const char* begin;
    std::size_t lines;
  };
  void build_line_runs() const;
  mutable std::vector<LineRun> line_runs_;
  mutable std::size_t run_lines_ = 0;                              // lines in line_runs_
  mutable std::size_t runs_bytes_ = static_cast<std::size_t>(-1);  // bytes_used() they are for
};

}  // namespace smarl::envs::contact
