#include "envs/mpe/mpe_vec_env.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <sstream>

#include "core/errors.h"
#include "envs/batch_buffers.h"
#include "envs/neighbor_grid.h"
#include "envs/render.h"

namespace smarl::envs::mpe {

namespace {
constexpr int kStateDim = 4;
constexpr int kActionDim = 2;
constexpr int kEdgeDim = 4;
constexpr int kNodeDim = kStateDim + 3;
constexpr int kObstacleCol = 4, kGoalCol = 5, kAgentCol = 6;
// Searches for the nearest agent or obstacle of a cost stop this far beyond the distance where the
// clipped cost saturates, so that rounding never changes a saturated value.
constexpr float kReachSlack = 1e-3f;
constexpr float kInf = std::numeric_limits<float>::infinity();

float norm2(float dx, float dy) { return std::sqrt(dx * dx + dy * dy); }
}  // namespace

struct MpeVecEnv::Instance {
  MpeScene scene;
  std::vector<Eigen::Vector2f> targets;  // reward points
  int steps = 0;
  NeighborGrid goal_grid, obstacle_grid;
  // Derived from the current state by observe().
  std::vector<Eigen::Vector2f> positions;  // [N]
  AgentNeighbours near;  // of positions; nearest_agent capped at agent_reach()
  std::vector<float> nearest_obstacle;  // [N] capped at obstacle_reach()
  std::vector<int> obstacle_index;      // [N * Ko] when obstacles are picked per agent
  std::vector<int> obstacle_count;      // [N]
  // Scratch.
  std::vector<Neighbor> found;
  std::vector<float> action;  // [N * 2]
};

namespace {
// Where each cost saturates at -1 (or at +1 for connectivity), plus the slack.
float agent_reach(const MpeParams& p) {
  float reach = 2.0f * p.car_radius + 0.5f;
  if (p.connect_radius > 0.0f) reach = std::max(reach, p.connect_radius + 0.5f);
  return reach + kReachSlack;
}
float obstacle_reach(const MpeParams& p) {
  return p.car_radius + p.obstacle_radius + 0.5f + kReachSlack;
}
}  // namespace

MpeVecEnv::MpeVecEnv(std::string id, std::unique_ptr<MpeTask> task, const MpeParams& params,
                     const EnvBuildOptions& options)
    : params_(params), task_(std::move(task)), pool_(options.num_threads) {
  SMARL_CHECK(options.num_envs >= 1, "num_envs must be >= 1, got " << options.num_envs);
  const int n = params_.num_agents;
  num_goals_ = task_->num_goals(params_);
  layout_ = NeighbourhoodLayout(
      neighbourhood_config(params_, num_goals_, task_->goal_slots(), agent_reach(params_)));
  obstacle_slots_ = std::min(params_.num_obstacles, params_.max_neighbors);
  const bool connect = params_.connect_radius > 0.0f;

  spec_.id = std::move(id);
  spec_.num_agents = n;
  spec_.num_nodes = n + num_goals_ + params_.num_obstacles;
  spec_.num_slots = layout_.agent_slots() + layout_.goal_slots() + obstacle_slots_;
  spec_.node_dim = kNodeDim;
  spec_.edge_dim = kEdgeDim;
  spec_.action_dim = kActionDim;
  spec_.num_costs = connect ? 3 : 2;
  spec_.max_steps = params_.max_steps;
  spec_.dt = params_.dt;
  spec_.cost_names = {"agent collisions", "obs collisions"};
  if (connect) spec_.cost_names.push_back("connectivity");
  // Dynamics (clip to [0, A] x [0, y_limit], |v| <= max_speed), neighbour and obstacle slots
  // (nearest first) and the costs commute with the rotation about the centre of a square arena.
  if (params_.y_limit == params_.area_size && task_->rotation_symmetric(params_)) {
    // Without absolute positions the node position columns are 0, which the rotation about 0 keeps.
    const float centre = params_.absolute_positions ? params_.area_size / 2 : 0.0f;
    spec_.point_reflection = core::GraphReflection::point_about(centre, 2, spec_.node_dim,
                                                                spec_.edge_dim, spec_.action_dim);
  }

  node_type_row_.assign(spec_.num_nodes, static_cast<int64_t>(core::NodeType::kObstacle));
  std::fill(node_type_row_.begin(), node_type_row_.begin() + n,
            static_cast<int64_t>(core::NodeType::kAgent));
  std::fill(node_type_row_.begin() + n, node_type_row_.begin() + n + num_goals_,
            static_cast<int64_t>(task_->goal_type()));

  // Until reset, every env holds a placeholder scene with every point at the origin, so that
  // cost(), graph() and render_frame() are defined.
  envs_.resize(options.num_envs);
  for (auto& env : envs_) {
    env = std::make_unique<Instance>();
    env->action.resize(static_cast<size_t>(n) * kActionDim);
    env->scene.agents.assign(static_cast<size_t>(n) * kStateDim, 0.0f);
    env->scene.goals.assign(num_goals_, Eigen::Vector2f::Zero());
    env->scene.obstacles.assign(params_.num_obstacles, Eigen::Vector2f::Zero());
    set_static(*env);
    observe(*env);
  }
}

MpeVecEnv::~MpeVecEnv() = default;

void MpeVecEnv::set_static(Instance& env) const {
  env.targets = task_->targets(env.scene.goals, params_);
  const float cell = std::max(params_.comm_radius, 0.1f);
  env.goal_grid.build(env.scene.goals, cell);
  env.obstacle_grid.build(env.scene.obstacles, cell);
}

void MpeVecEnv::observe(Instance& env) const {
  const int n = params_.num_agents, n_obs = params_.num_obstacles;
  env.positions.resize(n);
  for (int i = 0; i < n; ++i) {
    env.positions[i] =
        Eigen::Vector2f(env.scene.agents[i * kStateDim], env.scene.agents[i * kStateDim + 1]);
  }
  layout_.update(env.positions, env.goal_grid, env.near);
  const float o_reach = obstacle_reach(params_);
  env.nearest_obstacle.assign(n, o_reach);
  if (n_obs > 0) {
    for (int i = 0; i < n; ++i) {
      env.obstacle_grid.k_nearest(env.positions[i], 1, o_reach, -1, env.found);
      if (!env.found.empty()) env.nearest_obstacle[i] = env.found[0].distance;
    }
  }
  if (obstacle_slots_ < n_obs) {
    const float visible = params_.obstacles_always_visible ? kInf : params_.comm_radius;
    env.obstacle_index.assign(static_cast<size_t>(n) * obstacle_slots_, -1);
    env.obstacle_count.assign(n, 0);
    for (int i = 0; i < n; ++i) {
      env.obstacle_grid.k_nearest(env.positions[i], obstacle_slots_, visible, -1, env.found);
      env.obstacle_count[i] = static_cast<int>(env.found.size());
      for (size_t t = 0; t < env.found.size(); ++t) {
        env.obstacle_index[i * obstacle_slots_ + t] = env.found[t].index;
      }
    }
  }
}

float MpeVecEnv::reward_of(Instance& env) const {
  return goal_reward(task_->goal_reward(), env.targets, env.positions, env.near.agent_grid,
                     env.action.data(), params_.dist2goal, env.found);
}

void MpeVecEnv::write_cost(const Instance& env, float* cost) const {
  const int n = params_.num_agents, h = spec_.num_costs;
  const float r = params_.car_radius;
  // The reference's margin (spec §0): safe values in [-1, -0.5], unsafe from +0.5.
  auto margin = [&](float raw) {
    const float c = std::max(raw <= 0.0f ? raw - 0.5f : raw + 0.5f, -1.0f);
    return params_.clip_cost_above ? std::min(c, 1.0f) : c;
  };
  float h_conn = 0.0f;
  if (h == 3) {
    float widest = -kInf;
    for (int i = 0; i < n; ++i) widest = std::max(widest, env.near.nearest_agent[i]);
    h_conn = widest - params_.connect_radius;
  }
  for (int i = 0; i < n; ++i) {
    const float h_agent = 2.0f * r - env.near.nearest_agent[i];
    // Without obstacles the reference's value is 0 (-0.5 after the margin).
    const float h_obs =
        params_.num_obstacles > 0 ? r + params_.obstacle_radius - env.nearest_obstacle[i] : 0.0f;
    cost[i * h] = margin(h_agent);
    cost[i * h + 1] = margin(h_obs);
    if (h == 3) cost[i * h + 2] = margin(h_conn);
  }
}

void MpeVecEnv::write_graph(const Instance& env, const GraphRows& rows) const {
  const int n = params_.num_agents, g = num_goals_, n_obs = params_.num_obstacles;
  const int f = kNodeDim, K = spec_.num_slots;
  const auto& agents = env.scene.agents;
  // Nodes.
  std::fill(rows.nodes, rows.nodes + static_cast<size_t>(spec_.num_nodes) * f, 0.0f);
  for (int i = 0; i < n; ++i) {
    float* row = rows.nodes + static_cast<size_t>(i) * f;
    std::copy(&agents[i * kStateDim], &agents[i * kStateDim] + kStateDim, row);
    row[kAgentCol] = 1.0f;
  }
  for (int j = 0; j < g; ++j) {
    float* row = rows.nodes + static_cast<size_t>(n + j) * f;
    row[0] = env.scene.goals[j].x();
    row[1] = env.scene.goals[j].y();
    row[kGoalCol] = 1.0f;
  }
  for (int k = 0; k < n_obs; ++k) {
    float* row = rows.nodes + static_cast<size_t>(n + g + k) * f;
    row[0] = env.scene.obstacles[k].x();
    row[1] = env.scene.obstacles[k].y();
    row[kObstacleCol] = 1.0f;
  }
  if (!params_.absolute_positions) clear_node_positions(rows, spec_.num_nodes, f);
  // Slots.
  std::fill(rows.edges, rows.edges + static_cast<size_t>(n) * K * kEdgeDim, 0.0f);
  for (int i = 0; i < n; ++i) {
    const float* xi = &agents[i * kStateDim];
    int64_t* senders = rows.senders + static_cast<size_t>(i) * K;
    bool* mask = rows.mask + static_cast<size_t>(i) * K;
    float* edges = rows.edges + static_cast<size_t>(i) * K * kEdgeDim;
    // The agent state is the edge feature of every MPE task.
    static_assert(kStateDim == kEdgeDim, "the slot writer reads 4 features per agent");
    int slot = layout_.write_agent_and_goal_slots(env.near, i, agents.data(), env.scene.goals, n,
                                                  senders, mask, edges);
    for (int t = 0; t < obstacle_slots_; ++t, ++slot) {
      bool valid;
      int k;
      if (obstacle_slots_ == n_obs) {
        k = t;
        const Eigen::Vector2f& o = env.scene.obstacles[k];
        valid = params_.obstacles_always_visible ||
                norm2(xi[0] - o.x(), xi[1] - o.y()) < params_.comm_radius;
      } else {
        valid = t < env.obstacle_count[i];
        k = valid ? env.obstacle_index[i * obstacle_slots_ + t] : -1;
      }
      senders[slot] = k >= 0 ? n + g + k : i;
      mask[slot] = valid;
      if (valid) {  // [p_i - o, v_i]
        float* e = &edges[slot * kEdgeDim];
        e[0] = xi[0] - env.scene.obstacles[k].x();
        e[1] = xi[1] - env.scene.obstacles[k].y();
        e[2] = xi[2];
        e[3] = xi[3];
      }
    }
  }
}

core::GraphBatch MpeVecEnv::graph() const {
  return fill_graph_batch(pool_, spec_, num_envs(), node_type_row_,
                          [&](int64_t b, const GraphRows& rows) { write_graph(*envs_[b], rows); });
}

core::GraphBatch MpeVecEnv::reset(const std::vector<uint64_t>& seeds) {
  reset_envs(pool_, seeds, num_envs(), [&](int64_t b, core::Rng& rng) {
    Instance& env = *envs_[b];
    env.scene = task_->reset(rng, params_);
    start_episode(env);
  });
  return graph();
}

void MpeVecEnv::set_scene(int env_index, const MpeScene& scene) {
  check_env_index(env_index, num_envs());
  const size_t n = params_.num_agents;
  SMARL_CHECK(scene.agents.size() == n * kStateDim,
              "scene.agents needs " << n * kStateDim << " values, got " << scene.agents.size());
  SMARL_CHECK(static_cast<int>(scene.goals.size()) == num_goals_,
              "scene.goals needs " << num_goals_ << " points, got " << scene.goals.size());
  SMARL_CHECK(static_cast<int>(scene.obstacles.size()) == params_.num_obstacles,
              "scene.obstacles needs " << params_.num_obstacles << " centres, got "
                                       << scene.obstacles.size());
  Instance& env = *envs_[env_index];
  env.scene = scene;
  start_episode(env);
}

void MpeVecEnv::start_episode(Instance& env) const {
  set_static(env);
  env.steps = 0;
  observe(env);
}

const MpeScene& MpeVecEnv::scene(int env_index) const {
  check_env_index(env_index, num_envs());
  return envs_[env_index]->scene;
}

const std::vector<Eigen::Vector2f>& MpeVecEnv::targets(int env_index) const {
  check_env_index(env_index, num_envs());
  return envs_[env_index]->targets;
}

StepResult MpeVecEnv::step(const torch::Tensor& actions) {
  const int n = params_.num_agents;
  const MpeParams& q = params_;
  return step_envs(pool_, spec_, num_envs(), actions, node_type_row_,
                   [&](int64_t b, const EnvStepRows& out) {
                     Instance& env = *envs_[b];
                     clip_actions(out.action, n * kActionDim, env.action.data());
                     // Reward and cost of the pre-step state (spec §0).
                     *out.reward = reward_of(env);
                     write_cost(env, out.cost);
                     // p' = p + v dt, v' = v + 10 u dt (old velocity in the position update),
                     // then the state clipped to x in [0, A], y in [0, y_limit], |vx|, |vy| <= 1
                     // (spec §7.1). No collisions.
                     for (int i = 0; i < n; ++i) {
                       float* x = &env.scene.agents[i * kStateDim];
                       const float* u = &env.action[i * kActionDim];
                       const float vx = x[2], vy = x[3];
                       x[0] = std::clamp(x[0] + vx * q.dt, 0.0f, q.area_size);
                       x[1] = std::clamp(x[1] + vy * q.dt, 0.0f, q.y_limit);
                       x[2] = std::clamp(vx + (q.accel_gain * u[0]) * q.dt, -q.max_speed,
                                         q.max_speed);
                       x[3] = std::clamp(vy + (q.accel_gain * u[1]) * q.dt, -q.max_speed,
                                         q.max_speed);
                     }
                     ++env.steps;
                     *out.done = env.steps >= q.max_steps;
                     observe(env);
                     write_graph(env, out.graph);
                   });
}

torch::Tensor MpeVecEnv::cost() const {
  return batch_costs(pool_, spec_, num_envs(),
                     [&](int64_t b, float* rows) { write_cost(*envs_[b], rows); });
}

torch::Tensor MpeVecEnv::goal_rate(GoalRadius radius) const {
  const float r = radius == GoalRadius::kReward ? params_.dist2goal : params_.car_radius;
  return batch_goal_rates(pool_, num_envs(), [&](int64_t b) {
    const Instance& env = *envs_[b];
    std::vector<Neighbor> scratch;
    return goal_share(task_->goal_reward(), env.targets, env.positions, env.near.agent_grid, r,
                      scratch);
  });
}

torch::Tensor MpeVecEnv::agent_goal_distance() const {
  if (task_->goal_reward() != GoalReward::kAssigned) return {};
  return batch_goal_distances(
      pool_, num_envs(), params_.num_agents,
      [&](int64_t b) -> const std::vector<Eigen::Vector2f>& { return envs_[b]->targets; },
      [&](int64_t b) -> const std::vector<Eigen::Vector2f>& { return envs_[b]->positions; });
}

torch::Tensor MpeVecEnv::agent_speed() const {
  return batch_agent_speeds(pool_, num_envs(), params_.num_agents, [&](int64_t b, int64_t i) {
    const float* state = &envs_[b]->scene.agents[i * kStateDim];  // [x, y, vx, vy]
    return std::hypot(state[2], state[3]);
  });
}

Frame MpeVecEnv::render_frame(int env_index) const {
  check_env_index(env_index, num_envs());
  const Instance& env = *envs_[env_index];
  const int n = params_.num_agents, h = spec_.num_costs, n_obs = params_.num_obstacles;
  std::vector<float> cost(static_cast<size_t>(n) * h);
  write_cost(env, cost.data());

  RenderScene scene;
  scene.area_size = params_.area_size;
  for (const auto& o : env.scene.obstacles) {
    scene.discs.push_back({o, params_.obstacle_radius, kObstacleColor, ""});
  }
  // Graph edges: green into goals, grey otherwise (as the reference's render_mpe).
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2f& p = env.positions[i];
    for (int t = 0; t < env.near.neighbor_count[i]; ++t) {
      scene.segments.push_back(
          {p, env.positions[env.near.neighbor_index[i * layout_.agent_slots() + t]], kEdgeColor});
    }
    for (int t = 0; t < layout_.goal_slots(); ++t) {
      scene.segments.push_back(
          {p, env.scene.goals[layout_.goal_in_slot(env.near, i, t)], kGoalEdgeColor});
    }
    if (obstacle_slots_ == n_obs) {
      for (const auto& o : env.scene.obstacles) {
        if (params_.obstacles_always_visible || (p - o).norm() < params_.comm_radius)
          scene.segments.push_back({p, o, kEdgeColor});
      }
    } else {
      for (int t = 0; t < env.obstacle_count[i]; ++t) {
        scene.segments.push_back(
            {p, env.scene.obstacles[env.obstacle_index[i * obstacle_slots_ + t]], kEdgeColor});
      }
    }
  }
  for (const auto& g : env.scene.goals) {
    scene.discs.push_back({g, params_.car_radius, kGoalColor, ""});
  }
  // Reward points that are not goal nodes (the formation circle, the line) as small dots.
  if (task_->goal_type() == core::NodeType::kLandmark) {
    for (const auto& t : env.targets) scene.points.push_back({t, kGoalEdgeColor});
  }
  std::vector<int> unsafe;
  std::vector<float> max_cost(h, -1.0f);
  for (int i = 0; i < n; ++i) {
    bool is_unsafe = false;
    for (int m = 0; m < h; ++m) {
      is_unsafe = is_unsafe || cost[i * h + m] > 0.0f;
      max_cost[m] = std::max(max_cost[m], cost[i * h + m]);
    }
    if (is_unsafe) unsafe.push_back(i);
    scene.discs.push_back({env.positions[i], params_.car_radius,
                           is_unsafe ? kUnsafeAgentColor : kAgentColor, std::to_string(i)});
  }
  std::ostringstream top_left;
  top_left.precision(3);
  top_left << "max h: agent " << max_cost[0] << ", obs " << max_cost[1];
  if (h == 3) top_left << ", conn " << max_cost[2];
  top_left << "  step " << env.steps;
  scene.text_top_left = top_left.str();
  scene.text_top_right = unsafe_agents_text(unsafe);
  return render_scene(scene);
}

}  // namespace smarl::envs::mpe
