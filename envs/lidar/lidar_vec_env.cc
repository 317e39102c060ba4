#include "envs/lidar/lidar_vec_env.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numeric>
#include <sstream>

#include "core/errors.h"
#include "envs/batch_buffers.h"
#include "envs/neighbor_grid.h"
#include "envs/obstacle_world.h"
#include "envs/render.h"

namespace smarl::envs::lidar {

namespace {
constexpr int kActionDim = 2;
constexpr int kEdgeDim = 4;
constexpr int kNumCosts = 2;

float norm2(float dx, float dy) { return std::sqrt(dx * dx + dy * dy); }

// The reference's cost margin and clip (spec §0): safe values in [-1, -0.5], unsafe in [0.5, 1].
float margin(float h) { return std::clamp(h <= 0.0f ? h - 0.5f : h + 0.5f, -1.0f, 1.0f); }
}  // namespace

struct LidarVecEnv::Instance {
  LidarScene scene;
  ObstacleWorld world;
  int steps = 0;
  // Derived from the current state by observe().
  std::vector<Eigen::Vector2f> positions;  // [N]
  NeighborGrid goal_grid;
  AgentNeighbours near;               // of positions
  std::vector<Eigen::Vector2f> hits;  // [N * k] hit points, nearest first
  std::vector<float> hit_distance;    // [N * k]
  // Scratch.
  std::vector<Neighbor> found;
  std::vector<float> alphas;    // [n_rays]
  std::vector<int> beam_order;  // [n_rays]
  std::vector<float> action;    // [N * 2]
  std::vector<float> feature;   // [N * 4]
};

LidarVecEnv::LidarVecEnv(std::string id, std::unique_ptr<LidarTask> task, const LidarParams& params,
                         const EnvBuildOptions& options)
    : params_(params), task_(std::move(task)), pool_(options.num_threads) {
  SMARL_CHECK(options.num_envs >= 1, "num_envs must be >= 1, got " << options.num_envs);
  const int n = params_.num_agents;
  state_dim_ = task_->state_dim();
  num_goals_ = task_->num_goals(params_);
  // The agent cost saturates at -1 once the nearest agent is 2r + 0.5 away (h <= -0.5).
  NeighbourhoodConfig neighbourhood = neighbourhood_config(params_, num_goals_, task_->goal_slots(),
                                                           2.0f * params_.car_radius + 0.5f);
  neighbourhood.goal_edge_clip = params_.goal_edge_clip;
  layout_ = NeighbourhoodLayout(neighbourhood);
  lidar_slots_ = params_.num_obstacles > 0 ? params_.top_k_rays : 0;
  directions_ = lidar_directions(params_.n_rays);

  spec_.id = std::move(id);
  spec_.num_agents = n;
  spec_.num_nodes = n + num_goals_ + n * lidar_slots_;
  spec_.num_slots = layout_.agent_slots() + layout_.goal_slots() + lidar_slots_;
  spec_.node_dim = state_dim_ + 3;
  spec_.edge_dim = kEdgeDim;
  spec_.action_dim = kActionDim;
  spec_.num_costs = kNumCosts;
  spec_.max_steps = params_.max_steps;
  spec_.dt = params_.dt;
  spec_.cost_names = {"agent collisions", "obs collisions"};
  // The double integrators (state [x, y, vx, vy]) are symmetric under the 180° rotation about the
  // arena centre: dynamics, clipping, rewards and costs commute with it, and with an even number
  // of beams at -π + m·2π/n_rays beam m turns into beam m + n_rays/2. The bicycle's heading and
  // speed columns do not map this way.
  // Without absolute positions the node position columns are 0, which the rotation about 0 keeps.
  if (state_dim_ == 4 && params_.n_rays % 2 == 0) {
    const float centre = params_.absolute_positions ? params_.area_size / 2 : 0.0f;
    spec_.point_reflection = core::GraphReflection::point_about(centre, 2, spec_.node_dim,
                                                                spec_.edge_dim, spec_.action_dim);
  }

  node_type_row_.assign(spec_.num_nodes, static_cast<int64_t>(core::NodeType::kLidarHit));
  std::fill(node_type_row_.begin(), node_type_row_.begin() + n,
            static_cast<int64_t>(core::NodeType::kAgent));
  std::fill(node_type_row_.begin() + n, node_type_row_.begin() + n + num_goals_,
            static_cast<int64_t>(core::NodeType::kGoal));

  envs_.resize(options.num_envs);
  for (auto& env : envs_) {
    env = std::make_unique<Instance>();
    env->alphas.resize(params_.n_rays);
    env->beam_order.resize(params_.n_rays);
    env->action.resize(n * kActionDim);
    env->feature.resize(n * kEdgeDim);
  }
}

LidarVecEnv::~LidarVecEnv() = default;

void LidarVecEnv::cast_lidar(Instance& env) const {
  const int n = params_.num_agents, k = lidar_slots_;
  env.hits.resize(static_cast<size_t>(n) * k);
  env.hit_distance.resize(static_cast<size_t>(n) * k);
  if (k == 0) return;
  const float range = params_.comm_radius;
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector2f p = env.positions[i];
    // An agent inside an obstacle reads 0 on every beam (spec §5).
    if (env.world.inside_any(p)) {
      std::fill(env.alphas.begin(), env.alphas.end(), 0.0f);
    } else {
      env.world.scan(p, range, directions_, env.alphas.data());
    }
    // A stable ascending sort of the fractions, first k kept (ties to the lower beam).
    std::iota(env.beam_order.begin(), env.beam_order.end(), 0);
    const auto& alpha = env.alphas;
    std::partial_sort(
        env.beam_order.begin(), env.beam_order.begin() + k, env.beam_order.end(),
        [&](int a, int b) { return alpha[a] < alpha[b] || (alpha[a] == alpha[b] && a < b); });
    for (int m = 0; m < k; ++m) {
      const int beam = env.beam_order[m];
      const Eigen::Vector2f end = p + range * directions_[beam];
      const Eigen::Vector2f hit = p + alpha[beam] * (end - p);
      env.hits[i * k + m] = hit;
      env.hit_distance[i * k + m] = norm2(p.x() - hit.x(), p.y() - hit.y());
    }
  }
}

