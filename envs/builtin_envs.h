#pragma once

#include "envs/env_registry.h"

namespace smarl::envs {

// Adds every built-in env, one line each (envs/builtin_envs.cc).
void register_builtin_envs(EnvRegistry& registry);

}  // namespace smarl::envs
