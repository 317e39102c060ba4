#include "algos/builtin_algos.h"

#include "algos/dgppo/dgppo.h"

namespace smarl::algos {

void register_builtin_algos(AlgoRegistry& registry) {
  registry.add("dgppo", make_algo_entry<DgppoConfig, Dgppo>(
                            "DGPPO: PPO with a learned discrete graph CBF (ICLR 2025)"));
}

}  // namespace smarl::algos
