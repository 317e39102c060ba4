// The neighbour lists and goal slots shared by the LiDAR and MPE engines, the goal reward, and the
// render status line, on hand-placed points with hand-worked answers.
#include <gtest/gtest.h>

#include <vector>

#include "envs/agent_neighbourhood.h"
#include "envs/goal_reward.h"
#include "envs/render.h"

namespace smarl::envs {
namespace {

using V2 = Eigen::Vector2f;

NeighbourhoodConfig five_agents(GoalSlots slots, int num_goals) {
  NeighbourhoodConfig c;
  c.num_agents = 5;
  c.num_goals = num_goals;
  c.goal_slots = slots;
  c.max_neighbors = 2;
  c.comm_radius = 0.5f;
  c.cost_reach = 0.6f;
  return c;
}

TEST(AgentNeighbourhood, NeighboursNearestFirstWithinTheRadiusAndCappedNearestDistance) {
  // a0-a1 0.3, a1-a2 0.45, a0-a2 0.54 (outside R_c), a3-a4 0.55 (outside R_c, inside the reach).
  const std::vector<V2> agents{{0, 0}, {0.3f, 0}, {0.3f, 0.45f}, {2, 2}, {2.55f, 2}};
  const std::vector<V2> goals{{0, 0.1f}, {1, 1}, {0.3f, 0.2f}, {2, 2.2f}, {0.1f, 0}};
  NeighborGrid goal_grid;
  goal_grid.build(goals, 0.5f);
  const NeighbourhoodLayout layout(five_agents(GoalSlots::kAll, 5));
  EXPECT_EQ(layout.agent_slots(), 2);
  EXPECT_EQ(layout.goal_slots(), 3);  // max_neighbors + 1 < G
  AgentNeighbours near;
  layout.update(agents, goal_grid, near);

  EXPECT_EQ(near.neighbor_count, (std::vector<int>{1, 2, 1, 0, 0}));
  EXPECT_EQ(near.neighbor_index, (std::vector<int>{1, -1, 0, 2, 1, -1, -1, -1, -1, -1}));
  const std::vector<float> nearest{0.3f, 0.3f, 0.45f, 0.55f, 0.55f};
  for (int i = 0; i < 5; ++i) EXPECT_NEAR(near.nearest_agent[i], nearest[i], 1e-6f) << i;

  // a0's three nearest goals: g0 and g4 tie at 0.1 (lower index first), then g2 at 0.36.
  EXPECT_EQ(layout.goal_in_slot(near, 0, 0), 0);
  EXPECT_EQ(layout.goal_in_slot(near, 0, 1), 4);
  EXPECT_EQ(layout.goal_in_slot(near, 0, 2), 2);
  // a3 at (2, 2): g3 (0.2), then g1 (1.41), then g2 (2.48; g0 and g4 2.76).
  EXPECT_EQ(layout.goal_in_slot(near, 3, 0), 3);
  EXPECT_EQ(layout.goal_in_slot(near, 3, 1), 1);
  EXPECT_EQ(layout.goal_in_slot(near, 3, 2), 2);

  // Moving a4 away leaves a3 alone: the nearest distance sits at the cap.
  std::vector<V2> apart = agents;
  apart[4] = V2(3, 3);
  layout.update(apart, goal_grid, near);
  EXPECT_FLOAT_EQ(near.nearest_agent[3], 0.6f);
}

TEST(AgentNeighbourhood, AssignedAndAllFittingGoalSlots) {
  const std::vector<V2> agents{{0, 0}, {0.3f, 0}, {0.3f, 0.45f}, {2, 2}, {2.55f, 2}};
  const std::vector<V2> goals{{1, 1}, {0, 0}, {2, 2}};
  NeighborGrid goal_grid;
  goal_grid.build(goals, 0.5f);
  AgentNeighbours near;

  const NeighbourhoodLayout assigned(five_agents(GoalSlots::kAssigned, 5));
  EXPECT_EQ(assigned.goal_slots(), 1);
  assigned.update(agents, goal_grid, near);
  for (int i = 0; i < 5; ++i) EXPECT_EQ(assigned.goal_in_slot(near, i, 0), i);

  const NeighbourhoodLayout all(five_agents(GoalSlots::kAll, 3));
  EXPECT_EQ(all.goal_slots(), 3);  // every goal fits: index order, whatever the distance
  all.update(agents, goal_grid, near);
  for (int t = 0; t < 3; ++t) EXPECT_EQ(all.goal_in_slot(near, 3, t), t);
}

// Goal edges [p_i - g, v_i], and with goal_edge_clip 1 the position part of a longer one scaled to
// norm 1, its direction and the velocity part kept: a0 at (0, 0) with goal (3, 4) (distance 5)
// gets (-0.6, -0.8); a1 at (0.3, 0) with goal (0, 0.4) (0.5) keeps (0.3, -0.4).
TEST(AgentNeighbourhood, GoalEdgesAndTheirClip) {
  const std::vector<V2> agents{{0, 0}, {0.3f, 0}, {0.3f, 0.45f}, {2, 2}, {2.55f, 2}};
  const std::vector<V2> goals{{3, 4}, {0, 0.4f}, {0, 0}, {0, 0}, {0, 0}};
  const std::vector<float> features{
      0, 0, 0.5f, -0.25f, 0.3f, 0, 0.1f,  0.2f, 0.3f, 0.45f,
      0, 0, 2,    2,      0,    0, 2.55f, 2,    0,    0};  // [x, y, vx, vy] per agent
  NeighborGrid goal_grid;
  goal_grid.build(goals, 0.5f);
  for (const float clip : {0.0f, 1.0f}) {
    NeighbourhoodConfig config = five_agents(GoalSlots::kAssigned, 5);
    config.goal_edge_clip = clip;
    const NeighbourhoodLayout layout(config);
    AgentNeighbours near;
    layout.update(agents, goal_grid, near);
    const int K = layout.agent_slots() + layout.goal_slots();
    std::vector<int64_t> senders(K);
    bool mask[8];
    std::vector<float> edges(K * 4, 0.0f);
    for (int agent = 0; agent < 2; ++agent) {
      ASSERT_EQ(layout.write_agent_and_goal_slots(near, agent, features.data(), goals, 5,
                                                  senders.data(), mask, edges.data()),
                K);
      const float* goal_edge = &edges[(K - 1) * 4];  // the one goal slot, last
      EXPECT_EQ(senders[K - 1], 5 + agent);
      EXPECT_TRUE(mask[K - 1]);
      if (agent == 0) {
        EXPECT_FLOAT_EQ(goal_edge[0], clip > 0 ? -0.6f : -3.0f);
        EXPECT_FLOAT_EQ(goal_edge[1], clip > 0 ? -0.8f : -4.0f);
        EXPECT_FLOAT_EQ(goal_edge[2], 0.5f);
        EXPECT_FLOAT_EQ(goal_edge[3], -0.25f);
      } else {
        EXPECT_FLOAT_EQ(goal_edge[0], 0.3f);
        EXPECT_FLOAT_EQ(goal_edge[1], -0.4f);
        EXPECT_FLOAT_EQ(goal_edge[2], 0.1f);
      }
    }
  }
}

TEST(AgentNeighbourhood, WrongNumberOfPositionsIsAnError) {
  const NeighbourhoodLayout layout(five_agents(GoalSlots::kAll, 0));
  NeighborGrid goal_grid;
  AgentNeighbours near;
  EXPECT_THROW(layout.update({{0, 0}}, goal_grid, near), std::exception);
}

TEST(GoalReward, CoverageAndAssignedByHand) {
  const std::vector<V2> agents{{0, 0}, {1, 0}};
  NeighborGrid grid;
  grid.build(agents, 0.5f);
  const float actions[] = {0.5f, 0.0f, 0.0f, -1.0f};  // mean |u|^2 = 0.625
  std::vector<Neighbor> scratch;
  // Coverage of (0, 0.3), (1, 0.4), (0.5, 0): d = 0.3, 0.4, 0.5, all farther than 0.01.
  const std::vector<V2> cover{{0, 0.3f}, {1, 0.4f}, {0.5f, 0}};
  EXPECT_NEAR(goal_reward(GoalReward::kCoverage, cover, agents, grid, actions, 0.01f, scratch),
              -0.01 * 0.4 - 0.001 * 1.0 - 0.0001 * 0.625, 1e-8);
  // Assigned targets (0, 0.3) and (1, 0.005): d = 0.3 and 0.005 (at the goal).
  const std::vector<V2> own{{0, 0.3f}, {1, 0.005f}};
  EXPECT_NEAR(goal_reward(GoalReward::kAssigned, own, agents, grid, actions, 0.01f, scratch),
              -0.01 * 0.1525 - 0.001 * 0.5 - 0.0001 * 0.625, 1e-8);
  // No targets: only the action penalty.
  EXPECT_NEAR(goal_reward(GoalReward::kCoverage, {}, agents, grid, actions, 0.01f, scratch),
              -0.0001 * 0.625, 1e-9);
}

TEST(Render, UnsafeAgentsText) {
  EXPECT_EQ(unsafe_agents_text({}), "Unsafe: []");
  EXPECT_EQ(unsafe_agents_text({0, 2}), "Unsafe: [0, 2]");
}

}  // namespace
}  // namespace smarl::envs
