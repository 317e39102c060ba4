#include "algos/builtin_algos.h"

#include "algos/crpo/crpo.h"
#include "algos/dgppo/dgppo.h"
#include "algos/hcbfcrpo/hcbfcrpo.h"
#include "algos/informarl/informarl.h"
#include "algos/informarl_lagr/informarl_lagr.h"

namespace smarl::algos {

void register_builtin_algos(AlgoRegistry& registry) {
  registry.add("dgppo", make_algo_entry<DgppoConfig, Dgppo>(
                            "DGPPO: PPO with a learned discrete graph CBF (ICLR 2025)"));
  registry.add("informarl", make_algo_entry<InformarlConfig, Informarl>(
                                "InforMARL: MAPPO with the GNN; cost_weight > 0 is the Penalty "
                                "baseline"));
  registry.add("informarl_lagr",
               make_algo_entry<InformarlLagrConfig, InformarlLagr>(
                   "InforMARL-Lagrangian: MAPPO-L with per-agent, per-cost multipliers"));
  registry.add("hcbfcrpo", make_algo_entry<DgppoConfig, Hcbfcrpo>(
                               "HCBF-CRPO: DGPPO's update with the hand-crafted CBF h(x)"));
  registry.add("crpo", make_algo_entry<CrpoConfig, Crpo>(
                           "CRPO: constraint steps while an agent's constraint value exceeds "
                           "its limit, task steps otherwise"));
}

}  // namespace smarl::algos
