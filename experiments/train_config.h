// The "train" section of an experiment file: how long and how wide to train, and where to log.
#pragma once

#include <cstdint>
#include <string>

#include "core/config.h"

namespace smarl::experiments {

struct TrainConfig {
  int iterations = 1000;      // training iterations (one collect + one update each)
  int num_envs = 16;          // B, parallel training envs
  int eval_every = 50;        // iterations between evaluations (0: only at the end)
  int eval_episodes = 32;     // fixed-seed deterministic episodes per evaluation
  int save_every = 100;       // iterations between checkpoints (0: only at the end)
  int64_t seed = 0;           // the root of every random stream of the run
  int num_threads = 0;        // CPU threads for envs and networks (0: one per core)
  std::string device = "cpu";  // "cpu" or "cuda[:i]" (a CUDA build of LibTorch)
  std::string runs_dir = "runs";

  template <class V>
  void visit(V& v) {
    v("iterations", iterations, core::Range<int>{1, 100'000'000});
    v("num_envs", num_envs, core::Range<int>{1, 1 << 20});
    v("eval_every", eval_every, core::at_least(0));
    v("eval_episodes", eval_episodes, core::Range<int>{1, 1 << 20});
    v("save_every", save_every, core::at_least(0));
    v("seed", seed, core::Range<int64_t>{0, (int64_t{1} << 62)});
    v("num_threads", num_threads, core::Range<int>{0, 1024});
    v("device", device);
    v("runs_dir", runs_dir);
  }
};

}  // namespace smarl::experiments
