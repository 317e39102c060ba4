// Safety is learned: on HazardCorridor (tests/testing/hazard_corridor_env.h) an unsafe region lies
// between every agent and its goal. Unconstrained InforMARL measurably learns to drive through it;
// DGPPO measurably learns to stop before it while still improving its reward over the untrained
// policy. Both are asserted on the trainer's own metrics file (its evaluations on fixed episodes).
#include <filesystem>
#include <iostream>
#include <map>
#include <sstream>

#include <gtest/gtest.h>

#include "core/metrics.h"
#include "experiments/trainer.h"
#include "tests/testing/hazard_corridor_env.h"

namespace smarl::experiments {
namespace {

namespace fs = std::filesystem;

struct HazardConfig {
  template <class V>
  void visit(V&) {}
};

Registries registries_with_hazard_corridor() {
  Registries registries = make_builtin_registries();
  envs::EnvEntry entry;
  entry.description = "test env: an unsafe region between the agent and its goal";
  entry.defaults = [] { return core::Json::object(); };
  entry.validate = [](const core::Json& config, const std::string& path) {
    core::parse_config<HazardConfig>(config, path);
  };
  entry.make = [](const core::Json&, const envs::EnvBuildOptions& options) {
    return std::unique_ptr<envs::VecEnv>(std::make_unique<testing::HazardCorridorEnv>(options.num_envs));
  };
  registries.envs.add("HazardCorridor", std::move(entry));
  return registries;
}

struct Outcome {
  double initial_reward, initial_safe, final_reward, final_safe;
};

Outcome train_on_corridor(const std::string& algo, int seed) {
  const fs::path root = fs::temp_directory_path() / ("smarl_safety_learning_" + algo);
  fs::remove_all(root);
  const Registries registries = registries_with_hazard_corridor();
  core::Json doc = core::Json::parse(R"({
    "name": "safety",
    "env": {"id": "HazardCorridor"},
    "algo": {"id": "informarl", "batch_size": 256, "epoch_ppo": 4, "use_rnn": false},
    "train": {"iterations": 40, "num_envs": 16, "eval_every": 40, "eval_episodes": 16,
              "save_every": 0, "seed": 0, "num_threads": 1}})");
  doc["algo"]["id"] = algo;
  doc["train"]["seed"] = seed;
  doc["train"]["runs_dir"] = root.string();
  std::ostringstream log;
  const auto result = train(parse_experiment(doc, registries), registries, TrainOptions{"", false}, log);
  const auto rows = core::read_jsonl_metrics(result.run_dir + "/metrics.jsonl");
  fs::remove_all(root);
  return {rows.front().get("eval/reward"), rows.front().get("eval/safe_rate"), rows.back().get("eval/reward"),
          rows.back().get("eval/safe_rate")};
}

// Mean over seeds 0, 1, 2 of each algorithm's untrained (iteration 0) and final evaluation; each
// algorithm is trained once per test binary (both tests compare with unconstrained InforMARL).
Outcome mean_over_three_seeds(const std::string& algo) {
  static std::map<std::string, Outcome> trained;
  if (const auto it = trained.find(algo); it != trained.end()) return it->second;
  Outcome mean{0, 0, 0, 0};
  for (int seed = 0; seed < 3; ++seed) {
    const auto o = train_on_corridor(algo, seed);
    std::cout << "safety learning: " << algo << " seed " << seed << ": eval reward " << o.initial_reward
              << " -> " << o.final_reward << ", safe rate " << o.initial_safe << " -> " << o.final_safe << "\n";
    mean.initial_reward += o.initial_reward / 3;
    mean.initial_safe += o.initial_safe / 3;
    mean.final_reward += o.final_reward / 3;
    mean.final_safe += o.final_safe / 3;
  }
  trained[algo] = mean;
  return mean;
}

// Measured on one machine (40 iterations; eval reward untrained → final, safe rate), seeds 0/1/2:
//   informarl  −6.51 → −3.42, −6.40 → −4.36, −6.40 → −2.16; safe 1 → 0, 0, 0
//   dgppo      −6.51 → −5.07, −6.40 → −6.28, −6.40 → −4.47; safe 1 → 1, 1, 1
// (staying at the start scores about −6.4, the safe optimum about −4.2, the goal about −2). The
// margins allow one seed of three to come out otherwise on another machine (float rounding
// changes a run's course; with 60 iterations one DGPPO seed of four drove through,
// docs/research-notes.md): unconstrained safe rate ≤ 0.34 with a reward gain ≥ 1.5 (measured 0
// and 2.96); DGPPO safe rate ≥ 0.66 (1.0) with a reward gain ≥ 0.5 (1.17), and DGPPO safer by
// ≥ 0.5.
TEST(SafetyLearning, UnconstrainedInformarlDrivesThroughTheHazardAndDgppoStopsBeforeIt) {
  const Outcome free = mean_over_three_seeds("informarl");
  EXPECT_EQ(free.initial_safe, 1.0);  // the untrained policy hardly moves
  EXPECT_LE(free.final_safe, 0.34);
  EXPECT_GE(free.final_reward, free.initial_reward + 1.5);
  const Outcome dgppo = mean_over_three_seeds("dgppo");
  EXPECT_GE(dgppo.final_safe, 0.66);
  EXPECT_GE(dgppo.final_reward, dgppo.initial_reward + 0.5);
  EXPECT_GE(dgppo.final_safe - free.final_safe, 0.5);
  EXPECT_LT(dgppo.final_reward, free.final_reward);  // the price of safety: the goal is not reached
}

// The other mechanisms act here too, less reliably (seeds 0/1/2 measured, final safe rate):
// HCBF-CRPO 1, 1, 0 (its hand-crafted h(x_{t+1}) depends on the action on this single
// integrator); InforMARL-Lagrangian 0.69, 1, 1 (with the reference's lr_lagr 1e-7 the multiplier
// stays at 0.5: a fixed weight on the normalised constraint advantage). Asserted: each is safer
// on average than the unconstrained row by at least 0.3, one seed of three (measured 0.67 and
// 0.90).
TEST(SafetyLearning, HcbfCrpoAndTheLagrangianEndSaferThanUnconstrainedInformarl) {
  const Outcome free = mean_over_three_seeds("informarl");
  for (const std::string algo : {"hcbfcrpo", "informarl_lagr"}) {
    const Outcome o = mean_over_three_seeds(algo);
    EXPECT_GE(o.final_safe - free.final_safe, 0.3) << algo;
  }
}

}  // namespace
}  // namespace smarl::experiments
