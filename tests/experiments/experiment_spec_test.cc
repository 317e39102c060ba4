#include "experiments/experiment_spec.h"
#include "experiments/sweep_runner.h"

#include <algorithm>
#include <set>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

#include "algos/on_policy_config.h"
#include "tests/testing/test_paths.h"

namespace smarl::experiments {
namespace {

using core::ConfigError;
using core::Json;
using ::testing::HasSubstr;

class ExperimentSpecTest : public ::testing::Test {
 protected:
  void SetUp() override { load_plugin(testing::kTestPlugin, registries_); }

  ConfigError error_of(const std::string& text) {
    try {
      parse_experiment(Json::parse(text), registries_);
    } catch (const ConfigError& e) {
      return e;
    }
    ADD_FAILURE() << "no error for " << text;
    return ConfigError("", "");
  }

  Registries registries_;
};

TEST_F(ExperimentSpecTest, FillsDefaultsAndKeepsOverrides) {
  const auto spec = parse_experiment(Json::parse(R"({
      "name": "t", "env": {"id": "PluginEnv", "num_agents": 8},
      "algo": {"id": "plugin_algo", "lr": 0.01}, "train": {"iterations": 3, "seed": 5}})"),
                                     registries_);
  EXPECT_EQ(spec.name, "t");
  EXPECT_EQ(spec.env_id, "PluginEnv");
  EXPECT_EQ(spec.env_config, Json::parse(R"({"num_agents": 8})"));
  EXPECT_EQ(spec.algo_config, Json::parse(R"({"layers": 2, "lr": 0.01})"));
  EXPECT_EQ(spec.train.iterations, 3);
  EXPECT_EQ(spec.train.seed, 5);
  EXPECT_EQ(spec.train.num_envs, TrainConfig{}.num_envs);
  // The resolved document parses back to the same spec.
  const auto again = parse_experiment(spec.resolved(), registries_);
  EXPECT_EQ(again.resolved(), spec.resolved());
  EXPECT_EQ(spec.resolved()["algo"]["id"], "plugin_algo");
  EXPECT_EQ(spec.resolved()["train"]["iterations"], 3);
}

TEST_F(ExperimentSpecTest, ErrorsNameTheKey) {
  EXPECT_EQ(error_of(R"({"name": "t", "env": {"id": "PluginEnv", "num_agent": 8},
                         "algo": {"id": "plugin_algo"}})")
                .path(),
            "env.num_agent");
  EXPECT_THAT(error_of(R"({"name": "t", "env": {"id": "PluginEnv"},
                           "algo": {"id": "plugin_algo", "lr_actr": 1}})")
                  .what(),
              HasSubstr("algo.lr_actr: unknown key; allowed: lr, layers"));
  EXPECT_THAT(error_of(R"({"name": "t", "env": {"id": "PlugnEnv"}, "algo": {"id": "plugin_algo"}})")
                  .what(),
              HasSubstr("env.id: unknown env id 'PlugnEnv'; did you mean 'PluginEnv'?"));
  EXPECT_EQ(error_of(R"({"name": "t", "env": {"id": "PluginEnv"}, "algo": {"id": "plugin_algo"},
                         "trian": {}})")
                .path(),
            "trian");
  EXPECT_EQ(error_of(R"({"name": "t", "env": {"id": "PluginEnv"}, "algo": {"id": "plugin_algo"},
                         "train": {"num_envs": 0}})")
                .path(),
            "train.num_envs");
  EXPECT_EQ(error_of(R"({"env": {"id": "PluginEnv"}, "algo": {"id": "plugin_algo"}})").path(),
            "name");
  EXPECT_EQ(error_of(R"({"name": "t", "algo": {"id": "plugin_algo"}})").path(), "env");
  // A bad value inside a sweep is found even though the base document is valid.
  EXPECT_EQ(error_of(R"({"name": "t", "env": {"id": "PluginEnv"}, "algo": {"id": "plugin_algo"},
                         "sweep": {"algo.layers": [1, 99]}})")
                .path(),
            "algo.layers");
}

