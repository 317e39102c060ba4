// The algorithm registry: every algorithm id maps to its config defaults and a validator (and, with
// the training issue, a factory).
#pragma once

#include <functional>
#include <string>

#include "core/config.h"
#include "core/registry.h"

namespace smarl::algos {

struct AlgoEntry {
  std::string description;
  std::function<core::Json()> defaults;
  std::function<void(const core::Json& config, const std::string& path)> validate;
};

using AlgoRegistry = core::Registry<AlgoEntry>;

template <class Config>
AlgoEntry make_algo_entry(std::string description) {
  AlgoEntry entry;
  entry.description = std::move(description);
  entry.defaults = [] { return core::config_to_json(Config{}); };
  entry.validate = [](const core::Json& config, const std::string& path) {
    core::parse_config<Config>(config, path);
  };
  return entry;
}

}  // namespace smarl::algos
