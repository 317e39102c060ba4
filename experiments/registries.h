// Every registry of a smarl process, and the loading of out-of-tree plugins.
//
// A plugin is a shared library exporting
//   extern "C" void smarl_register(smarl::Registries& registries);
// which adds its envs and algorithms; it is loaded with `smarl --plugin lib.so ...`.
#pragma once

#include <string>

#include "algos/algo_registry.h"
#include "envs/env_registry.h"

namespace smarl {

struct Registries {
  envs::EnvRegistry envs{"env"};
  algos::AlgoRegistry algos{"algo"};
};

namespace experiments {

// The built-in envs and algorithms.
Registries make_builtin_registries();

// dlopen()s `path` and calls its smarl_register. Throws core::Error when the file cannot be loaded
// or lacks the symbol, and RegistryError when it registers an id twice.
void load_plugin(const std::string& path, Registries& registries);

}  // namespace experiments
}  // namespace smarl

// The entry point a plugin defines.
extern "C" void smarl_register(smarl::Registries& registries);
