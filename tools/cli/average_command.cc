// smarl average DIR [--from F] : every finished run under DIR gets RUN/averaged, its actor
// averaged over the scheduled checkpoints from a share of training on, for `smarl eval
// --averaged` and `smarl scaling DIR --checkpoints averaged` (experiments/checkpoint_averaging.h).
#include <iostream>
#include <memory>
#include <string>

#include "experiments/checkpoint_averaging.h"
#include "tools/cli/command.h"

namespace smarl::cli {

namespace {
struct AverageCommandOptions {
  std::string dir;
  experiments::AveragingOptions averaging;
};
}  // namespace

Command add_average_command(CLI::App& root) {
  auto o = std::make_shared<AverageCommandOptions>();
  CLI::App* app = root.add_subcommand(
      "average",
      "Average each finished run's actor over its checkpoints from a share of training on "
      "(for `smarl eval --averaged` and `smarl scaling --checkpoints averaged`)");
  app->add_option("dir", o->dir, "Folder holding run folders (e.g. runs/generalise_LidarTarget)")
      ->required()
      ->check(CLI::ExistingDirectory);
  app->add_option("--from", o->averaging.from,
                  "Averaged: the scheduled checkpoints from this share of training on (0 to 1)")
      ->check(CLI::Range(0.0, 1.0));
  return {app, [o](Registries& registries) {
            const auto averaging = experiments::average_checkpoints(
                o->dir, o->averaging, registries,
                [](const std::string& line) { std::cout << line << std::endl; });
            for (const auto& run : averaging.skipped) {
              std::cout << "note: " << run << " is unfinished or has no checkpoint; left out\n";
            }
            for (const auto& run : averaging.runs) {
              std::cout << run.label << " seed " << run.seed << ": "
                        << experiments::averaged_dir(run.run_dir) << " (checkpoints "
                        << run.checkpoints.front() << "-" << run.checkpoints.back() << ", "
                        << run.checkpoints.size() << ")\n";
            }
            std::cout << "average: " << averaging.runs.size() << " runs\n";
            return 0;
          }};
}

}  // namespace smarl::cli
