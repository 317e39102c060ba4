// The algorithm registry: every algorithm id maps to its config defaults, a validator and a factory.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "core/config.h"
#include "algos/algorithm.h"
#include "core/registry.h"

namespace smarl::algos {

struct AlgoEntry {
  std::string description;
  std::function<core::Json()> defaults;
  std::function<void(const core::Json& config, const std::string& path)> validate;
  // Builds the algorithm from its config (without "id"); empty for a configuration-only entry.
  std::function<std::unique_ptr<Algorithm>(const core::Json& config, const AlgoContext& context)>
      make;
};

using AlgoRegistry = core::Registry<AlgoEntry>;

// A configuration-only entry (`make` empty): it can be checked, not trained.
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

// An entry for an algorithm class constructed as Algo(const Config&, const AlgoContext&).
template <class Config, class Algo>
AlgoEntry make_algo_entry(std::string description) {
  AlgoEntry entry = make_algo_entry<Config>(std::move(description));
  entry.make = [](const core::Json& config, const AlgoContext& context) {
    return std::unique_ptr<Algorithm>(
        std::make_unique<Algo>(core::parse_config<Config>(config, "algo"), context));
  };
  return entry;
}

}  // namespace smarl::algos
