// Frames, PNG and MP4 output. Writes lidar_spread_8_agents.png and lidar_spread_8_agents.mp4 (a
// 64-step LidarSpread episode with 8 agents) and one frame of every MPE env (<id>_frame.png, e.g.
// MPESpread_frame.png) into the test's working directory, the build folder.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cstdio>
#include <fstream>
#include <iterator>

#include "core/errors.h"
#include "envs/builtin_envs.h"
#include "envs/contact/contact_envs.h"
#include "envs/lidar/lidar_envs.h"
#include "envs/mpe/mpe_envs.h"
#include "envs/render.h"
#include "envs/video.h"

namespace smarl::envs {
namespace {

std::string read_file(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return std::string(std::istreambuf_iterator<char>(in), {});
}

int count_pixels(const Frame& f, uint8_t r, uint8_t g, uint8_t b) {
  int count = 0;
  for (size_t p = 0; p + 2 < f.rgb.size(); p += 3) {
    count += f.rgb[p] == r && f.rgb[p + 1] == g && f.rgb[p + 2] == b;
  }
  return count;
}

lidar::LidarConfig two_agents_one_obstacle() {
  lidar::LidarConfig config;
  config.num_agents = 2;
  config.num_obstacles = 1;
  return config;
}

// The LidarTarget scene the frame tests draw: agents at (0.5, 0.5) and (1.0, 1.0), their goals at
// (0.3, 1.2) and (1.2, 0.3), one obstacle centred at (0.8, 0.2).
lidar::LidarScene known_scene() {
  lidar::LidarScene scene;
  scene.agents = {0.5f, 0.5f, 0, 0, 1.0f, 1.0f, 0, 0};
  scene.goals = scene.targets = {Eigen::Vector2f(0.3f, 1.2f), Eigen::Vector2f(1.2f, 0.3f)};
  scene.obstacles = {Rectangle{Eigen::Vector2f(0.8f, 0.2f), 0.2f, 0.1f, 0.4f}};
  return scene;
}

TEST(Render, UnsafeAgentsAreRedAndSafeOnesBlue) {
  lidar::LidarTarget env(two_agents_one_obstacle(), EnvBuildOptions{1, 1});
  lidar::LidarScene scene = known_scene();
  env.set_scene(0, scene);
  const Frame safe = env.render_frame(0);
  EXPECT_GT(count_pixels(safe, 0x00, 0x68, 0xff), 100);  // agents
  EXPECT_GT(count_pixels(safe, 0x2f, 0xdd, 0x00), 100);  // goals
  EXPECT_GT(count_pixels(safe, 0x8a, 0x00, 0x00), 100);  // the obstacle
  EXPECT_EQ(count_pixels(safe, 0xff, 0x00, 0x00), 0);
  scene.agents = {0.5f, 0.5f, 0, 0, 0.53f, 0.5f, 0, 0};  // overlapping: both unsafe
  env.set_scene(0, scene);
  const Frame unsafe = env.render_frame(0);
  EXPECT_GT(count_pixels(unsafe, 0xff, 0x00, 0x00), 100);
  EXPECT_EQ(count_pixels(unsafe, 0x00, 0x68, 0xff), 0);
}

// The colour of the pixel that the world point (x, y) of an area-size arena maps to, by the
// mapping render.h documents: [0, area]^2 onto the frame, y up, inside a border of 3% of the
// frame's smaller side.
std::array<int, 3> pixel_at(const Frame& f, float area, float x, float y) {
  const double border = 0.03 * std::min(f.width, f.height);
  const double scale = (std::min(f.width, f.height) - 2 * border) / area;
  const int px = static_cast<int>(border + x * scale), py = static_cast<int>(f.height - border - y * scale);
  const size_t at = 3 * (static_cast<size_t>(py) * f.width + px);
  return {f.rgb[at], f.rgb[at + 1], f.rgb[at + 2]};
}

// Where each thing of a known LidarTarget scene must be drawn (arena 1.5, agent radius 0.05): the
// agents at (0.5, 0.5) and (1.0, 1.0) (sampled 0.035 left and right of the centre, beside the
// label), the goals at (0.3, 1.2) and (1.2, 0.3), the obstacle centred at (0.8, 0.2), and white
// where nothing is (0.1, 0.1 and 1.45, 1.45; no LiDAR segment reaches that far). When the agents
// overlap, the pixels of both are the unsafe red.
TEST(Render, EachAgentGoalAndObstacleIsDrawnAtItsPlace) {
  lidar::LidarTarget env(two_agents_one_obstacle(), EnvBuildOptions{1, 1});
  lidar::LidarScene scene = known_scene();
  env.set_scene(0, scene);
  const Frame f = env.render_frame(0);
  using Rgb = std::array<int, 3>;
  const Rgb agent{0x00, 0x68, 0xff}, unsafe{0xff, 0x00, 0x00}, goal{0x2f, 0xdd, 0x00},
      obstacle{0x8a, 0x00, 0x00}, white{0xff, 0xff, 0xff};
  for (const float dx : {-0.035f, 0.035f}) {
    EXPECT_EQ(pixel_at(f, 1.5f, 0.5f + dx, 0.5f), agent) << dx;
    EXPECT_EQ(pixel_at(f, 1.5f, 1.0f + dx, 1.0f), agent) << dx;
  }
  EXPECT_EQ(pixel_at(f, 1.5f, 0.3f, 1.2f), goal);
  EXPECT_EQ(pixel_at(f, 1.5f, 1.2f, 0.3f), goal);
  EXPECT_EQ(pixel_at(f, 1.5f, 0.8f, 0.2f), obstacle);
  EXPECT_EQ(pixel_at(f, 1.5f, 0.1f, 0.1f), white);
  EXPECT_EQ(pixel_at(f, 1.5f, 1.45f, 1.45f), white);
  // Just outside an agent's disc (radius 0.05) the background shows again.
  EXPECT_EQ(pixel_at(f, 1.5f, 1.0f, 1.07f), white);
  // The PNG of the frame reads back pixel for pixel.
  const std::string png = ::testing::TempDir() + "/render_test_places.png";
  write_png(f, png);
  const Frame back = read_png(png);
  EXPECT_EQ(back.width, f.width);
  EXPECT_EQ(back.height, f.height);
  EXPECT_TRUE(back.rgb == f.rgb);
  std::remove(png.c_str());
  EXPECT_THROW(read_png(png), core::IoError);

  scene.agents = {0.5f, 0.5f, 0, 0, 0.53f, 0.5f, 0, 0};  // overlapping: both unsafe
  env.set_scene(0, scene);
  const Frame overlap = env.render_frame(0);
  EXPECT_EQ(pixel_at(overlap, 1.5f, 0.46f, 0.5f), unsafe);  // agent 0 only
  EXPECT_EQ(pixel_at(overlap, 1.5f, 0.57f, 0.5f), unsafe);  // agent 1 only
  EXPECT_EQ(pixel_at(overlap, 1.5f, 1.0f, 1.0f), white);    // where agent 1 was
}

TEST(Render, WritesAPngFrameAndAnMp4OfLidarSpreadWithEightAgents) {
  lidar::LidarConfig config;
  config.num_agents = 8;
  lidar::LidarSpread env(config, EnvBuildOptions{1, 1});
  core::GraphBatch g = env.reset({7});
  std::vector<Frame> frames;
  for (int t = 0; t < 64; ++t) {
    frames.push_back(env.render_frame(0));
    // Each agent heads for goal i at full thrust (a scripted, not a learned, policy).
    const auto pos = g.nodes[0].narrow(0, 0, 8).narrow(1, 0, 2);
    const auto goal = g.nodes[0].narrow(0, 8, 8).narrow(1, 0, 2);
    g = env.step((5.0 * (goal - pos)).clamp(-1, 1).unsqueeze(0)).graph;
  }
  const std::string png = "lidar_spread_8_agents.png";
  write_png(frames[0], png);
  const std::string bytes = read_file(png);
  ASSERT_GT(bytes.size(), 1000u);
  EXPECT_EQ(bytes.substr(1, 3), "PNG");

  if (!find_program("ffmpeg")) GTEST_SKIP() << "ffmpeg is not installed; PNG written, no MP4";
  const std::string mp4 = "lidar_spread_8_agents.mp4";
  std::remove(mp4.c_str());
  write_mp4(frames, mp4);
  const std::string video = read_file(mp4);
  ASSERT_GT(video.size(), 5000u);
  EXPECT_EQ(video.substr(4, 4), "ftyp");
}

TEST(Render, MpeUnsafeAgentsAreRedAndObstaclesAreDiscs) {
  mpe::MpeConfig config;
  config.num_agents = 2;
  config.num_obstacles = 1;
  config.obstacle_radius = 0.1;
  mpe::MpeTarget env(config, EnvBuildOptions{1, 1});
  mpe::MpeScene scene;
  scene.agents = {0.5f, 0.5f, 0, 0, 1.0f, 1.0f, 0, 0};
  scene.goals = {Eigen::Vector2f(0.3f, 1.2f), Eigen::Vector2f(1.2f, 0.3f)};
  scene.obstacles = {Eigen::Vector2f(1.0f, 0.3f)};
  env.set_scene(0, scene);
  const Frame safe = env.render_frame(0);
  EXPECT_GT(count_pixels(safe, 0x00, 0x68, 0xff), 100);  // agents
  EXPECT_GT(count_pixels(safe, 0x2f, 0xdd, 0x00), 100);  // goals
  // The disc of radius 0.1 at ~321 pixels per unit covers about pi 32^2 = 3200 pixels.
  const int disc = count_pixels(safe, 0x8a, 0x00, 0x00);
  EXPECT_GT(disc, 2500);
  EXPECT_LT(disc, 3600);
  EXPECT_EQ(count_pixels(safe, 0xff, 0x00, 0x00), 0);
  scene.agents = {0.5f, 0.5f, 0, 0, 1.0f, 0.35f, 0, 0};  // agent 1 inside the disc: unsafe
  env.set_scene(0, scene);
  const Frame unsafe = env.render_frame(0);
  EXPECT_GT(count_pixels(unsafe, 0xff, 0x00, 0x00), 100);
  EXPECT_GT(count_pixels(unsafe, 0x00, 0x68, 0xff), 100);
}

class MpeFrame : public ::testing::TestWithParam<std::string> {};

TEST_P(MpeFrame, WritesAPngFrameAfterTenScriptedSteps) {
  EnvRegistry registry("env");
  register_builtin_envs(registry);
  const EnvEntry& entry = registry.get(GetParam());
  core::Json config = entry.defaults();
  config["num_agents"] = 4;
  auto env = entry.make(config, EnvBuildOptions{1, 1});
  core::GraphBatch g = env->reset({11});
  const int64_t n = env->spec().num_agents;
  for (int t = 0; t < 10; ++t) {
    // Every agent heads for the first goal node (a scripted, not a learned, policy).
    const auto pos = g.nodes[0].narrow(0, 0, n).narrow(1, 0, 2);
    const auto goal = g.nodes[0].select(0, n).narrow(0, 0, 2);
    g = env->step((5.0 * (goal - pos)).clamp(-1, 1).unsqueeze(0)).graph;
  }
  const Frame frame = env->render_frame(0);
  EXPECT_GT(count_pixels(frame, 0x8a, 0x00, 0x00), 100);  // obstacles
  EXPECT_GT(count_pixels(frame, 0x2f, 0xdd, 0x00), 100);  // goals or landmarks
  EXPECT_GT(count_pixels(frame, 0x00, 0x68, 0xff) + count_pixels(frame, 0xff, 0x00, 0x00), 100);
  const std::string png = GetParam() + "_frame.png";
  write_png(frame, png);
  const std::string bytes = read_file(png);
  ASSERT_GT(bytes.size(), 1000u);
  EXPECT_EQ(bytes.substr(1, 3), "PNG");
}

INSTANTIATE_TEST_SUITE_P(MpeEnvs, MpeFrame,
                         ::testing::Values("MPETarget", "MPESpread", "MPEFormation", "MPELine",
                                           "MPECorridor", "MPEConnectSpread"),
                         [](const auto& info) { return info.param; });

// One PNG frame of each contact env after 10 random steps: Transport_frame.png,
// ReverseTransport_frame.png and Wheel_frame.png in the build folder.
TEST(Render, WritesAPngFrameOfEachContactEnv) {
  std::vector<std::pair<std::string, std::unique_ptr<VecEnv>>> envs;
  envs.emplace_back("Transport", std::make_unique<contact::Transport>(contact::TransportConfig{},
                                                                      EnvBuildOptions{}));
  envs.emplace_back("ReverseTransport", std::make_unique<contact::ReverseTransport>(
                                            contact::ReverseTransportConfig{}, EnvBuildOptions{}));
  envs.emplace_back("Wheel",
                    std::make_unique<contact::Wheel>(contact::WheelConfig{}, EnvBuildOptions{}));
  torch::manual_seed(0);
  for (auto& [name, env] : envs) {
    env->reset({3});
    for (int t = 0; t < 10; ++t) env->step(torch::rand({1, env->spec().num_agents, 2}) * 2 - 1);
    const Frame frame = env->render_frame(0);
    // Agents are blue when safe and red when not; there are at least 3 discs' worth of either.
    EXPECT_GT(count_pixels(frame, 0x00, 0x68, 0xff) + count_pixels(frame, 0xff, 0x00, 0x00), 30)
        << name;
    EXPECT_GT(count_pixels(frame, 0x2f, 0xdd, 0x00), 5) << name;  // the goal
    const std::string png = name + "_frame.png";
    write_png(frame, png);
    const std::string bytes = read_file(png);
    ASSERT_GT(bytes.size(), 1000u) << name;
    EXPECT_EQ(bytes.substr(1, 3), "PNG") << name;
  }
}

TEST(Render, MissingFfmpegIsAClearError) {
  Frame f;
  f.width = f.height = 4;
  f.rgb.assign(4 * 4 * 3, 0);
  VideoOptions options;
  options.ffmpeg = "smarl-no-such-ffmpeg";
  try {
    write_mp4({f}, "never.mp4", options);
    FAIL() << "expected an IoError";
  } catch (const core::IoError& e) {
    EXPECT_NE(std::string(e.what()).find("ffmpeg not found"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace smarl::envs
