#pragma once

#include "algos/algo_registry.h"

namespace smarl::algos {

// Adds every built-in algorithm, one line each (algos/builtin_algos.cc).
void register_builtin_algos(AlgoRegistry& registry);

}  // namespace smarl::algos
