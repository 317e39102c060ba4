// smarl select DIR [--episodes E] [--seed S] [--from F] : a checkpoint of every finished run under
// DIR chosen on held-out episodes at the trained agent count, for `smarl scaling DIR --checkpoints
// selected` (experiments/checkpoint_selection.h).
#include <cstdio>
#include <iostream>
#include <memory>
#include <string>

#include "experiments/checkpoint_selection.h"
#include "experiments/evaluate_run.h"
#include "experiments/report_origin.h"
#include "tools/cli/command.h"

namespace smarl::cli {

namespace {
// 0.5 -> "0.5" (as the share was typed, up to 6 significant digits).
std::string from_text(double from) {
  char buffer[32];
  std::snprintf(buffer, sizeof(buffer), "%g", from);
  return buffer;
}

struct SelectCommandOptions {
  std::string dir;
  experiments::SelectionOptions selection;
};
}  // namespace

Command add_select_command(CLI::App& root) {
  auto o = std::make_shared<SelectCommandOptions>();
  CLI::App* app = root.add_subcommand(
      "select",
      "Choose a checkpoint of every finished run under a folder on held-out episodes "
      "(for `smarl scaling --checkpoints selected`)");
  app->add_option("dir", o->dir, "Folder holding run folders (e.g. runs/generalise_LidarTarget)")
      ->required()
      ->check(CLI::ExistingDirectory);
  app->add_option("--episodes", o->selection.episodes,
                  "Episodes per checkpoint, at the trained agent count")
      ->check(CLI::Range(1, 100000));
  app->add_option("--seed", o->selection.seed,
                  "Root seed of the selection's episodes (not " +
                      std::to_string(experiments::EvalRunOptions{}.seed) +
                      ", smarl eval's default)");
  app->add_option("--from", o->selection.from,
                  "Candidates: the checkpoints from this share of training on (0 to 1)")
      ->check(CLI::Range(0.0, 1.0));
  return {app, [o](Registries& registries) {
            const auto selection = experiments::select_checkpoints(
                o->dir, o->selection, registries,
                [](const std::string& line) { std::cout << line << std::endl; });
            const std::string command = "smarl select " + o->dir + " --episodes " +
                                        std::to_string(o->selection.episodes) + " --seed " +
                                        std::to_string(o->selection.seed) + " --from " +
                                        from_text(o->selection.from);
            experiments::write_selection_table(selection, o->selection, o->dir,
                                               experiments::report_origin_now(command));
            for (const auto& run : selection.skipped) {
              std::cout << "note: " << run << " is unfinished or has no checkpoint; left out\n";
            }
            for (const auto& run : selection.runs) {
              std::cout << run.label << " seed " << run.seed << ": checkpoint " << run.chosen
                        << " (latest " << run.latest << ")\n";
            }
            std::cout << "select: " << selection.runs.size() << " runs, " << selection.evaluated
                      << " evaluations run, " << selection.reused << " read back\n"
                      << o->dir << "/selection.md\n";
            return 0;
          }};
}

}  // namespace smarl::cli