TEST_F(ExperimentSpecTest, SweepExpandsTheCartesianProduct) {
  const Json doc = Json::parse(R"({
      "name": "s", "env": {"id": "PluginEnv"}, "algo": {"id": "plugin_algo", "lr": 0.5},
      "train": {"seed": 0},
      "sweep": {"algo.layers": [1, 2], "train.seed": [0, 1, 2]}})");
  const auto runs = expand_sweep(doc);
  ASSERT_EQ(runs.size(), 6u);
  std::vector<std::pair<int, int>> seen;
  for (const auto& run : runs) {
    EXPECT_FALSE(run.contains("sweep"));
    EXPECT_EQ(run["algo"]["lr"], 0.5);
    seen.emplace_back(run["algo"]["layers"].get<int>(), run["train"]["seed"].get<int>());
  }
  EXPECT_EQ(seen, (std::vector<std::pair<int, int>>{{1, 0}, {1, 1}, {1, 2}, {2, 0}, {2, 1}, {2, 2}}));
  EXPECT_NO_THROW(parse_experiment(doc, registries_));
}

TEST_F(ExperimentSpecTest, SweepObjectMergesSameIdAndReplacesOtherId) {
  const Json doc = Json::parse(R"({
      "name": "s", "env": {"id": "PluginEnv"}, "algo": {"id": "a", "alpha": 10, "beta": 1},
      "sweep": {"algo": [{"beta": 2}, {"id": "a", "beta": 3}, {"id": "b", "gamma": 4}]}})");
  const auto runs = expand_sweep(doc);
  ASSERT_EQ(runs.size(), 3u);
  EXPECT_EQ(runs[0]["algo"], Json::parse(R"({"id": "a", "alpha": 10, "beta": 2})"));
  EXPECT_EQ(runs[1]["algo"], Json::parse(R"({"id": "a", "alpha": 10, "beta": 3})"));
  EXPECT_EQ(runs[2]["algo"], Json::parse(R"({"id": "b", "gamma": 4})"));
  EXPECT_THROW(expand_sweep(Json::parse(R"({"sweep": {"train.seed": []}})")), ConfigError);
  EXPECT_THROW(expand_sweep(Json::parse(R"({"sweep": {"train.seed": 3}})")), ConfigError);
}

TEST_F(ExperimentSpecTest, RecipeKeysReachEveryAlgorithmAndCannotBeSetApart) {
  const Json doc = Json::parse(R"({
      "name": "r", "env": {"id": "PluginEnv"}, "algo": {"id": "a", "beta": 1},
      "recipe": {"lr": 0.25, "layers": 3},
      "sweep": {"algo": [{"beta": 2}, {"id": "b", "gamma": 4}], "recipe.lr": [0.5, 0.75]}})");
  const auto runs = expand_sweep(doc);
  ASSERT_EQ(runs.size(), 4u);
  // Keys sorted: "algo" varies slowest, "recipe.lr" fastest.
  EXPECT_EQ(runs[0]["algo"], Json::parse(R"({"id": "a", "beta": 2, "lr": 0.5, "layers": 3})"));
  EXPECT_EQ(runs[1]["algo"], Json::parse(R"({"id": "a", "beta": 2, "lr": 0.75, "layers": 3})"));
  EXPECT_EQ(runs[2]["algo"], Json::parse(R"({"id": "b", "gamma": 4, "lr": 0.5, "layers": 3})"));
  EXPECT_EQ(runs[3]["algo"], Json::parse(R"({"id": "b", "gamma": 4, "lr": 0.75, "layers": 3})"));
  for (const auto& run : runs) EXPECT_FALSE(run.contains("recipe"));
  // The recipe reaches the parsed config, and the resolved document (no "recipe") parses back.
  const auto spec = parse_experiment(Json::parse(R"({
      "name": "r", "env": {"id": "PluginEnv"}, "algo": {"id": "plugin_algo"},
      "recipe": {"lr": 0.25}})"),
                                     registries_);
  EXPECT_EQ(spec.algo_config["lr"], 0.25);
  EXPECT_FALSE(spec.resolved().contains("recipe"));
  EXPECT_EQ(parse_experiment(spec.resolved(), registries_).resolved(), spec.resolved());
  // An algorithm that sets a recipe key itself is refused, naming the key.
  const auto apart = error_of(R"({"name": "r", "env": {"id": "PluginEnv"},
                                  "algo": {"id": "plugin_algo", "lr": 0.5}, "recipe": {"lr": 0.25}})");
  EXPECT_EQ(apart.path(), "algo.lr");
  EXPECT_THAT(apart.what(), HasSubstr("recipe key"));
  EXPECT_EQ(error_of(R"({"name": "r", "env": {"id": "PluginEnv"}, "algo": {"id": "plugin_algo"},
                         "sweep": {"algo": [{"id": "plugin_algo", "lr": 0.5}]},
                         "recipe": {"lr": 0.25}})")
                .path(),
            "algo.lr");
  EXPECT_EQ(error_of(R"({"name": "r", "env": {"id": "PluginEnv"}, "algo": {"id": "plugin_algo"},
                         "recipe": [1]})")
                .path(),
            "recipe");
}

