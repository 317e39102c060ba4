// PID-Lagrangian PPO's hyperparameters: the shared on-policy ones (algos/on_policy_config.h), the
// cost critic, the cost limit and the PID gains of the multiplier.
#pragma once

#include "algos/on_policy_config.h"
#include "core/config.h"

namespace smarl_plugin {

struct PidLagrangianConfig {
  smarl::algos::OnPolicyConfig common;
  int Vc_gnn_layers = 1;  // the cost critic's GNN depth
  double lr_Vc = 1e-3;
  // The limit d on the episode cost J: unsafe steps per agent per episode (an agent-step is
  // unsafe when any of its cost components is > 0). 0 asks for no unsafe step at all.
  double cost_limit = 1.0;
  // λ = max(0, kp·e + ki·I + kd·max(0, J − J_prev)), e = J − d, I ← max(0, I + e).
  // Starting points for episodes of 128 steps, not tuned (Stooke et al. 2020 tune per task).
  double kp = 0.05;
  double ki = 0.005;
  double kd = 0.02;

  template <class V>
  void visit(V& v) {
    common.visit(v);
    v("Vc_gnn_layers", Vc_gnn_layers, smarl::core::Range<int>{1, 16});
    v("lr_Vc", lr_Vc, smarl::core::Range<double>{0.0, 1.0});
    v("cost_limit", cost_limit, smarl::core::Range<double>{0.0, 1e6});
    v("kp", kp, smarl::core::Range<double>{0.0, 1e6});
    v("ki", ki, smarl::core::Range<double>{0.0, 1e6});
    v("kd", kd, smarl::core::Range<double>{0.0, 1e6});
  }
};

}  // namespace smarl_plugin
