#include "envs/contact/transport.h"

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
constexpr int kNumCosts = 2;
constexpr float kWallThickness = 0.1f;
constexpr int kMaxDraws = 100000;  // per placed item; infeasible configs fail instead of hanging

// Node feature columns.
constexpr int kSizeCol = 7, kAgentCol = 8, kBoxCol = 9, kGoalCol = 10, kObstacleCol = 11;
}  // namespace

TransportTask::TransportTask(const TransportConfig& config) : config_(config) {
  const ContactPhysics& p = config_.physics;
  BodyMaterial box;
  box.mass = static_cast<float>(config_.box_mass);
  box.linear_damping = static_cast<float>(config_.box_damping);
  box.angular_damping = static_cast<float>(config_.box_angular_damping);
  box.friction = static_cast<float>(p.friction);
  box.restitution = static_cast<float>(p.restitution);
  const float half = 0.5f * static_cast<float>(config_.box_size);
  box_ = world_.add_box(Eigen::Vector2f(half, half), Motion::kFree, box);
  agents_ = add_agent_discs(world_, p, config_.num_agents, kAgentRadius);
  world_.set_solver_stopping(solver_stopping(config_.physics));
  world_.add_arena_walls(kArenaHalf, kWallThickness);
}

float TransportTask::box_distance(const TransportScene& s, const Eigen::Vector2f& q) const {
  const float half = 0.5f * static_cast<float>(config_.box_size);
  const Eigen::Vector2f r = q - s.box.position;
  const float c = std::cos(s.box.angle), sn = std::sin(s.box.angle);
  const float lx = std::abs(c * r.x() + sn * r.y()) - half;
  const float ly = std::abs(-sn * r.x() + c * r.y()) - half;
  const float ox = std::max(lx, 0.0f), oy = std::max(ly, 0.0f);
  return std::sqrt(ox * ox + oy * oy) + std::min(std::max(lx, ly), 0.0f);
}

void TransportTask::reset(core::Rng& rng) {
  const float half = 0.5f * static_cast<float>(config_.box_size);
  const float box_reach = std::sqrt(2.0f) * half;  // centre to corner
  const float ro = static_cast<float>(config_.obstacle_radius);
  const float gap = static_cast<float>(config_.physics.collision_gap);
  const float r = kAgentRadius;
  TransportScene s;
  const float psi = uniform_float(rng, 0.0f, 2.0f * kPi);
  s.box.position = kPlacementRadius * Eigen::Vector2f(std::cos(psi), std::sin(psi));
  s.box.angle = uniform_float(rng, -kPi / 4.0f, kPi / 4.0f);
  const float psi_goal = psi + kPi + uniform_float(rng, -kPi / 6.0f, kPi / 6.0f);
  s.goal = kPlacementRadius * Eigen::Vector2f(std::cos(psi_goal), std::sin(psi_goal));
  // Obstacles in the middle of the arena, clear of the box start (with room for agents around it)
  // and of the goal.
  for (int k = 0; k < config_.num_obstacles; ++k) {
    int draws = 0;
    for (;; ++draws) {
      SMARL_CHECK(draws < kMaxDraws, "Transport: cannot place obstacle " << k);
      const Eigen::Vector2f o(uniform_float(rng, -0.5f, 0.5f), uniform_float(rng, -0.5f, 0.5f));
      if (distance(o, s.box.position) > ro + box_reach + 2.0f * r + 0.05f &&
          distance(o, s.goal) > ro + box_reach + 0.02f) {
        s.obstacles.push_back(o);
        break;
      }
    }
  }
  // Agents around the box: outside it, clear of each other, of the walls and of the obstacles.
  const float spread = half + 0.3f;
  for (int i = 0; i < config_.num_agents; ++i) {
    int draws = 0;
    for (;; ++draws) {
      if (draws >= kMaxDraws) {
        throw core::ConfigError("env.num_agents", "Transport cannot place " +
                                                      std::to_string(config_.num_agents) +
                                                      " agents around the box; use fewer");
      }
      const Eigen::Vector2f p =
          s.box.position +
          Eigen::Vector2f(uniform_float(rng, -spread, spread), uniform_float(rng, -spread, spread));
      bool ok = box_distance(s, p) > r + 2.0f * gap && std::abs(p.x()) < kArenaHalf - r - gap &&
                std::abs(p.y()) < kArenaHalf - r - gap;
      for (const auto& q : s.agents) ok = ok && distance(p, q) > 2.0f * r + 2.0f * gap;
      for (const auto& o : s.obstacles) ok = ok && distance(p, o) > r + ro;
      if (ok) {
        s.agents.push_back(p);
        break;
      }
    }
  }
  s.agent_velocities.assign(config_.num_agents, Eigen::Vector2f::Zero());
  set_scene(s);
}

