// CRPO's hyperparameters: the shared on-policy ones, the constraint value Vh (as InforMARL-Lagr's)
// and the constraint threshold with its tolerance.
#pragma once

#include "algos/on_policy_config.h"

namespace smarl::algos {

struct CrpoConfig {
  OnPolicyConfig common;
  int Vh_gnn_layers = 1;
  double lr_Vh = 1e-3;
  // An agent's constraint is violated when its estimated constraint value exceeds
  // cost_limit + cost_tolerance (CRPO's d + η).
  double cost_limit = 0.0;
  double cost_tolerance = 0.05;

  template <class V>
  void visit(V& v) {
    common.visit(v);
    v("Vh_gnn_layers", Vh_gnn_layers, core::Range<int>{1, 16});
    v("lr_Vh", lr_Vh, core::Range<double>{0.0, 1.0});
    v("cost_limit", cost_limit, core::Range<double>{-1e6, 1e6});
    v("cost_tolerance", cost_tolerance, core::Range<double>{0.0, 1e6});
  }
};

}  // namespace smarl::algos