TEST(ExperimentFiles, ShippedExperimentsAreFoundByName) {
  for (const auto& name : list_experiments()) {
    EXPECT_EQ(name.rfind("base/", 0), std::string::npos) << name;
    EXPECT_NO_THROW(find_experiment_file(name)) << name;
  }
  EXPECT_THROW(find_experiment_file("no_such_experiment_name"), ConfigError);
}

// Every shipped experiment (and each of its sweep's runs) validates against the built-ins, and
// each registered env has its comparison file with the six algorithm configurations × 3 seeds.
TEST(ExperimentFiles, ShippedExperimentsValidateAndEveryEnvHasAComparison) {
  const Registries registries = make_builtin_registries();
  const auto names = list_experiments();
  for (const auto& name : names) {
    // experiments/results holds reports and archived runs (their done.json, resolved_config.json).
    EXPECT_NE(name.rfind("results/", 0), 0u) << name;
    EXPECT_NO_THROW(load_experiment(find_experiment_file(name), {}, registries)) << name;
    // Every run of every file also builds (batch layout, RNN chunks), as `smarl check` checks.
    EXPECT_NO_THROW(plan_sweep(find_experiment_file(name), SweepOptions{}, registries)) << name;
  }
  for (const auto& env : registries.envs.ids()) {
    const std::string name = "compare/" + env;
    ASSERT_NE(std::find(names.begin(), names.end(), name), names.end()) << name;
    const auto doc = core::read_json_with_extends(find_experiment_file(name));
    const auto runs = expand_sweep(doc);
    ASSERT_EQ(runs.size(), 21u) << name;
    std::set<std::string> algos;
    for (const auto& run : runs) {
      EXPECT_EQ(run["env"]["id"], env);
      algos.insert(run["algo"]["id"].get<std::string>());
      EXPECT_NO_THROW(parse_experiment(run, registries)) << name;
    }
    EXPECT_EQ(algos, (std::set<std::string>{"crpo", "dgppo", "hcbfcrpo", "informarl",
                                            "informarl_lagr"}));
  }
}

// Whether `name` ends in `tail` (and is longer than it).
bool ends_with(const std::string& name, const std::string& tail) {
  return name.size() > tail.size() &&
         name.compare(name.size() - tail.size(), tail.size(), tail) == 0;
}

