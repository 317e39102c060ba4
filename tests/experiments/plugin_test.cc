#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "experiments/registries.h"
#include "tests/testing/test_paths.h"

namespace smarl::experiments {
namespace {

using ::testing::HasSubstr;

TEST(Plugin, RegistersItsEntries) {
  Registries registries = make_builtin_registries();
  const size_t algos_before = registries.algos.size();
  load_plugin(testing::kTestPlugin, registries);
  EXPECT_EQ(registries.algos.size(), algos_before + 1);
  ASSERT_TRUE(registries.algos.contains("plugin_algo"));
  EXPECT_EQ(registries.algos.get("plugin_algo").defaults(),
            core::Json::parse(R"({"layers": 2, "lr": 0.001})"));
  EXPECT_TRUE(registries.envs.contains("PluginEnv"));
  // Loading it twice registers the same ids twice.
  EXPECT_THROW(load_plugin(testing::kTestPlugin, registries), core::RegistryError);
}

TEST(Plugin, MissingFileOrSymbolIsAClearError) {
  Registries registries;
  EXPECT_THAT([&] { load_plugin("/nonexistent/libnothing.so", registries); },
              ::testing::ThrowsMessage<core::Error>(HasSubstr("cannot load")));
  // libsmarl_core has no smarl_register.
  const std::string core_library = std::string(testing::kSmarlBinary).substr(
                                       0, std::string(testing::kSmarlBinary).size() - 5) +
                                   "core/libsmarl_core.so";
  EXPECT_THAT([&] { load_plugin(core_library, registries); },
              ::testing::ThrowsMessage<core::Error>(HasSubstr("has no extern \"C\" smarl_register")));
}

}  // namespace
}  // namespace smarl::experiments
