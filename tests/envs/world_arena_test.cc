// WorldArena (envs/contact/world_arena.h): Bullet's allocations inside a scope come from the
// arena's chunks and go back to it, blocks from the heap and from arenas free wherever they are
// freed, a PlanarWorld's Bullet objects all lie in its own arena, and prefetching the next world
// changes no result of a batched contact env.
#include <gtest/gtest.h>

#include <cstdint>
#include <set>
#include <vector>

#include <LinearMath/btAlignedAllocator.h>

#include "envs/contact/contact_envs.h"
#include "envs/contact/planar_world.h"
#include "envs/contact/world_arena.h"

namespace smarl::envs::contact {
namespace {

bool inside(const void* p, const void* begin, std::size_t bytes) {
  const auto* c = static_cast<const char*>(p);
  return c >= static_cast<const char*>(begin) && c < static_cast<const char*>(begin) + bytes;
}

TEST(WorldArena, AllocationsInAScopeComeFromTheArenaAndReturnToIt) {
  WorldArena arena;
  void* a;
  void* b;
  {
    WorldArena::Scope scope(&arena);
    a = btAlignedAlloc(100, 16);
    b = btAlignedAlloc(24, 16);
  }
  // 100 rounds to 112 and 24 to 32, each after a 16-byte header: 112 + 16 + 32 + 16.
  EXPECT_EQ(arena.bytes_used(), 176u);
  EXPECT_EQ(arena.live_blocks(), 2);
  // The second block follows the first and its header in the same chunk.
  EXPECT_EQ(static_cast<char*>(b) - static_cast<char*>(a), 112 + 16);
  void* outside = btAlignedAlloc(100, 16);  // no scope: the heap
  EXPECT_EQ(arena.bytes_used(), 176u);
  EXPECT_FALSE(inside(outside, a, 176));
  btAlignedFree(outside);

  btAlignedFree(a);  // outside the scope: still back to its arena
  EXPECT_EQ(arena.live_blocks(), 1);
  {
    WorldArena::Scope scope(&arena);
    void* again = btAlignedAlloc(97, 16);  // also 112 bytes: the freed block
    EXPECT_EQ(again, a);
    void* other = btAlignedAlloc(200, 16);  // a new size: bumped after b
    EXPECT_EQ(static_cast<char*>(other), static_cast<char*>(b) + 32 + 16);
    btAlignedFree(again);
    btAlignedFree(other);
  }
  btAlignedFree(b);
  EXPECT_EQ(arena.live_blocks(), 0);
  EXPECT_EQ(arena.bytes_used(), 176u + 208u + 16u);
}

TEST(WorldArena, KeepsAlignmentAndTakesBlocksLargerThanAChunk) {
  WorldArena arena;
  WorldArena::Scope scope(&arena);
  std::vector<void*> blocks;
  for (int alignment : {16, 32, 64, 128}) {
    void* p = btAlignedAlloc(40, alignment);
    EXPECT_EQ(reinterpret_cast<std::uintptr_t>(p) % alignment, 0u) << alignment;
    blocks.push_back(p);
  }
  void* big = btAlignedAlloc(300 * 1024, 16);   // beyond one 64 kB chunk
  static_cast<char*>(big)[300 * 1024 - 1] = 1;  // writable to its end (ASan would tell)
  blocks.push_back(big);
  EXPECT_GE(arena.bytes_used(), 300u * 1024u);
  for (void* p : blocks) btAlignedFree(p);
  EXPECT_EQ(arena.live_blocks(), 0);
}

TEST(WorldArena, NestedScopesRestoreTheOuterArena) {
  WorldArena outer, inner;
  WorldArena::Scope a(&outer);
  {
    WorldArena::Scope b(&inner);
    btAlignedFree(btAlignedAlloc(8, 16));
    {
      WorldArena::Scope none(nullptr);
      btAlignedFree(btAlignedAlloc(8, 16));  // the heap
    }
  }
  btAlignedFree(btAlignedAlloc(8, 16));
  EXPECT_EQ(inner.bytes_used(), 32u);
  EXPECT_EQ(outer.bytes_used(), 32u);
}

TEST(WorldArena, StdContainersWithTheArenaAllocatorLieInTheArena) {
  WorldArena arena;
  {
    WorldArena::Scope scope(&arena);
    std::vector<double, ArenaAllocator<double>> v(10, 1.5);
    EXPECT_EQ(arena.live_blocks(), 1);
    EXPECT_EQ(arena.bytes_used(), 80u + 16u);
  }
  EXPECT_EQ(arena.live_blocks(), 0);
}

// prefetch() issues the lines handed out so far less the skipped ones, and sees the arena grow.
TEST(WorldArena, PrefetchesTheLinesHandedOutLessTheSkippedOnes) {
  WorldArena arena;
  WorldArena::Scope scope(&arena);
  // Two blocks of 1000 bytes (1008 rounded), each after its 16-byte header: 2048 bytes, 32 lines
  // of the page-aligned chunk.
  char* a = static_cast<char*>(btAlignedAlloc(1000, 16));
  char* b = static_cast<char*>(btAlignedAlloc(1000, 16));
  EXPECT_EQ(arena.bytes_used(), 2048u);
  EXPECT_EQ(arena.prefetched_lines(), 32u);
  // Block b spans [1040, 2048) of the chunk: whole lines 17 .. 31 (15 lines) lie inside it.
  arena.skip_in_prefetch(b, b + 1008);
  EXPECT_EQ(arena.prefetched_lines(), 32u - 15u);
  for (int parts : {1, 3, 20}) {  // any split issues every line once: 17 in all
    std::size_t issued = 0;
    for (int part = 0; part < parts; ++part) issued += arena.prefetch(part, parts);
    EXPECT_EQ(issued, 17u) << parts << " parts";
  }
  EXPECT_EQ(arena.prefetch(1, 2), 17u - 17u / 2);          // the second half of an odd count
  char* c = static_cast<char*>(btAlignedAlloc(2032, 16));  // 16 + 2032 more: 4096 bytes in all
  EXPECT_EQ(arena.bytes_used(), 4096u);
  EXPECT_EQ(arena.prefetched_lines(), 64u - 15u);
  EXPECT_EQ(arena.prefetch(0, 1), 64u - 15u);
  for (char* p : {a, b, c}) btAlignedFree(p);
}

// A world's Bullet objects all lie in its own arena: with a sentinel arena open around the world's
// whole life (building, stepping, a restart, contacts forming and ending, destruction), nothing
// lands in the sentinel, and the world's arena holds the objects.
TEST(PlanarWorld, EveryBulletObjectOfAWorldLiesInItsOwnArena) {
  WorldArena sentinel;
  {
    WorldArena::Scope scope(&sentinel);
    PlanarWorld world;
    world.add_arena_walls(1.0f, 0.1f);
    const int box = world.add_box({0.1f, 0.1f}, Motion::kFree, BodyMaterial{});
    const int disc = world.add_disc(0.05f, Motion::kTranslating, BodyMaterial{});
    const int hollow = world.add_hollow_box({0.2f, 0.2f}, 0.02f, Motion::kFree, BodyMaterial{});
    for (int episode = 0; episode < 2; ++episode) {
      world.restart();
      BodyState s;
      s.position = {0.5f, 0.0f};
      world.set_state(box, s);
      s.position = {-0.7f, 0.0f};
      world.set_state(hollow, s);
      s.position = {0.2f, 0.0f};
      world.set_state(disc, s);
      const std::vector<int> pushed = {disc};
      const float push[2] = {1.0f, 0.0f};
      for (int step = 0; step < 30; ++step) world.step_with_forces(pushed, push, 1.0f, 0.05f, 5);
      EXPECT_GT(world.state(box).position.x(), 0.5f);  // the disc reached the box and pushed it
    }
    EXPECT_GT(world.memory_bytes(), 10'000u);
  }
  EXPECT_EQ(sentinel.bytes_used(), 0u);
}

template <class Env, class Config>
std::vector<torch::Tensor> two_episodes(WorldPrefetch prefetch, int num_threads) {
  Env env(Config{}, EnvBuildOptions{6, num_threads});
  env.set_world_prefetch(prefetch);
  EXPECT_EQ(env.prefetches_worlds(), prefetch == WorldPrefetch::kOn);
  torch::manual_seed(3);
  const auto& spec = env.spec();
  std::vector<torch::Tensor> out;
  for (int episode = 0; episode < 2; ++episode) {
    env.reset({11u + episode, 12, 13, 14, 15, 16});
    for (int step = 0; step < 40; ++step) {
      const auto actions = torch::rand({6, spec.num_agents, spec.action_dim}) * 2 - 1;
      StepResult r = env.step(actions);
      out.insert(out.end(), {r.reward, r.cost, r.graph.nodes, r.graph.edges});
    }
  }
  return out;
}

template <class Env, class Config>
void expect_prefetch_changes_nothing() {
  for (int threads : {1, 2}) {
    const auto off = two_episodes<Env, Config>(WorldPrefetch::kOff, threads);
    const auto on = two_episodes<Env, Config>(WorldPrefetch::kOn, threads);
    ASSERT_EQ(off.size(), on.size());
    for (size_t i = 0; i < off.size(); ++i) ASSERT_TRUE(torch::equal(off[i], on[i])) << i;
  }
}

TEST(ContactVecEnv, PrefetchingTheNextWorldChangesNoResult) {
  expect_prefetch_changes_nothing<Transport, TransportConfig>();
  expect_prefetch_changes_nothing<ReverseTransport, ReverseTransportConfig>();
  expect_prefetch_changes_nothing<Wheel, WheelConfig>();
}

// kAuto prefetches when the batch's worlds take more than 4x a core's L2 cache, with any number of
// stepping threads.
TEST(ContactVecEnv, PrefetchesWorldsWhenTheBatchsWorldsOutgrowTheL2) {
  const std::size_t l2 = l2_cache_bytes();
  ASSERT_GE(l2, 64u * 1024u);
  const std::size_t world =
      Wheel(WheelConfig{}, EnvBuildOptions{1, 1}).task<WheelTask>(0).world().memory_bytes();
  ASSERT_GT(world, 0u);
  const int enough = static_cast<int>(4 * l2 / world) + 1;  // worlds that exceed 4 x L2
  EXPECT_FALSE(Wheel(WheelConfig{}, EnvBuildOptions{1, 1}).prefetches_worlds());
  EXPECT_FALSE(Wheel(WheelConfig{}, EnvBuildOptions{enough - 1, 1}).prefetches_worlds());
  EXPECT_TRUE(Wheel(WheelConfig{}, EnvBuildOptions{enough, 1}).prefetches_worlds());
  EXPECT_FALSE(Wheel(WheelConfig{}, EnvBuildOptions{enough - 1, 2}).prefetches_worlds());
  EXPECT_TRUE(Wheel(WheelConfig{}, EnvBuildOptions{enough, 2}).prefetches_worlds());
}

}  // namespace
}  // namespace smarl::envs::contact