void TransportTask::set_scene(const TransportScene& s) {
  SMARL_CHECK(static_cast<int>(s.agents.size()) == config_.num_agents &&
                  s.agent_velocities.size() == s.agents.size(),
              "scene needs " << config_.num_agents << " agents and velocities");
  SMARL_CHECK(static_cast<int>(s.obstacles.size()) == config_.num_obstacles,
              "scene needs " << config_.num_obstacles << " obstacles");
  world_.restart();
  world_.set_state(box_, s.box);
  set_agent_states(world_, agents_, s.agents, s.agent_velocities);
  goal_ = s.goal;
  obstacles_ = s.obstacles;
}

TransportScene TransportTask::scene() const {
  TransportScene s;
  s.box = world_.state(box_);
  s.goal = goal_;
  append_agent_states(world_, agents_, &s.agents, &s.agent_velocities);
  s.obstacles = obstacles_;
  return s;
}

float TransportTask::reward() const {
  return box_goal_reward(distance(goal_, world_.state(box_).position), kDist2Goal);
}

bool TransportTask::at_goal() const {
  return !(distance(goal_, world_.state(box_).position) > kDist2Goal);
}

void TransportTask::write_cost(float* cost) const {
  const TransportScene s = scene();
  const float gap = static_cast<float>(config_.physics.collision_gap);
  const float ro = static_cast<float>(config_.obstacle_radius);
  float box_clearance = INFINITY;
  for (const auto& o : obstacles_) box_clearance = std::min(box_clearance, box_distance(s, o));
  for (int i = 0; i < config_.num_agents; ++i) {
    const float h_agent = 4.0f * (2.0f * kAgentRadius + gap - nearest_other(s.agents, i));
    float h_obs = -1.0f;  // no obstacles: always safe
    if (!obstacles_.empty()) {
      float nearest = INFINITY;
      for (const auto& o : obstacles_) nearest = std::min(nearest, distance(s.agents[i], o));
      h_obs = 2.0f * std::max(kAgentRadius + ro - nearest, ro - box_clearance);
    }
    cost[i * kNumCosts] = cost_margin(h_agent);
    cost[i * kNumCosts + 1] = cost_margin(h_obs);
  }
}

void TransportTask::step(const float* action) {
  world_.step_with_forces(agents_, action, kForceScale, static_cast<float>(config_.step_time),
                          config_.substeps);
}

void TransportTask::write_graph(const GraphRows& rows) const {
  const TransportScene s = scene();
  const int n = config_.num_agents, m = config_.num_obstacles;
  const int num_slots = n - 1 + 2 + m;
  const float ro = static_cast<float>(config_.obstacle_radius);
  auto row = [&](int node) { return rows.nodes + static_cast<size_t>(node) * kNodeDim; };
  for (int i = 0; i < n; ++i) {
    float* x = row(i);
    x[0] = s.agents[i].x();
    x[1] = s.agents[i].y();
    x[2] = s.agent_velocities[i].x();
    x[3] = s.agent_velocities[i].y();
    x[kSizeCol] = kAgentRadius;
    x[kAgentCol] = 1.0f;
  }
  float* box = row(n);
  box[0] = s.box.position.x();
  box[1] = s.box.position.y();
  box[2] = s.box.velocity.x();
  box[3] = s.box.velocity.y();
  box[4] = std::sin(s.box.angle);
  box[5] = std::cos(s.box.angle);
  box[6] = s.box.angular_velocity;
  box[kSizeCol] = 0.5f * static_cast<float>(config_.box_size);
  box[kBoxCol] = 1.0f;
  float* goal = row(n + 1);
  goal[0] = s.goal.x();
  goal[1] = s.goal.y();
  goal[kGoalCol] = 1.0f;
  for (int k = 0; k < m; ++k) {
    float* o = row(n + 2 + k);
    o[0] = s.obstacles[k].x();
    o[1] = s.obstacles[k].y();
    o[kSizeCol] = ro;
    o[kObstacleCol] = 1.0f;
  }
  write_agent_slots(s.agents, s.agent_velocities, num_slots, rows);
  for (int i = 0; i < n; ++i) {
    auto put = [&](int slot, int sender, const Eigen::Vector2f& p, const Eigen::Vector2f& v) {
      const size_t at = static_cast<size_t>(i) * num_slots + slot;
      rows.senders[at] = sender;
      rows.mask[at] = true;
      float* e = rows.edges + at * kEdgeDim;
      e[0] = s.agents[i].x() - p.x();
      e[1] = s.agents[i].y() - p.y();
      e[2] = s.agent_velocities[i].x() - v.x();
      e[3] = s.agent_velocities[i].y() - v.y();
    };
    put(n - 1, n, s.box.position, s.box.velocity);
    put(n, n + 1, s.goal, Eigen::Vector2f::Zero());
    for (int k = 0; k < m; ++k) put(n + 1 + k, n + 2 + k, s.obstacles[k], Eigen::Vector2f::Zero());
  }
}

