// The env registry: every env id maps to its config defaults, a validator and a factory.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "core/config.h"
#include "core/registry.h"
#include "envs/vec_env.h"

namespace smarl::envs {

// How many envs to build and how to step them; chosen by the trainer, not by the env's config.
struct EnvBuildOptions {
  int num_envs = 1;     // B
  int num_threads = 1;  // stepping threads
};

struct EnvEntry {
  std::string description;
  // The config with every default, as written to resolved_config.json.
  std::function<core::Json()> defaults;
  // Throws ConfigError (paths under `path`) if `config` (without "id") is not valid.
  std::function<void(const core::Json& config, const std::string& path)> validate;
  std::function<std::unique_ptr<VecEnv>(const core::Json& config, const EnvBuildOptions&)> make;
};

using EnvRegistry = core::Registry<EnvEntry>;

// An entry for an env class `Env` constructed as Env(const Config&, const EnvBuildOptions&), where
// Config is a config struct (core/config.h).
template <class Config, class Env>
EnvEntry make_env_entry(std::string description) {
  EnvEntry entry;
  entry.description = std::move(description);
  entry.defaults = [] { return core::config_to_json(Config{}); };
  entry.validate = [](const core::Json& config, const std::string& path) {
    core::parse_config<Config>(config, path);
  };
  entry.make = [](const core::Json& config, const EnvBuildOptions& options) {
    return std::unique_ptr<VecEnv>(
        std::make_unique<Env>(core::parse_config<Config>(config, "env"), options));
  };
  return entry;
}

}  // namespace smarl::envs
