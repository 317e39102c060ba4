// A plugin built as a shared library for the plugin-loading and CLI tests: it registers one
// configuration-only algorithm and one configuration-only env through the public entry point.
#include "experiments/registries.h"

namespace {

struct PluginAlgoConfig {
  double lr = 1e-3;
  int layers = 2;
  template <class V>
  void visit(V& v) {
    v("lr", lr, smarl::core::Range<double>{0.0, 1.0});
    v("layers", layers, smarl::core::Range<int>{1, 8});
  }
};

struct PluginEnvConfig {
  int num_agents = 3;
  template <class V>
  void visit(V& v) {
    v("num_agents", num_agents, smarl::core::Range<int>{1, 512});
  }
};

}  // namespace

extern "C" void smarl_register(smarl::Registries& registries) {
  registries.algos.add("plugin_algo",
                       smarl::algos::make_algo_entry<PluginAlgoConfig>("test plugin algorithm"));
  smarl::envs::EnvEntry env;
  env.description = "test plugin env (configuration only)";
  env.defaults = [] { return smarl::core::config_to_json(PluginEnvConfig{}); };
  env.validate = [](const smarl::core::Json& config, const std::string& path) {
    smarl::core::parse_config<PluginEnvConfig>(config, path);
  };
  env.make = [](const smarl::core::Json&, const smarl::envs::EnvBuildOptions&)
      -> std::unique_ptr<smarl::envs::VecEnv> {
    throw smarl::core::Error("PluginEnv only exists to test configuration checks");
  };
  registries.envs.add("PluginEnv", std::move(env));
}
