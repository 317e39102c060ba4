// Hyperparameters shared by every on-policy algorithm (spec/algos.md §3.2, §3.6), with the
// reference's effective defaults (train.py's CLI values where they override the class defaults).
#pragma once

#include <string>

#include "core/config.h"

namespace smarl::algos {

struct OnPolicyConfig {
  double gamma = 0.99;
  double gae_lambda = 0.95;
  double clip_eps = 0.25;
  double coef_ent = 0.01;
  double max_grad_norm = 2.0;
  double lr_actor = 3e-4;
  double lr_Vl = 1e-3;
  int batch_size = 16384;  // transitions per minibatch (whole episodes: batch_size / T envs)
  int epoch_ppo = 1;
  int rnn_step = 16;       // chunk length of the recurrent re-evaluation in the updates
  bool use_rnn = true;
  int rnn_layers = 1;
  bool use_lstm = false;
  int actor_gnn_layers = 2;
  int Vl_gnn_layers = 2;
  // The entropy estimate's noise: "fixed" (the reference: one draw for the whole run) or
  // "resample" (a fresh draw at every evaluation).
  std::string entropy_noise = "fixed";
  // Our addition, off in the reference: make the actor equivariant under the env's 180° rotation
  // symmetry (EnvSpec::point_reflection; models/policy.h), so that no state-independent action
  // bias can be learned. An env without that symmetry is a configuration error.
  bool equivariant_actor = false;
  // Our addition, "constant" in the reference: every network's learning rate over the run,
  // "constant" or "linear" (from its configured value at iteration 0 down to lr/K at the last of K
  // iterations, lr·(1 − k/K), as CleanRL's anneal_lr; NetworkOptimizer::set_lr_scale).
  std::string lr_schedule = "constant";

  template <class V>
  void visit(V& v) {
    v("gamma", gamma, core::Range<double>{0.0, 1.0});
    v("gae_lambda", gae_lambda, core::Range<double>{0.0, 1.0});
    v("clip_eps", clip_eps, core::Range<double>{0.0, 10.0});
    v("coef_ent", coef_ent, core::Range<double>{0.0, 100.0});
    v("max_grad_norm", max_grad_norm, core::Range<double>{1e-8, 1e8});
    v("lr_actor", lr_actor, core::Range<double>{0.0, 1.0});
    v("lr_Vl", lr_Vl, core::Range<double>{0.0, 1.0});
    v("batch_size", batch_size, core::Range<int>{1, 1 << 30});
    v("epoch_ppo", epoch_ppo, core::Range<int>{1, 1000});
    v("rnn_step", rnn_step, core::Range<int>{1, 1 << 20});
    v("use_rnn", use_rnn);
    v("rnn_layers", rnn_layers, core::Range<int>{1, 16});
    v("use_lstm", use_lstm);
    v("actor_gnn_layers", actor_gnn_layers, core::Range<int>{1, 16});
    v("Vl_gnn_layers", Vl_gnn_layers, core::Range<int>{1, 16});
    v("entropy_noise", entropy_noise, core::OneOf{{"fixed", "resample"}});
    v("equivariant_actor", equivariant_actor);
    v("lr_schedule", lr_schedule, core::OneOf{{"constant", "linear"}});
  }
};

}  // namespace smarl::algos