// The paper's claim is one hyperparameter set for every algorithm and env: every expansion of every
// comparison, ablation and generalisation file, and quickstart, resolves to the same train.* values
// (but the seed) and the same shared on-policy algo keys as base/recipe.json gives quickstart.
TEST(ExperimentFiles, EveryComparisonAblationAndGeneralisationRunSharesOneRecipe) {
  const Registries registries = make_builtin_registries();
  const auto shared_keys = core::config_to_json(algos::OnPolicyConfig{});
  auto shared_of = [&](const ExperimentSpec& spec) {
    Json train = core::config_to_json(spec.train);
    train.erase("seed");
    Json algo = Json::object();
    for (const auto& item : shared_keys.items()) algo[item.key()] = spec.algo_config.at(item.key());
    return Json{{"train", train}, {"algo", algo}};
  };
  const Json want = shared_of(load_experiment(find_experiment_file("quickstart"), {}, registries));
  // The recipe as base/recipe.json states it (a change of the file must show up here).
  EXPECT_EQ(want["algo"]["use_rnn"], false);
  EXPECT_EQ(want["algo"]["epoch_ppo"], 4);
  EXPECT_EQ(want["algo"]["batch_size"], 1024);
  EXPECT_EQ(want["train"]["iterations"], 500);
  EXPECT_EQ(want["train"]["num_envs"], 32);
  size_t checked = 0;
  std::set<std::string> algos;
  for (const auto& name : list_experiments()) {
    // (A *_lr_linear, *_2x, *_4x, *_8x, *_dense or *_margin file is the recipe with one key
    // changed, pinned by the next tests.)
    const bool variant = ends_with(name, "_lr_linear") || ends_with(name, "_2x") ||
                         ends_with(name, "_4x") || ends_with(name, "_8x") ||
                         ends_with(name, "_dense") || ends_with(name, "_margin");
    const bool shares = name.rfind("compare/", 0) == 0 || name.rfind("ablations/", 0) == 0 ||
                        name.rfind("generalise/", 0) == 0;
    if (!shares || variant) continue;
    for (const auto& run : expand_sweep(core::read_json_with_extends(find_experiment_file(name)))) {
      const auto spec = parse_experiment(run, registries);
      EXPECT_EQ(shared_of(spec), want) << name << " " << run["algo"].dump();
      algos.insert(spec.algo_id);
      ++checked;
    }
  }
  EXPECT_EQ(algos, (std::set<std::string>{"crpo", "dgppo", "hcbfcrpo", "informarl", "informarl_lagr"}));
  EXPECT_GE(checked, 13u * 21u);
}

// Every generalise/<study>_lr_linear is generalise/<study> with the linear learning-rate decay and
// nothing else changed: the same runs, seeds, envs and keys but one.
TEST(ExperimentFiles, TheLinearDecayStudiesChangeOnlyTheLearningRateSchedule) {
  const Registries registries = make_builtin_registries();
  std::vector<std::string> studies;
  for (const auto& name : list_experiments()) {
    const std::string tail = "_lr_linear";
    if (name.rfind("generalise/", 0) == 0 && ends_with(name, tail)) {
      studies.push_back(name.substr(0, name.size() - tail.size()));
    }
  }
  EXPECT_EQ(studies, (std::vector<std::string>{"generalise/LidarSpread_relative",
                                               "generalise/LidarTarget_relative_goal_clip",
                                               "generalise/MPESpread_relative"}));
  for (const std::string& env : studies) {
    const auto base = plan_sweep(find_experiment_file(env), SweepOptions{}, registries);
    const auto decay =
        plan_sweep(find_experiment_file(env + "_lr_linear"), SweepOptions{}, registries);
    ASSERT_EQ(decay.runs.size(), 6u) << env;
    ASSERT_EQ(base.runs.size(), decay.runs.size()) << env;
    for (size_t i = 0; i < decay.runs.size(); ++i) {
      const auto& a = base.runs[i].spec;
      const auto& b = decay.runs[i].spec;
      EXPECT_EQ(a.algo_id, b.algo_id);
      EXPECT_EQ(b.algo_config.at("lr_schedule"), "linear") << env << " " << decay.runs[i].label;
      EXPECT_EQ(a.algo_config.at("lr_schedule"), "constant");
      Json changed = b.algo_config;
      changed["lr_schedule"] = a.algo_config.at("lr_schedule");
      EXPECT_EQ(changed, a.algo_config) << env << " " << decay.runs[i].label;
      EXPECT_EQ(core::config_to_json(a.train), core::config_to_json(b.train)) << env;
      EXPECT_EQ(a.env_config, b.env_config) << env;
    }
  }
}

