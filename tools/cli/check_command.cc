// smarl check FILE... : validates experiment files (extends, keys, types, ranges, ids, every sweep
// expansion) and builds each expansion's algorithm once, as `smarl sweep` does before its first
// run, without training anything.
#include <iostream>
#include <memory>

#include "experiments/experiment_spec.h"
#include "experiments/sweep_runner.h"
#include "tools/cli/command.h"

namespace smarl::cli {

namespace {
struct CheckOptions {
  std::vector<std::string> files;
  std::vector<std::string> overrides;
};
}  // namespace

Command add_check_command(CLI::App& root) {
  auto options = std::make_shared<CheckOptions>();
  CLI::App* app = root.add_subcommand("check", "Validate experiment files against the registries");
  app->add_option("files", options->files, "Experiment files or names")->required();
  app->add_option("--set", options->overrides, "Override a value: key.path=value (repeatable)");
  return {app, [options](Registries& registries) {
            int failures = 0;
            for (const auto& name : options->files) {
              try {
                const std::string file = experiments::find_experiment_file(name);
                const auto spec =
                    experiments::load_experiment(file, options->overrides, registries);
                experiments::SweepOptions sweep;
                sweep.overrides = options->overrides;
                sweep.accept_configuration_only = true;
                const size_t runs = experiments::plan_sweep(file, sweep, registries).runs.size();
                std::cout << "ok: " << file << " (" << spec.env_id << ", " << spec.algo_id << ", "
                          << runs << (runs == 1 ? " run" : " runs") << ")\n";
              } catch (const core::Error& e) {
                std::cerr << "smarl: error: " << e.what() << "\n";
                ++failures;
              }
            }
            return failures == 0 ? 0 : 2;
          }};
}

}  // namespace smarl::cli