void LidarVecEnv::observe(Instance& env) const {
  const int n = params_.num_agents, s = state_dim_;
  env.positions.resize(n);
  for (int i = 0; i < n; ++i) {
    env.positions[i] = Eigen::Vector2f(env.scene.agents[i * s], env.scene.agents[i * s + 1]);
    task_->edge_feature(&env.scene.agents[i * s], &env.feature[i * kEdgeDim]);
  }
  layout_.update(env.positions, env.goal_grid, env.near);
  cast_lidar(env);
}

float LidarVecEnv::reward_of(Instance& env) const {
  return goal_reward(task_->goal_reward(), env.scene.targets, env.positions, env.near.agent_grid,
                     env.action.data(), params_.dist2goal, env.found);
}

void LidarVecEnv::write_cost(const Instance& env, float* cost) const {
  const int n = params_.num_agents, k = lidar_slots_;
  const float r = params_.car_radius;
  for (int i = 0; i < n; ++i) {
    const float h_agent = 2.0f * r - env.near.nearest_agent[i];
    float h_obs = 0.0f;  // the reference's value without obstacles (-0.5 after the margin)
    if (k > 0) {
      float nearest_hit = std::numeric_limits<float>::infinity();
      for (int m = 0; m < k; ++m) nearest_hit = std::min(nearest_hit, env.hit_distance[i * k + m]);
      h_obs = r - nearest_hit;
    }
    cost[i * 2] = margin(h_agent);
    cost[i * 2 + 1] = margin(h_obs);
  }
}

