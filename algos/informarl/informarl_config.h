// InforMARL's hyperparameters (spec/algos.md §3.2): the shared on-policy ones plus the optional cost
// penalty (the paper's "Penalty" baseline) and its schedule.
#pragma once

#include "algos/on_policy_config.h"

namespace smarl::algos {

struct InformarlConfig {
  OnPolicyConfig common;
  double cost_weight = 0.0;    // β: l = −r + β·Σ_agents Σ_components max(h, 0)
  bool cost_schedule = false;  // β ×5 at 50% and ×5 again at 75% of the iterations

  template <class V>
  void visit(V& v) {
    common.visit(v);
    v("cost_weight", cost_weight, core::Range<double>{0.0, 1e6});
    v("cost_schedule", cost_schedule);
  }
};

}  // namespace smarl::algos