// `changed` is `base` with the train key `key` changed and nothing else: the same algorithm and
// its keys, env and other training keys.
void expect_only_train_key_differs(const ExperimentSpec& base, const ExperimentSpec& changed,
                                   const std::string& key, const std::string& label) {
  EXPECT_EQ(base.algo_id, changed.algo_id) << label;
  EXPECT_EQ(base.algo_config, changed.algo_config) << label;
  EXPECT_EQ(base.env_config, changed.env_config) << label;
  Json train = core::config_to_json(changed.train);
  train[key] = core::config_to_json(base.train).at(key);
  EXPECT_EQ(train, core::config_to_json(base.train)) << label;
}

// The sweep of generalise/LidarTarget_relative_goal_clip<suffix>.json (the clipped LidarTarget
// study and its variants); the plan keeps a pointer to `registries`.
SweepPlan plan_clip_study(const std::string& suffix, const Registries& registries) {
  return plan_sweep(find_experiment_file("generalise/LidarTarget_relative_goal_clip" + suffix),
                    SweepOptions{}, registries);
}

// generalise/LidarTarget_relative_goal_clip_2x, _4x and _8x are the clipped LidarTarget study with
// two, four and eight times the recipe's iterations for both algorithms and nothing else changed.
TEST(ExperimentFiles, TheLargerBudgetStudiesMultiplyOnlyTheIterations) {
  const Registries registries = make_builtin_registries();
  const auto base = plan_clip_study("", registries);
  for (const auto& [suffix, factor] :
       {std::pair<std::string, int>{"_2x", 2}, {"_4x", 4}, {"_8x", 8}}) {
    const auto more = plan_clip_study(suffix, registries);
    ASSERT_EQ(more.runs.size(), 6u) << suffix;
    ASSERT_EQ(base.runs.size(), more.runs.size());
    for (size_t i = 0; i < more.runs.size(); ++i) {
      const auto& a = base.runs[i].spec;
      const auto& b = more.runs[i].spec;
      EXPECT_EQ(b.train.iterations, factor * a.train.iterations) << suffix;
      expect_only_train_key_differs(a, b, "iterations", more.runs[i].label);
    }
  }
}

// generalise/LidarTarget_relative_goal_clip_dense and _2x_dense are the clipped LidarTarget study
// and its 2x budget with a checkpoint every 25 iterations instead of 100 and nothing else changed
// (so their runs train as the sparser studies' do).
TEST(ExperimentFiles, TheDenseStudiesChangeOnlyTheCheckpointInterval) {
  const Registries registries = make_builtin_registries();
  for (const auto& [sparse_suffix, dense_suffix] :
       {std::pair<std::string, std::string>{"", "_dense"}, {"_2x", "_2x_dense"}}) {
    const auto base = plan_clip_study(sparse_suffix, registries);
    const auto dense = plan_clip_study(dense_suffix, registries);
    ASSERT_EQ(dense.runs.size(), 6u) << dense_suffix;
    ASSERT_EQ(base.runs.size(), dense.runs.size());
    for (size_t i = 0; i < dense.runs.size(); ++i) {
      const auto& a = base.runs[i].spec;
      const auto& b = dense.runs[i].spec;
      EXPECT_EQ(a.train.save_every, 100) << sparse_suffix;
      EXPECT_EQ(b.train.save_every, 25) << dense_suffix;
      expect_only_train_key_differs(a, b, "save_every", dense_suffix + " " + dense.runs[i].label);
    }
  }
}