void LidarVecEnv::write_graph(const Instance& env, const GraphRows& rows) const {
  const int n = params_.num_agents, s = state_dim_, g = num_goals_, k = lidar_slots_;
  const int f = spec_.node_dim, K = spec_.num_slots;
  const int hit_col = s, goal_col = s + 1, agent_col = s + 2;
  // Nodes.
  std::fill(rows.nodes, rows.nodes + static_cast<size_t>(spec_.num_nodes) * f, 0.0f);
  for (int i = 0; i < n; ++i) {
    float* row = rows.nodes + static_cast<size_t>(i) * f;
    std::copy(&env.scene.agents[i * s], &env.scene.agents[i * s] + s, row);
    row[agent_col] = 1.0f;
  }
  for (int j = 0; j < g; ++j) {
    float* row = rows.nodes + static_cast<size_t>(n + j) * f;
    row[0] = env.scene.goals[j].x();
    row[1] = env.scene.goals[j].y();
    row[goal_col] = 1.0f;
  }
  for (int h = 0; h < n * k; ++h) {
    float* row = rows.nodes + static_cast<size_t>(n + g + h) * f;
    row[0] = env.hits[h].x();
    row[1] = env.hits[h].y();
    row[hit_col] = 1.0f;
  }
  if (!params_.absolute_positions) clear_node_positions(rows, spec_.num_nodes, f);
  // Slots.
  std::fill(rows.edges, rows.edges + static_cast<size_t>(n) * K * kEdgeDim, 0.0f);
  for (int i = 0; i < n; ++i) {
    int64_t* senders = rows.senders + static_cast<size_t>(i) * K;
    bool* mask = rows.mask + static_cast<size_t>(i) * K;
    float* edges = rows.edges + static_cast<size_t>(i) * K * kEdgeDim;
    int slot = layout_.write_agent_and_goal_slots(env.near, i, env.feature.data(), env.scene.goals,
                                                  n, senders, mask, edges);
    const float hit_reach = params_.comm_radius - 0.1f;
    for (int m = 0; m < k; ++m, ++slot) {
      const bool valid = env.hit_distance[i * k + m] < hit_reach;
      senders[slot] = n + g + i * k + m;
      mask[slot] = valid;
      if (valid) {
        const Eigen::Vector2f& hit = env.hits[i * k + m];
        edges[slot * kEdgeDim] = env.positions[i].x() - hit.x();
        edges[slot * kEdgeDim + 1] = env.positions[i].y() - hit.y();
      }
    }
  }
}

core::GraphBatch LidarVecEnv::graph() const {
  return fill_graph_batch(pool_, spec_, num_envs(), node_type_row_,
                          [&](int64_t b, const GraphRows& rows) { write_graph(*envs_[b], rows); });
}

core::GraphBatch LidarVecEnv::reset(const std::vector<uint64_t>& seeds) {
  reset_envs(pool_, seeds, num_envs(), [&](int64_t b, core::Rng& rng) {
    Instance& env = *envs_[b];
    env.scene = task_->reset(rng, params_);
    start_episode(env);
  });
  return graph();
}

void LidarVecEnv::set_scene(int env_index, const LidarScene& scene) {
  check_env_index(env_index, num_envs());
  const size_t n = params_.num_agents;
  SMARL_CHECK(scene.agents.size() == n * state_dim_,
              "scene.agents needs " << n * state_dim_ << " values, got " << scene.agents.size());
  SMARL_CHECK(static_cast<int>(scene.goals.size()) == num_goals_,
              "scene.goals needs " << num_goals_ << " points, got " << scene.goals.size());
  SMARL_CHECK((static_cast<int>(scene.obstacles.size()) > 0) == (lidar_slots_ > 0),
              "scene.obstacles must be non-empty exactly when num_obstacles > 0");
  Instance& env = *envs_[env_index];
  env.scene = scene;
  start_episode(env);
}

void LidarVecEnv::start_episode(Instance& env) const {
  env.world.set_obstacles(env.scene.obstacles);
  env.goal_grid.build(env.scene.goals, std::max(params_.comm_radius, 0.1f));
  env.steps = 0;
  observe(env);
}

const LidarScene& LidarVecEnv::scene(int env_index) const {
  check_env_index(env_index, num_envs());
  return envs_[env_index]->scene;
}

StepResult LidarVecEnv::step(const torch::Tensor& actions) {
  const int n = params_.num_agents, s = state_dim_;
  return step_envs(pool_, spec_, num_envs(), actions, node_type_row_,
                   [&](int64_t b, const EnvStepRows& out) {
                     Instance& env = *envs_[b];
                     clip_actions(out.action, n * kActionDim, env.action.data());
                     // Reward and cost of the pre-step state (spec §0).
                     *out.reward = reward_of(env);
                     write_cost(env, out.cost);
                     for (int i = 0; i < n; ++i) {
                       task_->integrate(params_, &env.action[i * kActionDim],
                                        &env.scene.agents[i * s]);
                     }
                     ++env.steps;
                     *out.done = env.steps >= params_.max_steps;
                     observe(env);
                     write_graph(env, out.graph);
                   });
}

torch::Tensor LidarVecEnv::cost() const {
  return batch_costs(pool_, spec_, num_envs(),
                     [&](int64_t b, float* rows) { write_cost(*envs_[b], rows); });
}

torch::Tensor LidarVecEnv::goal_rate(GoalRadius radius) const {
  const float r = radius == GoalRadius::kReward ? params_.dist2goal : params_.car_radius;
  return batch_goal_rates(pool_, num_envs(), [&](int64_t b) {
    const Instance& env = *envs_[b];
    std::vector<Neighbor> scratch;
    return goal_share(task_->goal_reward(), env.scene.targets, env.positions, env.near.agent_grid,
                      r, scratch);
  });
}

