#include "core/registry.h"

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace smarl::core {
namespace {

using ::testing::HasSubstr;

TEST(Registry, EditDistanceIsCaseInsensitiveLevenshtein) {
  EXPECT_EQ(edit_distance("kitten", "sitting"), 3);
  EXPECT_EQ(edit_distance("LidarSpread", "lidarspread"), 0);
  EXPECT_EQ(edit_distance("", "abc"), 3);
  EXPECT_EQ(edit_distance("dgppo", "dgpo"), 1);
}

TEST(Registry, AddGetAndSortedIds) {
  Registry<int> registry("env");
  registry.add("LidarTarget", 1);
  registry.add("LidarSpread", 2);
  EXPECT_EQ(registry.get("LidarSpread"), 2);
  EXPECT_TRUE(registry.contains("LidarTarget"));
  EXPECT_FALSE(registry.contains("lidartarget"));
  EXPECT_EQ(registry.ids(), (std::vector<std::string>{"LidarSpread", "LidarTarget"}));
  EXPECT_THROW(registry.add("LidarSpread", 3), RegistryError);
  EXPECT_THROW(registry.add("", 3), RegistryError);
}

TEST(Registry, UnknownIdSuggestsNearestAndListsKnown) {
  Registry<int> registry("algo");
  registry.add("dgppo", 1);
  registry.add("informarl", 2);
  registry.add("informarl_lagr", 3);
  try {
    registry.get("informarl_lag");
    FAIL();
  } catch (const RegistryError& e) {
    EXPECT_STREQ(e.what(),
                 "unknown algo id 'informarl_lag'; did you mean 'informarl_lagr'? known: dgppo, "
                 "informarl, informarl_lagr");
  }
  EXPECT_THAT([&] { registry.get("zzzzzzzzzzzz"); },
              ::testing::ThrowsMessage<RegistryError>(
                  ::testing::Not(HasSubstr("did you mean"))));
  Registry<int> empty("env");
  EXPECT_THAT([&] { empty.get("x"); },
              ::testing::ThrowsMessage<RegistryError>(HasSubstr("none are registered")));
}

}  // namespace
}  // namespace smarl::core
