#include "envs/contact/reverse_transport.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <numeric>
#include <sstream>

#include "envs/contact/agent_bodies.h"
#include "envs/contact/contact_render.h"
#include "envs/node_goal_sampler.h"

namespace smarl::envs::contact {

namespace {
constexpr float kPi = static_cast<float>(M_PI);
constexpr int kNumCosts = 2;
constexpr float kWallThickness = 0.1f;
constexpr float kViewHalf = 0.85f;  // the reference draws +-1.01 x 0.8
}  // namespace

ReverseTransportTask::ReverseTransportTask(const ReverseTransportConfig& config) : config_(config) {
  BodyMaterial box;
  box.mass = static_cast<float>(config_.box_mass);
  box.linear_damping = static_cast<float>(config_.box_damping);
  box.friction = static_cast<float>(config_.physics.friction);
  box.restitution = static_cast<float>(config_.physics.restitution);
  // Not rotatable, as the reference's package.
  box_ =
      world_.add_hollow_box(Eigen::Vector2f(kBoxInnerHalf, kBoxInnerHalf),
                            static_cast<float>(config_.wall_thickness), Motion::kTranslating, box);
  agents_ = add_agent_discs(world_, config_.physics, config_.num_agents, kAgentRadius);
  world_.set_solver_stopping(solver_stopping(config_.physics));
  world_.add_arena_walls(kArenaHalf, kWallThickness);
}

void ReverseTransportTask::reset(core::Rng& rng) {
  // Draw order: box, agents, agent velocities, goal, obstacles (the reference's key split).
  const float rho = 0.98f * (0.8f - kBoxInnerHalf);  // 0.49
  const float psi = uniform_float(rng, 0.0f, 2.0f * kPi);
  ReverseTransportScene s;
  s.box = rho * Eigen::Vector2f(std::cos(psi), std::sin(psi));
  NodeGoalSampling sampling;
  sampling.num = config_.num_agents;
  sampling.side_x = sampling.side_y = 0.4f * 2.0f * kBoxInnerHalf;  // 0.24
  // The reference's 2 r, widened by twice the collision gap so that no episode starts unsafe.
  sampling.min_dist =
      2.0f * kAgentRadius + 2.0f * static_cast<float>(config_.physics.collision_gap);
  const NodesAndGoals placed = sample_nodes_and_goals(rng, sampling, {});
  for (const auto& q : placed.nodes) {
    s.agents.push_back(q - Eigen::Vector2f(0.2f, 0.2f) + s.box);  // [box - 0.2, box + 0.04] (Q12)
  }
  for (int i = 0; i < config_.num_agents; ++i) {
    const float vx = uniform_float(rng, -0.01f, 0.01f);
    const float vy = uniform_float(rng, -0.01f, 0.01f);
    s.agent_velocities.emplace_back(vx, vy);
  }
  const float psi_goal = psi + kPi + uniform_float(rng, -kPi / 6.0f, kPi / 6.0f);
  s.goal = rho * Eigen::Vector2f(std::cos(psi_goal), std::sin(psi_goal));
  const float obstacle_rho = rho - 1.5f * kObstacleRadius;  // 0.265
  for (int k = 0; k < kNumObstacles; ++k) {
    const float a = uniform_float(rng, 0.0f, 2.0f * kPi);
    s.obstacles.push_back(obstacle_rho * Eigen::Vector2f(std::cos(a), std::sin(a)));
  }
  set_scene(s);
}

void ReverseTransportTask::set_scene(const ReverseTransportScene& s) {
  SMARL_CHECK(static_cast<int>(s.agents.size()) == config_.num_agents &&
                  s.agent_velocities.size() == s.agents.size(),
              "scene needs " << config_.num_agents << " agents and velocities");
  SMARL_CHECK(static_cast<int>(s.obstacles.size()) == kNumObstacles, "scene needs 3 obstacles");
  world_.restart();
  BodyState box;
  box.position = s.box;
  box.velocity = s.box_velocity;
  world_.set_state(box_, box);
  set_agent_states(world_, agents_, s.agents, s.agent_velocities);
  goal_ = s.goal;
  obstacles_ = s.obstacles;
}

ReverseTransportScene ReverseTransportTask::scene() const {
  ReverseTransportScene s;
  const BodyState box = world_.state(box_);
  s.box = box.position;
  s.box_velocity = box.velocity;
  s.goal = goal_;
  append_agent_states(world_, agents_, &s.agents, &s.agent_velocities);
  s.obstacles = obstacles_;
  return s;
}

float ReverseTransportTask::reward() const {
  return box_goal_reward(distance(goal_, world_.state(box_).position), kDist2Goal);
}

bool ReverseTransportTask::at_goal() const {
  return !(distance(goal_, world_.state(box_).position) > kDist2Goal);
}

void ReverseTransportTask::write_cost(float* cost) const {
  const ReverseTransportScene s = scene();
  const float gap = static_cast<float>(config_.physics.collision_gap);
  float nearest_obstacle = INFINITY;
  for (const auto& o : obstacles_)
    nearest_obstacle = std::min(nearest_obstacle, distance(s.box, o));
  const float h_box = 2.0f * (kObstacleRadius - nearest_obstacle);
  for (int i = 0; i < config_.num_agents; ++i) {
    const float h_agent = 4.0f * (2.0f * kAgentRadius + gap - nearest_other(s.agents, i));
    cost[i * kNumCosts] = cost_margin(h_agent);
    cost[i * kNumCosts + 1] = cost_margin(h_box);
  }
}

void ReverseTransportTask::step(const float* action) {
  world_.step_with_forces(agents_, action, kForceScale, static_cast<float>(config_.step_time),
                          config_.substeps);
}

void ReverseTransportTask::write_graph(const GraphRows& rows) const {
  const ReverseTransportScene s = scene();
  const int n = config_.num_agents;
  // Obstacles sorted by distance from the box (spec §9: d = sqrt(|o - box|^2 + 1e-6)).
  std::array<float, kNumObstacles> d{};
  std::array<int, kNumObstacles> order{};
  for (int k = 0; k < kNumObstacles; ++k) {
    const Eigen::Vector2f r = obstacles_[k] - s.box;
    d[k] = std::sqrt(r.x() * r.x() + r.y() * r.y() + 1e-6f);
  }
  std::iota(order.begin(), order.end(), 0);
  std::stable_sort(order.begin(), order.end(), [&](int a, int b) { return d[a] < d[b]; });
  const float contact_reach =
      kBoxInnerHalf - kAgentRadius - static_cast<float>(config_.physics.collision_gap);
  for (int i = 0; i < n; ++i) {
    float* row = rows.nodes + static_cast<size_t>(i) * kNodeDim;
    const Eigen::Vector2f rel = s.agents[i] - s.box;
    const float values[11] = {
        s.agents[i].x(),
        s.agents[i].y(),
        s.agent_velocities[i].x(),
        s.agent_velocities[i].y(),
        s.box.x(),
        s.box.y(),
        s.box_velocity.x(),
        s.box_velocity.y(),
        s.goal.x() - s.box.x(),
        s.goal.y() - s.box.y(),
        std::max(std::abs(rel.x()), std::abs(rel.y())) >= contact_reach ? 1.0f : 0.0f};
    std::copy(values, values + 11, row);
    for (int m = 0; m < kNumObstacles; ++m) {
      const int k = order[m];
      row[11 + 2 * m] = (obstacles_[k].x() - s.box.x()) / d[k];
      row[12 + 2 * m] = (obstacles_[k].y() - s.box.y()) / d[k];
      row[17 + m] = d[k];
    }
  }
  write_agent_slots(s.agents, s.agent_velocities, n - 1, rows);
}

RenderScene ReverseTransportTask::render() const {
  const ReverseTransportScene s = scene();
  const int n = config_.num_agents;
  std::vector<float> cost(static_cast<size_t>(n) * kNumCosts);
  write_cost(cost.data());
  RenderScene scene;
  // The reference's red square of half-width 0.8.
  const auto frame = box_corners(Eigen::Vector2f::Zero(), Eigen::Vector2f(0.8f, 0.8f), 0.0f);
  for (int k = 0; k < 4; ++k) scene.segments.push_back({frame[k], frame[(k + 1) % 4], tab10(3)});
  for (const auto& o : obstacles_) {
    scene.discs.push_back({o, kObstacleRadius, {kObstacleColor.r, 0, 0, 0.7}, ""});
  }
  // The box: its 4 walls, and a line from its centre to the goal.
  const float t = static_cast<float>(config_.wall_thickness);
  const float mid = kBoxInnerHalf + 0.5f * t, outer = kBoxInnerHalf + t;
  const Eigen::Vector2f wall_centers[4] = {{mid, 0}, {-mid, 0}, {0, mid}, {0, -mid}};
  const Eigen::Vector2f wall_halves[4] = {
      {0.5f * t, outer}, {0.5f * t, outer}, {kBoxInnerHalf, 0.5f * t}, {kBoxInnerHalf, 0.5f * t}};
  for (int k = 0; k < 4; ++k) {
    scene.polygons.push_back(
        {box_corners(s.box + wall_centers[k], wall_halves[k], 0.0f), tab10(5)});
  }
  scene.segments.push_back({s.box, s.goal, kGoalEdgeColor});
  scene.points.push_back({s.box, tab10(5)});
  scene.discs.push_back({s.goal, 0.02f, kGoalColor, ""});
  std::vector<int> unsafe;
  float max_agent = -1.0f, max_obs = -1.0f;
  for (int i = 0; i < n; ++i) {
    const bool is_unsafe = cost[i * 2] > 0.0f || cost[i * 2 + 1] > 0.0f;
    if (is_unsafe) unsafe.push_back(i);
    max_agent = std::max(max_agent, cost[i * 2]);
    max_obs = std::max(max_obs, cost[i * 2 + 1]);
    scene.discs.push_back(
        {s.agents[i], kAgentRadius, is_unsafe ? kUnsafeAgentColor : kAgentColor, ""});
  }
  std::ostringstream left;
  left.precision(3);
  left << "max h: agent " << max_agent << ", obs " << max_obs << "  dist_goal "
       << distance(s.goal, s.box);
  scene.text_top_left = left.str();
  scene.text_top_right = unsafe_agents_text(unsafe);
  shift_scene(scene, kViewHalf);
  return scene;
}

namespace {
EnvSpec reverse_transport_spec(const ReverseTransportConfig& c) {
  EnvSpec spec;
  spec.id = "ReverseTransport";
  spec.num_agents = c.num_agents;
  spec.num_nodes = c.num_agents;
  spec.num_slots = c.num_agents - 1;
  spec.node_dim = ReverseTransportTask::kNodeDim;
  spec.edge_dim = kEdgeDim;
  spec.action_dim = kActionDim;
  spec.num_costs = kNumCosts;
  spec.max_steps = c.max_steps;
  spec.dt = 0.03f;  // what DGPPO's CBF term divides by, not the physical step (spec Q10)
  spec.cost_names = {"agent collisions", "obstacle collisions"};
  return spec;
}
}  // namespace

ReverseTransport::ReverseTransport(const ReverseTransportConfig& config,
                                   const EnvBuildOptions& options)
    : ContactVecEnv(
          reverse_transport_spec(config),
          std::vector<int64_t>(config.num_agents, static_cast<int64_t>(core::NodeType::kAgent)),
          [config] { return std::make_unique<ReverseTransportTask>(config); }, options) {}

}  // namespace smarl::envs::contact
