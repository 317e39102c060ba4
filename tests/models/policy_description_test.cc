// policy.json: the actor's description round-trips (reflection included) and a malformed one names
// its key.
#include "models/policy_description.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "core/errors.h"

namespace smarl::models {
namespace {

using ::testing::HasSubstr;

TEST(PolicyDescription, RoundTripsThroughJsonWithItsReflection) {
  PolicyDescription d;
  d.config.gnn.layers = 3;
  d.config.rnn.enabled = false;
  d.config.entropy_noise_seed = 42;
  d.config.equivariant = true;
  d.dims.graph = GraphDims{7, 4};
  d.dims.action_dim = 2;
  d.dims.reflection = core::GraphReflection::point_about(0.75f, 2, 7, 4, 2);
  const core::Json doc = policy_description_to_json(d);
  EXPECT_EQ(doc["format"], 1);
  EXPECT_EQ(doc["node_dim"], 7);
  EXPECT_EQ(doc["actor"]["gnn"]["layers"], 3);
  const PolicyDescription back = policy_description_from_json(doc, "policy.json");
  EXPECT_EQ(core::config_to_json(back.config), core::config_to_json(d.config));
  EXPECT_EQ(back.dims.graph.node_dim, 7);
  EXPECT_EQ(back.dims.graph.edge_dim, 4);
  EXPECT_EQ(back.dims.action_dim, 2);
  ASSERT_TRUE(back.dims.reflection.has_value());
  // point_about(0.75): x, y -> 1.5 - x, 1.5 - y; velocities negated; type columns kept.
  EXPECT_EQ(back.dims.reflection->node_scale,
            (std::vector<float>{-1, -1, -1, -1, 1, 1, 1}));
  EXPECT_EQ(back.dims.reflection->node_offset,
            (std::vector<float>{1.5f, 1.5f, 0, 0, 0, 0, 0}));
  EXPECT_EQ(back.dims.reflection->action_scale, (std::vector<float>{-1, -1}));
  // A policy without a reflection writes null and reads none back.
  d.config.equivariant = false;
  d.dims.reflection.reset();
  EXPECT_TRUE(policy_description_to_json(d)["reflection"].is_null());
  EXPECT_FALSE(policy_description_from_json(policy_description_to_json(d), "f")
                   .dims.reflection.has_value());
}

TEST(PolicyDescription, MalformedDescriptionsNameTheirKey) {
  PolicyDescription d;
  d.dims.graph = GraphDims{7, 4};
  const core::Json good = policy_description_to_json(d);
  auto with = [&](const char* key, core::Json value) {
    core::Json doc = good;
    doc[key] = std::move(value);
    return doc;
  };
  EXPECT_THAT([&] { policy_description_from_json(with("format", 2), "p.json"); },
              ::testing::ThrowsMessage<core::ConfigError>(HasSubstr("p.json: format")));
  EXPECT_THAT([&] { policy_description_from_json(with("node_dim", 0), "p.json"); },
              ::testing::ThrowsMessage<core::ConfigError>(HasSubstr("node_dim: expected a positive")));
  core::Json bad_actor = good;
  bad_actor["actor"]["initial_std"] = -1.0;
  EXPECT_THAT([&] { policy_description_from_json(bad_actor, "p.json"); },
              ::testing::ThrowsMessage<core::ConfigError>(HasSubstr("actor.initial_std")));
  core::Json short_reflection =
      with("reflection", {{"node_scale", {1}}, {"node_offset", {0}}, {"edge_scale", {1}},
                          {"action_scale", {1}}});
  EXPECT_THAT([&] { policy_description_from_json(short_reflection, "p.json"); },
              ::testing::ThrowsMessage<core::ConfigError>(
                  HasSubstr("reflection.node_scale: expected an array of 7")));
  core::Json equivariant_without = good;
  equivariant_without["actor"]["equivariant"] = true;
  EXPECT_THAT([&] { policy_description_from_json(equivariant_without, "p.json"); },
              ::testing::ThrowsMessage<core::ConfigError>(HasSubstr("needs the env's reflection")));
}

}  // namespace
}  // namespace smarl::models
