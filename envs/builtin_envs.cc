#include "envs/builtin_envs.h"

namespace smarl::envs {

void register_builtin_envs(EnvRegistry& registry) {
  (void)registry;
}

}  // namespace smarl::envs
