// InforMARL-Lagrangian's hyperparameters (spec/algos.md §3.3): the shared on-policy ones plus the
// constraint value Vh and the per-agent, per-cost Lagrange multipliers.
#pragma once

#include "algos/on_policy_config.h"

namespace smarl::algos {

struct InformarlLagrConfig {
  OnPolicyConfig common;
  int Vh_gnn_layers = 1;
  double lr_Vh = 1e-3;
  double lagr_init = 0.5;  // train.py's value (the class default is 0.78)
  double lr_lagr = 1e-7;

  template <class V>
  void visit(V& v) {
    common.visit(v);
    v("Vh_gnn_layers", Vh_gnn_layers, core::Range<int>{1, 16});
    v("lr_Vh", lr_Vh, core::Range<double>{0.0, 1.0});
    v("lagr_init", lagr_init, core::Range<double>{0.0, 1e6});
    v("lr_lagr", lr_lagr, core::Range<double>{0.0, 1e3});
  }
};

}  // namespace smarl::algos
