// Frames, PNG and MP4 output. Writes lidar_spread_8_agents.png and lidar_spread_8_agents.mp4 (a
// 64-step LidarSpread episode with 8 agents) and one frame of every MPE env (<id>_frame.png, e.g.
// MPESpread_frame.png) into the test's working directory, the build folder.
#include <gtest/gtest.h>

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

TEST(Render, UnsafeAgentsAreRedAndSafeOnesBlue) {
  lidar::LidarConfig config;
  config.num_agents = 2;
  config.num_obstacles = 1;
  lidar::LidarTarget env(config, EnvBuildOptions{1, 1});
  lidar::LidarScene scene;
  scene.agents = {0.5f, 0.5f, 0, 0, 1.0f, 1.0f, 0, 0};
  scene.goals = scene.targets = {Eigen::Vector2f(0.3f, 1.2f), Eigen::Vector2f(1.2f, 0.3f)};
  scene.obstacles = {Rectangle{Eigen::Vector2f(0.8f, 0.2f), 0.2f, 0.1f, 0.4f}};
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
