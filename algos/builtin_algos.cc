#include "algos/builtin_algos.h"

namespace smarl::algos {

void register_builtin_algos(AlgoRegistry& registry) {
  (void)registry;
}

}  // namespace smarl::algos
