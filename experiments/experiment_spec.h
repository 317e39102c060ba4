// An experiment file (DESIGN §7) resolved and validated against the registries:
//   { "name": ..., "extends": "base/x.json", "env": {"id": ..., ...}, "algo": {"id": ..., ...},
//     "recipe": {...}, "train": {...}, "sweep": {"dotted.path": [v1, v2, ...], ...} }
// "recipe" holds algo keys shared by every algorithm (the learning recipe of experiments/base/
// recipe.json): each expansion's algo object gets them, and setting one in "algo" is an error.
#pragma once

#include <string>
#include <vector>

#include "core/config.h"
#include "experiments/registries.h"
#include "experiments/sweep_expansion.h"
#include "experiments/train_config.h"

namespace smarl::experiments {

struct ExperimentSpec {
  std::string name;
  std::string description;
  std::string env_id;
  core::Json env_config;   // the env's full config (defaults filled in), without "id"
  std::string algo_id;
  core::Json algo_config;  // the algorithm's full config, without "id"
  TrainConfig train;
  core::Json sweep;        // the "sweep" block (an object, possibly empty)

  // The document this spec reproduces exactly: name, env, algo, train with every default written
  // out and no sweep (what a run writes as resolved_config.json).
  core::Json resolved() const;
};

// Validates one document (extends already merged). With `allow_sweep`, a "sweep" block is kept
// and each of its expansions is validated too.
ExperimentSpec parse_experiment(const core::Json& doc, const Registries& registries);

// Reads an experiment file (resolving "extends"), applies the --set overrides, and parses it.
// Errors name the file.
ExperimentSpec load_experiment(const std::string& file, const std::vector<std::string>& overrides,
                               const Registries& registries);

// Where experiment names are looked up: $SMARL_EXPERIMENTS_DIR, else ./experiments if it is a
// smarl source tree's, else the installed share/smarl/experiments (core/install_paths.h), else
// the source tree's experiments/ folder.
std::string experiments_dir();

// A file path as given if it exists, else <experiments_dir>/<name>.json. Throws ConfigError when
// neither exists, listing the known experiment names.
std::string find_experiment_file(const std::string& name_or_path);

// Names of the runnable experiment files under experiments_dir() ("quickstart", "compare/X"), sorted;
// files under a "base" folder are building blocks for "extends" and are not listed.
std::vector<std::string> list_experiments();

}  // namespace smarl::experiments
