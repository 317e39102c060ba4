// The smarl CLI is a set of subcommands; each file in tools/cli/ adds one to the app. A command's
// `add` declares its options on a CLI11 subcommand and returns the function that runs it once the
// command line is parsed and the plugins are loaded.
#pragma once

#include <functional>
#include <string>
#include <vector>

#include <CLI/CLI.hpp>

#include "experiments/registries.h"

namespace smarl::cli {

// --set values of a command that changes only the env: "env.key=value" -> "key=value" (for
// EvalRunOptions::env_overrides); anything else is a ConfigError naming the command.
std::vector<std::string> env_overrides_of(const std::vector<std::string>& assignments,
                                          const std::string& command);

// Runs a parsed command; returns the process exit code.
using RunFn = std::function<int(Registries& registries)>;

struct Command {
  CLI::App* app = nullptr;
  RunFn run;
};

Command add_list_command(CLI::App& root);
Command add_check_command(CLI::App& root);
// `plugins` (the root's --plugin values) is passed on to the runs of `bench train`.
Command add_bench_command(CLI::App& root, const std::vector<std::string>* plugins);
// `plugins` (the root's --plugin values) is passed on to the ranks of `train --nproc`.
Command add_train_command(CLI::App& root, const std::vector<std::string>* plugins);
Command add_eval_command(CLI::App& root);
Command add_export_command(CLI::App& root);
// `plugins` (the root's --plugin values, filled in by parsing) is passed on to the sweep's runs.
Command add_sweep_command(CLI::App& root, const std::vector<std::string>* plugins);
Command add_report_command(CLI::App& root);
Command add_archive_command(CLI::App& root);
Command add_scaling_command(CLI::App& root, const std::vector<std::string>* plugins);
Command add_select_command(CLI::App& root);
Command add_average_command(CLI::App& root);
// smarl bench env (tools/cli/bench_env.cc), added by add_bench_command.
Command add_bench_env(CLI::App& bench);
// smarl bench bullet (tools/cli/bench_bullet.cc), added by add_bench_command.
Command add_bench_bullet(CLI::App& bench);
// smarl bench models (tools/cli/bench_models.cc), added by add_bench_command.
Command add_bench_models(CLI::App& bench);
// smarl bench deploy (tools/cli/bench_deploy.cc), added by add_bench_command.
Command add_bench_deploy(CLI::App& bench);
// smarl bench eval (tools/cli/bench_eval.cc), added by add_bench_command.
Command add_bench_eval(CLI::App& bench);
// smarl bench train (tools/cli/bench_train.cc), added by add_bench_command.
Command add_bench_train(CLI::App& bench, const std::vector<std::string>* plugins);

}  // namespace smarl::cli