// `changed` is `base` with the algorithm key `key` set to `value` and nothing else: the same
// algorithm, other keys, training and env.
void expect_only_algo_key_differs(const ExperimentSpec& base, const ExperimentSpec& changed,
                                  const std::string& key, double value, const std::string& label) {
  ASSERT_EQ(base.algo_id, changed.algo_id) << label;
  EXPECT_DOUBLE_EQ(changed.algo_config.at(key).get<double>(), value) << label;
  Json restored = changed.algo_config;
  restored[key] = base.algo_config.at(key);
  EXPECT_EQ(restored, base.algo_config) << label;
  EXPECT_EQ(core::config_to_json(base.train), core::config_to_json(changed.train)) << label;
  EXPECT_EQ(base.env_config, changed.env_config) << label;
}

// generalise/LidarTarget_relative_goal_clip_strict (and _strict_crpo) is the clipped LidarTarget
// study with one key of each algorithm's safety condition made stricter (DGPPO alpha 10 -> 5, CRPO
// cost_tolerance 0.05 -> 0, or 0.025 in _strict_crpo) and nothing else changed: the same runs,
// seeds, envs and training.
TEST(ExperimentFiles, TheStrictStudyChangesOneSafetyKeyPerAlgorithm) {
  const Registries registries = make_builtin_registries();
  const auto base = plan_clip_study("", registries);
  const auto strict = plan_clip_study("_strict", registries);
  ASSERT_EQ(strict.runs.size(), 6u);
  ASSERT_EQ(base.runs.size(), strict.runs.size());
  for (size_t i = 0; i < strict.runs.size(); ++i) {
    const auto& a = base.runs[i].spec;
    ASSERT_TRUE(a.algo_id == "dgppo" || a.algo_id == "crpo") << a.algo_id;
    const bool dgppo = a.algo_id == "dgppo";
    const std::string key = dgppo ? "alpha" : "cost_tolerance";
    EXPECT_DOUBLE_EQ(a.algo_config.at(key).get<double>(), dgppo ? 10.0 : 0.05);
    expect_only_algo_key_differs(a, strict.runs[i].spec, key, dgppo ? 5.0 : 0.0,
                                 strict.runs[i].label);
  }
  // _strict_crpo: the clipped study's CRPO runs (its sweep entries 3-5) with the tolerance halved.
  const auto halved = plan_clip_study("_strict_crpo", registries);
  ASSERT_EQ(halved.runs.size(), 3u);
  for (size_t i = 0; i < halved.runs.size(); ++i) {
    ASSERT_EQ(base.runs[3 + i].spec.algo_id, "crpo");
    expect_only_algo_key_differs(base.runs[3 + i].spec, halved.runs[i].spec, "cost_tolerance",
                                 0.025, halved.runs[i].label);
  }
}

// generalise/LidarTarget_relative_goal_clip_2x_dense_margin is the 2x dense study's DGPPO runs with
// the CBF advantage's margin cbf_eps 0.01 -> 0.1, and _half_2x_dense the whole 2x dense study with
// the agent-goal edge clipped at 0.5 instead of 1: one key each, nothing else changed.
TEST(ExperimentFiles, TheMarginAndHalfClipStudiesChangeOneKeyOfTheDenseStudy) {
  const Registries registries = make_builtin_registries();
  const auto base = plan_clip_study("_2x_dense", registries);
  ASSERT_EQ(base.runs.size(), 6u);
  const auto margin = plan_clip_study("_2x_dense_margin", registries);
  ASSERT_EQ(margin.runs.size(), 3u);
  for (size_t i = 0; i < margin.runs.size(); ++i) {
    ASSERT_EQ(base.runs[i].spec.algo_id, "dgppo");
    EXPECT_DOUBLE_EQ(base.runs[i].spec.algo_config.at("cbf_eps").get<double>(), 0.01);
    expect_only_algo_key_differs(base.runs[i].spec, margin.runs[i].spec, "cbf_eps", 0.1,
                                 margin.runs[i].label);
  }
  const auto half = plan_clip_study("_half_2x_dense", registries);
  ASSERT_EQ(half.runs.size(), base.runs.size());
  for (size_t i = 0; i < half.runs.size(); ++i) {
    const auto& a = base.runs[i].spec;
    const auto& b = half.runs[i].spec;
    EXPECT_EQ(a.algo_id, b.algo_id);
    EXPECT_EQ(a.algo_config, b.algo_config) << half.runs[i].label;
    EXPECT_EQ(core::config_to_json(a.train), core::config_to_json(b.train)) << half.runs[i].label;
    EXPECT_DOUBLE_EQ(a.env_config.at("goal_edge_clip").get<double>(), 1.0);
    EXPECT_DOUBLE_EQ(b.env_config.at("goal_edge_clip").get<double>(), 0.5);
    Json restored = b.env_config;
    restored["goal_edge_clip"] = a.env_config.at("goal_edge_clip");
    EXPECT_EQ(restored, a.env_config) << half.runs[i].label;
  }
}

