#include "envs/contact/wheel.h"

#include <algorithm>
#include <cmath>
#include <sstream>

#include "core/errors.h"
#include "envs/contact/agent_bodies.h"
#include "envs/contact/contact_render.h"
#include "envs/node_goal_sampler.h"

namespace smarl::envs::contact {

namespace {
constexpr float kPi = static_cast<float>(M_PI);
constexpr float kDegree = kPi / 180.0f;
constexpr int kNumCosts = 2;
constexpr float kWallThickness = 0.1f;
constexpr int kMaxResets = 10000;

// Distance from q to the bar's centre line (a segment of half length L through the origin).
float bar_distance(float angle, const Eigen::Vector2f& q) {
  const Eigen::Vector2f u(std::cos(angle), std::sin(angle));
  const float t = std::clamp(q.dot(u), -WheelTask::kBarHalfLength, WheelTask::kBarHalfLength);
  return (q - t * u).norm();
}
}  // namespace

WheelTask::WheelTask(const WheelConfig& config) : config_(config) {
  const ContactPhysics& p = config_.physics;
  BodyMaterial bar;
  bar.mass = static_cast<float>(config_.bar_mass);
  bar.angular_damping = static_cast<float>(config_.bar_damping);
  // A thin rod's m l^2 / 12 about the hinge (5 for the defaults), as the reference's Line.
  bar.inertia = bar.mass * (2.0f * kBarHalfLength) * (2.0f * kBarHalfLength) / 12.0f;
  bar.friction = static_cast<float>(p.friction);
  bar.restitution = static_cast<float>(p.restitution);
  bar_ =
      world_.add_box(Eigen::Vector2f(kBarHalfLength, 0.5f * static_cast<float>(config_.bar_width)),
                     Motion::kPinned, bar);
  world_.set_max_angular_speed(bar_, static_cast<float>(config_.max_angular_speed));
  agents_ = add_agent_discs(world_, p, config_.num_agents, kAgentRadius);
  world_.set_solver_stopping(solver_stopping(config_.physics));
  world_.add_arena_walls(kArenaHalf, kWallThickness);
  contact_forces_.assign(config_.num_agents, Eigen::Vector2f::Zero());
}

void WheelTask::reset(core::Rng& rng) {
  const float gap = static_cast<float>(config_.physics.collision_gap);
  WheelScene s;
  s.angle = uniform_float(rng, -kPi, kPi);
  s.angular_velocity = uniform_float(rng, -0.05f, 0.05f);
  // Agents by the reference's sampler, 2 r + 2 gap apart (no episode starts unsafe), and redrawn
  // while one overlaps the bar (the reference lets them start inside it; rigid contact would
  // throw them out).
  NodeGoalSampling sampling;
  sampling.num = config_.num_agents;
  sampling.side_x = sampling.side_y = 0.99f * 2.0f * kArenaHalf;
  sampling.min_dist = 2.0f * kAgentRadius + 2.0f * gap;
  const float clearance = kAgentRadius + 0.5f * static_cast<float>(config_.bar_width) + 2.0f * gap;
  for (int attempt = 0;; ++attempt) {
    SMARL_CHECK(attempt < kMaxResets, "Wheel: cannot place the agents clear of the bar");
    const NodesAndGoals placed = sample_nodes_and_goals(rng, sampling, {});
    s.agents.clear();
    bool clear = true;
    for (const auto& q : placed.nodes) {
      s.agents.push_back(q - Eigen::Vector2f(kArenaHalf, kArenaHalf));
      clear = clear && bar_distance(s.angle, s.agents.back()) > clearance;
    }
    if (clear) break;
  }
  for (int i = 0; i < config_.num_agents; ++i) {
    const float vx = uniform_float(rng, -0.01f, 0.01f);
    const float vy = uniform_float(rng, -0.01f, 0.01f);
    s.agent_velocities.emplace_back(vx, vy);
  }
  s.goal = uniform_float(rng, -kPi, kPi);
  // The avoid angle: of 8 candidates, the one nearest the goal that is more than 16 degrees from
  // the goal and from the bar, and less than 90 degrees from the goal; candidate 0 if none (Q16).
  float candidates[8];
  for (float& c : candidates) c = uniform_float(rng, -kPi, kPi);
  const float pad = kSectorHalfWidth + kDegree;
  s.avoid = candidates[0];
  float best = INFINITY;
  for (float c : candidates) {
    const float to_goal = std::abs(angle_diff(c, s.goal));
    const bool valid =
        to_goal > pad && to_goal < 0.5f * kPi && std::abs(angle_diff(c, s.angle)) > pad;
    if (valid && to_goal < best) {
      best = to_goal;
      s.avoid = c;
    }
  }
  set_scene(s);
}

void WheelTask::set_scene(const WheelScene& s) {
  SMARL_CHECK(static_cast<int>(s.agents.size()) == config_.num_agents &&
                  s.agent_velocities.size() == s.agents.size(),
              "scene needs " << config_.num_agents << " agents and velocities");
  world_.restart();
  BodyState bar;
  bar.angle = s.angle;
  bar.angular_velocity = s.angular_velocity;
  world_.set_state(bar_, bar);
  set_agent_states(world_, agents_, s.agents, s.agent_velocities);
  goal_ = s.goal;
  avoid_ = s.avoid;
  contact_forces_.assign(config_.num_agents, Eigen::Vector2f::Zero());
}

WheelScene WheelTask::scene() const {
  WheelScene s;
  const BodyState bar = world_.state(bar_);
  s.angle = bar.angle;
  s.angular_velocity = bar.angular_velocity;
  s.goal = goal_;
  s.avoid = avoid_;
  append_agent_states(world_, agents_, &s.agents, &s.agent_velocities);
  return s;
}

float WheelTask::reward() const {
  const float dg = angle_diff(world_.state(bar_).angle, goal_);
  const float e = 0.1f * dg / kPi;
  return -0.5f * e * e - 0.005f * (std::abs(dg) > kGoalTolerance ? 1.0f : 0.0f);
}

bool WheelTask::at_goal() const {
  return !(std::abs(angle_diff(world_.state(bar_).angle, goal_)) > kGoalTolerance);
}

void WheelTask::write_cost(float* cost) const {
  const WheelScene s = scene();
  const float gap = static_cast<float>(config_.physics.collision_gap);
  const float h_sector = (kSectorHalfWidth - std::abs(angle_diff(s.angle, avoid_))) / kPi;
  for (int i = 0; i < config_.num_agents; ++i) {
    const float h_agent = 2.0f * kAgentRadius + gap - nearest_other(s.agents, i);
    cost[i * kNumCosts] = cost_margin(h_agent);
    cost[i * kNumCosts + 1] = cost_margin(h_sector);
  }
}

void WheelTask::step(const float* action) {
  world_.step_with_forces(agents_, action, kForceScale, static_cast<float>(config_.step_time),
                          config_.substeps);
  for (int i = 0; i < config_.num_agents; ++i)
    contact_forces_[i] = world_.contact_force(agents_[i], bar_);
}

void WheelTask::write_graph(const GraphRows& rows) const {
  const WheelScene s = scene();
  const float dg = angle_diff(s.angle, goal_), dobs = angle_diff(s.angle, avoid_);
  for (int i = 0; i < config_.num_agents; ++i) {
    float* x = rows.nodes + static_cast<size_t>(i) * kNodeDim;
    const float values[kNodeDim] = {s.agents[i].x(),
                                    s.agents[i].y(),
                                    s.agent_velocities[i].x(),
                                    s.agent_velocities[i].y(),
                                    std::sin(s.angle),
                                    std::cos(s.angle),
                                    s.angular_velocity,
                                    contact_forces_[i].x(),
                                    contact_forces_[i].y(),
                                    std::sin(dg),
                                    std::cos(dg),
                                    std::sin(dobs),
                                    std::cos(dobs)};
    std::copy(values, values + kNodeDim, x);
  }
  write_agent_slots(s.agents, s.agent_velocities, config_.num_agents - 1, rows);
}

RenderScene WheelTask::render() const {
  const WheelScene s = scene();
  const int n = config_.num_agents;
  std::vector<float> cost(static_cast<size_t>(n) * kNumCosts);
  write_cost(cost.data());
  RenderScene scene;
  const Eigen::Vector2f origin = Eigen::Vector2f::Zero();
  scene.polygons.push_back(
      {wedge(origin, 2.0f * kArenaHalf, avoid_ - kSectorHalfWidth, avoid_ + kSectorHalfWidth),
       {kObstacleColor.r, 0, 0, 0.3}});
  const float w = 0.5f * static_cast<float>(config_.bar_width);
  const Eigen::Vector2f u(std::cos(s.angle), std::sin(s.angle));
  // The positive half (the one that must avoid the sector) brown, the other grey.
  scene.polygons.push_back(
      {box_corners(0.5f * kBarHalfLength * u, Eigen::Vector2f(0.5f * kBarHalfLength, w), s.angle),
       tab10(5)});
  scene.polygons.push_back(
      {box_corners(-0.5f * kBarHalfLength * u, Eigen::Vector2f(0.5f * kBarHalfLength, w), s.angle),
       tab10(7)});
  scene.segments.push_back(
      {origin,
       1.1f * kBarHalfLength * Eigen::Vector2f(std::cos(goal_), std::sin(goal_)),
       {kGoalColor.r, kGoalColor.g, kGoalColor.b, 1.0}});
  scene.discs.push_back({1.1f * kBarHalfLength * Eigen::Vector2f(std::cos(goal_), std::sin(goal_)),
                         0.025f, kGoalColor, ""});
  scene.points.push_back({origin, {0, 0, 0, 1}});
  std::vector<int> unsafe;
  float max_agent = -1.0f, max_sector = -1.0f;
  for (int i = 0; i < n; ++i) {
    const bool is_unsafe = cost[i * 2] > 0.0f || cost[i * 2 + 1] > 0.0f;
    if (is_unsafe) unsafe.push_back(i);
    max_agent = std::max(max_agent, cost[i * 2]);
    max_sector = std::max(max_sector, cost[i * 2 + 1]);
    scene.discs.push_back(
        {s.agents[i], kAgentRadius, is_unsafe ? kUnsafeAgentColor : kAgentColor, ""});
  }
  std::ostringstream left;
  left.precision(3);
  left << "max h: agent " << max_agent << ", sector " << max_sector << "  dist_goal "
       << angle_diff(s.angle, goal_) << "  omega " << s.angular_velocity;
  scene.text_top_left = left.str();
  scene.text_top_right = unsafe_agents_text(unsafe);
  shift_scene(scene, 1.02f * kArenaHalf);
  return scene;
}

namespace {
EnvSpec wheel_spec(const WheelConfig& c) {
  EnvSpec spec;
  spec.id = "Wheel";
  spec.num_agents = c.num_agents;
  spec.num_nodes = c.num_agents;
  spec.num_slots = c.num_agents - 1;
  spec.node_dim = WheelTask::kNodeDim;
  spec.edge_dim = kEdgeDim;
  spec.action_dim = kActionDim;
  spec.num_costs = kNumCosts;
  spec.max_steps = c.max_steps;
  spec.dt = 0.03f;                                              // spec Q10
  spec.cost_names = {"agent collisions", "sector collisions"};  // the reference names one (Q14)
  return spec;
}
}  // namespace

Wheel::Wheel(const WheelConfig& config, const EnvBuildOptions& options)
    : ContactVecEnv(
          wheel_spec(config),
          std::vector<int64_t>(config.num_agents, static_cast<int64_t>(core::NodeType::kAgent)),
          [config] { return std::make_unique<WheelTask>(config); }, options) {}

}  // namespace smarl::envs::contact