void LidarVecEnv::recast_lidar() {
  pool_.parallel_for(num_envs(), [&](int64_t begin, int64_t end, int) {
    for (int64_t b = begin; b < end; ++b) cast_lidar(*envs_[b]);
  });
}

torch::Tensor LidarVecEnv::agent_goal_distance() const {
  if (task_->goal_reward() != GoalReward::kAssigned) return {};
  return batch_goal_distances(
      pool_, num_envs(), params_.num_agents,
      [&](int64_t b) -> const std::vector<Eigen::Vector2f>& { return envs_[b]->scene.targets; },
      [&](int64_t b) -> const std::vector<Eigen::Vector2f>& { return envs_[b]->positions; });
}

torch::Tensor LidarVecEnv::agent_speed() const {
  const int s = state_dim_;
  return batch_agent_speeds(pool_, num_envs(), params_.num_agents, [&](int64_t b, int64_t i) {
    float feature[kEdgeDim];  // [x, y, vx, vy] of both dynamics (LidarTask::edge_feature)
    task_->edge_feature(&envs_[b]->scene.agents[i * s], feature);
    return std::hypot(feature[2], feature[3]);
  });
}

Frame LidarVecEnv::render_frame(int env_index) const {
  check_env_index(env_index, num_envs());
  const Instance& env = *envs_[env_index];
  const int n = params_.num_agents, k = lidar_slots_, s = state_dim_;
  std::vector<float> cost(static_cast<size_t>(n) * kNumCosts);
  write_cost(env, cost.data());

  RenderScene scene;
  scene.area_size = params_.area_size;
  for (const auto& o : env.scene.obstacles) {
    const auto c = o.corners();
    scene.polygons.push_back({{c[0], c[1], c[2], c[3]}, kObstacleColor});
  }
  // Graph edges: green into goals, grey otherwise (as the reference's render_lidar).
  for (int i = 0; i < n; ++i) {
    for (int t = 0; t < env.near.neighbor_count[i]; ++t) {
      const int j = env.near.neighbor_index[i * layout_.agent_slots() + t];
      scene.segments.push_back({env.positions[i], env.positions[j], kEdgeColor});
    }
    for (int t = 0; t < layout_.goal_slots(); ++t) {
      const int goal = layout_.goal_in_slot(env.near, i, t);
      scene.segments.push_back({env.positions[i], env.scene.goals[goal], kGoalEdgeColor});
    }
    for (int m = 0; m < k; ++m) {
      if (env.hit_distance[i * k + m] < params_.comm_radius - 0.1f) {
        scene.segments.push_back({env.positions[i], env.hits[i * k + m], kEdgeColor});
        scene.points.push_back({env.hits[i * k + m], kHitColor});
      }
    }
  }
  for (int j = 0; j < num_goals_; ++j) {
    scene.discs.push_back({env.scene.goals[j], params_.car_radius, kGoalColor, ""});
  }
  std::vector<int> unsafe;
  float max_agent_cost = -1.0f, max_obs_cost = -1.0f;
  for (int i = 0; i < n; ++i) {
    const bool is_unsafe = cost[i * 2] > 0.0f || cost[i * 2 + 1] > 0.0f;
    if (is_unsafe) unsafe.push_back(i);
    max_agent_cost = std::max(max_agent_cost, cost[i * 2]);
    max_obs_cost = std::max(max_obs_cost, cost[i * 2 + 1]);
    scene.discs.push_back({env.positions[i], params_.car_radius,
                           is_unsafe ? kUnsafeAgentColor : kAgentColor, std::to_string(i)});
    if (s == 5) {  // the bicycle's heading
      const Eigen::Vector2f tip =
          env.positions[i] +
          1.6f * params_.car_radius *
              Eigen::Vector2f(env.scene.agents[i * s + 2], env.scene.agents[i * s + 3]);
      scene.segments.push_back({env.positions[i], tip, kHeadingColor});
    }
  }
  std::ostringstream top_left;
  top_left.precision(3);
  top_left << "max h: agent " << max_agent_cost << ", obs " << max_obs_cost << "  step "
           << env.steps;
  scene.text_top_left = top_left.str();
  scene.text_top_right = unsafe_agents_text(unsafe);
  return render_scene(scene);
}

}  // namespace smarl::envs::lidar