// The paper's "baselines with twice the samples still lose": budget/LidarSpread_baselines_2x runs
// the six baseline rows of compare/LidarSpread with twice the recipe's iterations (so twice the
// env steps and gradient steps) and nothing else changed; DGPPO is not in it (its 1x runs are).
TEST(ExperimentFiles, TwiceTheSamplesFileDoublesOnlyTheBaselinesIterations) {
  const Registries registries = make_builtin_registries();
  const auto once = plan_sweep(find_experiment_file("compare/LidarSpread"), SweepOptions{}, registries);
  const auto twice =
      plan_sweep(find_experiment_file("budget/LidarSpread_baselines_2x"), SweepOptions{}, registries);
  ASSERT_EQ(twice.runs.size(), 18u);
  size_t matched = 0;
  for (const auto& run : twice.runs) {
    EXPECT_NE(run.spec.algo_id, "dgppo");
    EXPECT_EQ(run.spec.train.iterations, 1000);
    for (const auto& base : once.runs) {
      if (base.spec.algo_id != run.spec.algo_id || base.spec.algo_config != run.spec.algo_config ||
          base.spec.train.seed != run.spec.train.seed) {
        continue;
      }
      EXPECT_EQ(base.spec.train.iterations * 2, run.spec.train.iterations);
      Json a = core::config_to_json(base.spec.train), b = core::config_to_json(run.spec.train);
      a.erase("iterations");
      b.erase("iterations");
      EXPECT_EQ(a, b) << run.label;
      EXPECT_EQ(base.spec.env_config, run.spec.env_config) << run.label;
      ++matched;
    }
  }
  EXPECT_EQ(matched, 18u);  // each run is a 1x run with twice the iterations
}

// `--set recipe.KEY=VALUE` on a sweep reaches every run, over a "recipe" axis too (the command line
// wins over the sweep's values), while `--set algo.KEY` on a recipe key is refused.
TEST(ExperimentFiles, RecipeOverridesReachEveryRunOfASweep) {
  const Registries registries = make_builtin_registries();
  SweepOptions options;
  options.overrides = {"recipe.lr_actor=0.0001"};
  const auto compare = plan_sweep(find_experiment_file("compare/LidarSpread"), options, registries);
  ASSERT_EQ(compare.runs.size(), 21u);
  for (const auto& run : compare.runs) EXPECT_EQ(run.spec.algo_config["lr_actor"], 1e-4) << run.label;
  options.overrides = {"recipe.batch_size=2048"};
  const auto scan = plan_sweep(find_experiment_file("scan/recipe_LidarSpread"), options, registries);
  ASSERT_EQ(scan.runs.size(), 21u);
  for (const auto& run : scan.runs) EXPECT_EQ(run.spec.algo_config["batch_size"], 2048) << run.label;
  options.overrides = {"algo.lr_actor=0.0001"};
  try {
    plan_sweep(find_experiment_file("compare/LidarSpread"), options, registries);
    ADD_FAILURE() << "no error for --set algo.lr_actor";
  } catch (const ConfigError& e) {
    EXPECT_EQ(e.path(), "algo.lr_actor");
  }
}

}  // namespace
}  // namespace smarl::experiments