RenderScene TransportTask::render() const {
  const TransportScene s = scene();
  const int n = config_.num_agents;
  std::vector<float> cost(static_cast<size_t>(n) * kNumCosts);
  write_cost(cost.data());
  RenderScene scene;
  const float ro = static_cast<float>(config_.obstacle_radius);
  const float half = 0.5f * static_cast<float>(config_.box_size);
  for (const auto& o : obstacles_)
    scene.discs.push_back({o, ro, {kObstacleColor.r, 0, 0, 0.7}, ""});
  // The goal: where the box centre should go, with the box's outline there.
  const auto target = box_corners(s.goal, Eigen::Vector2f(half, half), s.box.angle);
  for (int k = 0; k < 4; ++k)
    scene.segments.push_back({target[k], target[(k + 1) % 4], kGoalEdgeColor});
  scene.polygons.push_back(
      {box_corners(s.box.position, Eigen::Vector2f(half, half), s.box.angle), tab10(5)});
  scene.segments.push_back({s.box.position, s.goal, kGoalEdgeColor});
  scene.discs.push_back({s.goal, 0.02f, kGoalColor, ""});
  std::vector<int> unsafe;
  float max_agent = -1.0f, max_obs = -1.0f;
  for (int i = 0; i < n; ++i) {
    const bool is_unsafe = cost[i * 2] > 0.0f || cost[i * 2 + 1] > 0.0f;
    if (is_unsafe) unsafe.push_back(i);
    max_agent = std::max(max_agent, cost[i * 2]);
    max_obs = std::max(max_obs, cost[i * 2 + 1]);
    scene.discs.push_back({s.agents[i], kAgentRadius, is_unsafe ? kUnsafeAgentColor : kAgentColor,
                           std::to_string(i)});
  }
  std::ostringstream left;
  left.precision(3);
  left << "max h: agent " << max_agent << ", obs " << max_obs << "  dist_goal "
       << distance(s.goal, s.box.position);
  scene.text_top_left = left.str();
  scene.text_top_right = unsafe_agents_text(unsafe);
  shift_scene(scene, kArenaHalf);
  return scene;
}

namespace {
EnvSpec transport_spec(const TransportConfig& c) {
  EnvSpec spec;
  spec.id = "Transport";
  spec.num_agents = c.num_agents;
  spec.num_nodes = c.num_agents + 2 + c.num_obstacles;
  spec.num_slots = c.num_agents + 1 + c.num_obstacles;
  spec.node_dim = TransportTask::kNodeDim;
  spec.edge_dim = kEdgeDim;
  spec.action_dim = kActionDim;
  spec.num_costs = kNumCosts;
  spec.max_steps = c.max_steps;
  spec.dt = 0.03f;  // as the VMAS envs (spec Q10)
  spec.cost_names = {"agent collisions", "obstacle collisions"};
  return spec;
}

std::vector<int64_t> transport_node_types(const TransportConfig& c) {
  std::vector<int64_t> types(c.num_agents, static_cast<int64_t>(core::NodeType::kAgent));
  types.push_back(static_cast<int64_t>(core::NodeType::kObject));
  types.push_back(static_cast<int64_t>(core::NodeType::kGoal));
  types.insert(types.end(), c.num_obstacles, static_cast<int64_t>(core::NodeType::kObstacle));
  return types;
}
}  // namespace

Transport::Transport(const TransportConfig& config, const EnvBuildOptions& options)
    : ContactVecEnv(
          transport_spec(config), transport_node_types(config),
          [config] { return std::make_unique<TransportTask>(config); }, options) {}

}  // namespace smarl::envs::contact
