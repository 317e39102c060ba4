// Bullet LiDAR ray casts against the analytic reference, the neighbour grid against brute force,
// and the reset sampler's separation rules.
#include <gtest/gtest.h>

#include <cmath>

#include "core/rng.h"
#include "envs/builtin_envs.h"
#include "envs/contact/world_arena.h"
#include "envs/lidar/lidar_envs.h"
#include "envs/neighbor_grid.h"
#include "envs/node_goal_sampler.h"
#include "envs/obstacle_world.h"

namespace smarl::envs {
namespace {

std::vector<Rectangle> random_rectangles(core::Rng& rng, int count, float area) {
  std::vector<Rectangle> out(count);
  for (auto& r : out) {
    r.center = Eigen::Vector2f(uniform_float(rng, 0, area), uniform_float(rng, 0, area));
    r.width = uniform_float(rng, 0.05f, 0.4f);
    r.height = uniform_float(rng, 0.05f, 0.4f);
    r.theta = uniform_float(rng, 0, 2 * static_cast<float>(M_PI));
  }
  return out;
}

TEST(ObstacleWorld, BeamHitsABoxFaceAtTheKnownDistance) {
  ObstacleWorld world;
  world.set_obstacles({Rectangle{Eigen::Vector2f(1.0f, 0.5f), 0.2f, 0.4f, 0.0f}});
  // From (0.5, 0.5) along +x the face x = 0.9 is 0.4 away: fraction 0.8 of a 0.5 beam.
  EXPECT_NEAR(world.cast_ray({0.5f, 0.5f}, {1.0f, 0.5f}), 0.8f, 1e-6f);
  // Rotated by 90 degrees the box is 0.4 wide along x: face at x = 0.8.
  world.set_obstacles(
      {Rectangle{Eigen::Vector2f(1.0f, 0.5f), 0.2f, 0.4f, static_cast<float>(M_PI / 2)}});
  EXPECT_NEAR(world.cast_ray({0.5f, 0.5f}, {1.0f, 0.5f}), 0.6f, 1e-6f);
  // A beam that stops short, or points away, misses.
  EXPECT_EQ(world.cast_ray({0.5f, 0.5f}, {0.7f, 0.5f}), kNoHit);
  EXPECT_EQ(world.cast_ray({0.5f, 0.5f}, {0.0f, 0.5f}), kNoHit);
}

// Bytes Bullet allocated (btAlignedAlloc and Bullet's aligned new) while `body` runs, counted by
// routing them to an arena of their own (with 16 bytes of header per block and blocks freed
// during `body` reused); `body` must free all of them.
template <typename Body>
std::size_t bullet_bytes_while(Body body) {
  contact::WorldArena arena;
  {
    contact::WorldArena::Scope scope(&arena);
    body();
  }
  EXPECT_EQ(arena.live_blocks(), 0);
  return arena.bytes_used();
}

// The LiDAR world only asks its broadphase for boxes: it must not allocate the contact pools a
// dynamics world needs. With Bullet's default configuration (4096 manifolds and 4096 collision
// algorithms in pools) one world requested 4.4 MB, which every env of a batch paid in resident
// memory; 8 boxes and their broadphase proxies take about 11 kB.
TEST(ObstacleWorld, AllocatesNoContactPools) {
  const std::size_t bytes = bullet_bytes_while([] {
    ObstacleWorld world;
    core::Rng rng(3);
    world.set_obstacles(random_rectangles(rng, 8, 1.5f));
    (void)world.inside_any({0.75f, 0.75f});  // a broadphase query
  });
  EXPECT_GT(bytes, 0u);  // the arena saw Bullet's allocations
  EXPECT_LT(bytes, 256u * 1024u) << bytes << " bytes";
}

// Overlapping boxes make no broadphase pairs (nothing here asks for them): eight boxes on top of
// each other cost what eight apart do.
TEST(ObstacleWorld, OverlappingObstaclesMakeNoBroadphasePairs) {
  const auto bytes_for = [](float spacing) {
    return bullet_bytes_while([spacing] {
      ObstacleWorld world;
      std::vector<Rectangle> boxes;
      for (int k = 0; k < 8; ++k) {
        boxes.push_back(Rectangle{Eigen::Vector2f(1.0f + spacing * k, 1.0f), 0.2f, 0.2f, 0.0f});
      }
      world.set_obstacles(boxes);
    });
  };
  EXPECT_EQ(bytes_for(0.0f), bytes_for(1.0f));
}

// inside_any asks the broadphase for the boxes near p: it must answer as a scan of every
// rectangle does, on random rotated scenes, for random points and for points 1e-4 inside and
// outside the middle of every face.
TEST(ObstacleWorld, InsideAnyAgreesWithCheckingEveryRectangle) {
  core::Rng rng(77);
  int inside = 0, outside = 0;
  for (int scene = 0; scene < 100; ++scene) {
    const auto rectangles = random_rectangles(rng, 1 + scene % 12, 1.5f);
    ObstacleWorld world;
    world.set_obstacles(rectangles);
    for (int probe = 0; probe < 200; ++probe) {
      const Eigen::Vector2f p(uniform_float(rng, 0, 1.5f), uniform_float(rng, 0, 1.5f));
      bool any = false;
      for (const auto& r : rectangles) any = any || r.inside(p, 0.0f);
      EXPECT_EQ(world.inside_any(p), any) << "scene " << scene << " p " << p.transpose();
      (any ? inside : outside) += 1;
    }
    // Just inside and just outside the middle of every face, in each box's own frame.
    for (const auto& r : rectangles) {
      const Eigen::Vector2f ux(std::cos(r.theta), std::sin(r.theta)), uy(-std::sin(r.theta), std::cos(r.theta));
      for (const float side : {-1.0f, 1.0f}) {
        for (const float offset : {-1e-4f, 1e-4f}) {
          for (const Eigen::Vector2f& p : {Eigen::Vector2f(r.center + side * (0.5f * r.width + offset) * ux),
                                           Eigen::Vector2f(r.center + side * (0.5f * r.height + offset) * uy)}) {
            bool any = false;
            for (const auto& other : rectangles) any = any || other.inside(p, 0.0f);
            EXPECT_EQ(world.inside_any(p), any) << "scene " << scene << " face probe " << p.transpose();
          }
        }
      }
    }
  }
  EXPECT_GT(inside, 500);
  EXPECT_GT(outside, 500);
  EXPECT_FALSE(ObstacleWorld().inside_any({0.5f, 0.5f}));  // no obstacles
}

TEST(ObstacleWorld, LidarScanAgreesWithAnalyticRayRectangleIntersection) {
  core::Rng rng(2024);
  const auto directions = lidar_directions(32);
  const float range = 0.5f;
  int hits = 0, misses = 0;
  for (int scene = 0; scene < 200; ++scene) {
    const auto rectangles = random_rectangles(rng, 1 + scene % 6, 1.5f);
    ObstacleWorld world;
    world.set_obstacles(rectangles);
    for (int probe = 0; probe < 10; ++probe) {
      const Eigen::Vector2f origin(uniform_float(rng, 0, 1.5f), uniform_float(rng, 0, 1.5f));
      if (world.inside_any(origin)) continue;
      float alphas[32];
      world.scan(origin, range, directions, alphas);
      for (int m = 0; m < 32; ++m) {
        const Eigen::Vector2f end = origin + range * directions[m];
        float expected = kNoHit;
        for (const auto& r : rectangles) expected = std::min(expected, r.raytrace(origin, end));
        if (expected == kNoHit) {
          EXPECT_EQ(alphas[m], kNoHit) << "scene " << scene << " beam " << m;
          ++misses;
        } else {
          EXPECT_NEAR(alphas[m] * range, expected * range, 1e-5f)
              << "scene " << scene << " beam " << m;
          ++hits;
        }
      }
    }
  }
  EXPECT_GT(hits, 2000);
  EXPECT_GT(misses, 2000);
}

TEST(NeighborGrid, KNearestEqualsBruteForceIncludingTheCap) {
  core::Rng rng(7);
  for (int trial = 0; trial < 20; ++trial) {
    const int n = 50 + 40 * trial;
    const float area = 0.5f + 0.3f * trial;
    std::vector<Eigen::Vector2f> points(n);
    for (auto& p : points) {
      // Half uniform, half in a tight cluster, so that cells hold very different counts.
      const bool cluster = rng.uniform() < 0.5;
      p = cluster ? Eigen::Vector2f(0.3f + uniform_float(rng, 0, 0.1f),
                                    0.2f + uniform_float(rng, 0, 0.1f))
                  : Eigen::Vector2f(uniform_float(rng, 0, area), uniform_float(rng, 0, area));
    }
    NeighborGrid grid;
    grid.build(points, 0.5f);
    std::vector<Neighbor> got, want;
    for (int cap : {1, 5, 16, 100000}) {
      for (float radius : {0.1f, 0.5f, 1e9f}) {
        for (int i = 0; i < n; ++i) {
          grid.k_nearest(points[i], cap, radius, i, got);
          brute_force_k_nearest(points, points[i], cap, radius, i, want);
          ASSERT_EQ(got.size(), want.size()) << "trial " << trial << " cap " << cap << " i " << i;
          for (size_t t = 0; t < got.size(); ++t) {
            EXPECT_EQ(got[t].index, want[t].index);
            EXPECT_EQ(got[t].distance, want[t].distance);
          }
        }
      }
    }
    // Query points outside the points' bounding box.
    for (int q = 0; q < 20; ++q) {
      const Eigen::Vector2f p(uniform_float(rng, -2, area + 2), uniform_float(rng, -2, area + 2));
      grid.k_nearest(p, 3, 1e9f, -1, got);
      brute_force_k_nearest(points, p, 3, 1e9f, -1, want);
      ASSERT_EQ(got.size(), want.size());
      for (size_t t = 0; t < got.size(); ++t) EXPECT_EQ(got[t].index, want[t].index);
    }
  }
}

TEST(NeighborGrid, EnvGraphKeepsTheNearestAgentsWithinTheCommRadius) {
  lidar::LidarConfig config;
  config.num_agents = 64;
  config.area_size = 3.0;
  config.num_obstacles = 4;
  config.max_neighbors = 5;
  lidar::LidarSpread env(config, EnvBuildOptions{2, 1});
  const core::GraphBatch g = env.reset({3, 4});
  ASSERT_EQ(env.spec().num_slots, 5 + 6 + 8);  // Ka = 5, Kg = max_neighbors + 1, k = 8
  for (int b = 0; b < 2; ++b) {
    const auto& s = env.scene(b);
    std::vector<Eigen::Vector2f> p;
    for (int i = 0; i < 64; ++i) p.emplace_back(s.agents[i * 4], s.agents[i * 4 + 1]);
    std::vector<Neighbor> want;
    int capped = 0;
    for (int i = 0; i < 64; ++i) {
      brute_force_k_nearest(p, p[i], 5, 0.5f, i, want);
      std::vector<Neighbor> all;
      brute_force_k_nearest(p, p[i], 1000, 0.5f, i, all);
      capped += all.size() > 5;
      for (int t = 0; t < 5; ++t) {
        const bool valid = t < static_cast<int>(want.size());
        EXPECT_EQ(g.mask[b][i][t].item<bool>(), valid);
        if (valid) {
          EXPECT_EQ(g.senders[b][i][t].item<int64_t>(), want[t].index);
        }
      }
    }
    EXPECT_GT(capped, 0);  // the cap was exercised
  }
}

TEST(ResetSampling, SeparationRulesHoldOverManySeeds) {
  const float r = 0.05f;
  for (const char* id : {"LidarTarget", "LidarSpread", "LidarBicycleTarget"}) {
    EnvRegistry registry("env");
    register_builtin_envs(registry);
    core::Json config = registry.get(id).defaults();
    config["num_agents"] = 8;
    auto vec = registry.get(id).make(config, EnvBuildOptions{50, 2});
    auto& env = dynamic_cast<lidar::LidarVecEnv&>(*vec);
    const int s = env.task().state_dim();
    for (uint64_t round = 0; round < 4; ++round) {
      std::vector<uint64_t> seeds;
      for (int b = 0; b < 50; ++b) seeds.push_back(round * 50 + b);
      env.reset(seeds);
      for (int b = 0; b < 50; ++b) {
        const auto& scene = env.scene(b);
        ASSERT_EQ(scene.obstacles.size(), 3u);
        for (const auto& o : scene.obstacles) {
          EXPECT_GE(o.width, 0.1f);
          EXPECT_LT(o.width, 0.3f);
          EXPECT_GE(o.height, 0.1f);
          EXPECT_LT(o.height, 0.3f);
        }
        std::vector<Eigen::Vector2f> agents_vec;
        const std::vector<Eigen::Vector2f>& agents = agents_vec;
        for (int i = 0; i < 8; ++i) {
          agents_vec.emplace_back(scene.agents[i * s], scene.agents[i * s + 1]);
          if (s == 4) {
            EXPECT_EQ(scene.agents[i * s + 2], 0.0f);
            EXPECT_EQ(scene.agents[i * s + 3], 0.0f);
          } else {
            EXPECT_NEAR(std::hypot(scene.agents[i * s + 2], scene.agents[i * s + 3]), 1.0f, 1e-6f);
            EXPECT_EQ(scene.agents[i * s + 4], 0.0f);
          }
        }
        for (const std::vector<Eigen::Vector2f>* set : {&agents, &scene.goals}) {
          for (size_t i = 0; i < set->size(); ++i) {
            const Eigen::Vector2f& p = (*set)[i];
            EXPECT_GE(p.minCoeff(), 0.0f);
            EXPECT_LT(p.maxCoeff(), 1.5f);
            EXPECT_GT(p.norm(), 2.2f * r);  // the reference's zero-row quirk (Q02)
            for (const auto& o : scene.obstacles) EXPECT_FALSE(o.inside(p, 1.1f * r)) << id;
            for (size_t j = 0; j < i; ++j) EXPECT_GT((p - (*set)[j]).norm(), 2.2f * r) << id;
          }
        }
      }
    }
  }
}

TEST(ResetSampling, LidarLineLandmarksAndObstaclesFollowTheReference) {
  lidar::LidarLineConfig config;
  config.num_agents = 5;
  lidar::LidarLine env(config, EnvBuildOptions{50, 1});
  const float r = 0.05f, md = 3 * 6 * r, a = 1.5f;
  std::vector<uint64_t> seeds;
  for (int b = 0; b < 50; ++b) seeds.push_back(900 + b);
  env.reset(seeds);
  for (int b = 0; b < 50; ++b) {
    const auto& scene = env.scene(b);
    ASSERT_EQ(scene.goals.size(), 2u);
    ASSERT_EQ(scene.targets.size(), 5u);
    const Eigen::Vector2f l0 = scene.goals[0], l1 = scene.goals[1];
    EXPECT_GE((l1 - l0).norm(), md);
    // Landmark 0 lies in one of the four border strips of width m_d.
    const bool left = l0.x() <= md && l0.y() >= md - 1e-5f;
    const bool bottom = l0.y() <= md && l0.x() <= a - md + 1e-5f;
    const bool right = l0.x() >= a - md - 1e-5f && l0.y() <= a - md + 1e-5f;
    const bool top = l0.y() >= a - md - 1e-5f && l0.x() >= md - 1e-5f;
    EXPECT_TRUE(left || bottom || right || top) << l0.transpose();
    for (int m = 0; m < 5; ++m) {
      const Eigen::Vector2f expected = l0 + (m / 4.0f) * (l1 - l0);
      EXPECT_NEAR((scene.targets[m] - expected).norm(), 0.0f, 1e-6f);
    }
    for (int i = 0; i < 5; ++i) {
      const Eigen::Vector2f p(scene.agents[i * 4], scene.agents[i * 4 + 1]);
      for (int j = 0; j < i; ++j) {
        EXPECT_GT((p - Eigen::Vector2f(scene.agents[j * 4], scene.agents[j * 4 + 1])).norm(),
                  2 * r);
      }
      for (const auto& o : scene.obstacles) EXPECT_FALSE(o.inside(p, 1.1f * r));
    }
    for (const auto& g : scene.targets) {
      for (const auto& o : scene.obstacles) EXPECT_FALSE(o.inside(g, 1.1f * r));
    }
  }
}

TEST(ResetSampling, AnImpossibleArenaFailsWithAMessage) {
  core::Rng rng(1);
  NodeGoalSampling sampling;
  sampling.num = 400;
  sampling.side_x = sampling.side_y = 1.0f;
  sampling.min_dist = 0.11f;
  sampling.max_restarts = 3;
  try {
    sample_nodes_and_goals(rng, sampling, {});
    FAIL() << "expected an error";
  } catch (const core::Error& e) {
    EXPECT_NE(std::string(e.what()).find("raise area_size"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace smarl::envs
