// smarl archive DIR DEST : the reportable part of every finished run under DIR (its config, done.json
// and evaluation rows; experiments/run_archive.h) into DEST, small enough to commit beside a report.
#include <iostream>
#include <memory>
#include <string>

#include "experiments/run_archive.h"
#include "tools/cli/command.h"

namespace smarl::cli {

namespace {
struct ArchiveCommandOptions {
  std::string dir;
  std::string dest;
};
}  // namespace

Command add_archive_command(CLI::App& root) {
  auto options = std::make_shared<ArchiveCommandOptions>();
  CLI::App* app = root.add_subcommand(
      "archive", "Keep what `smarl report` reads of each finished run (no checkpoints), to commit");
  app->add_option("dir", options->dir, "Folder holding run folders (e.g. runs/<experiment>)")
      ->required()
      ->check(CLI::ExistingDirectory);
  app->add_option("dest", options->dest,
                  "Archive folder (e.g. experiments/results/<experiment>/runs); report it with "
                  "`smarl report DIR --include DEST`")
      ->required();
  return {app, [options](Registries&) {
            const auto outcome = experiments::archive_runs(options->dir, options->dest);
            for (const auto& run : outcome.unfinished) {
              std::cout << "note: " << run << " is unfinished (no done.json); left out\n";
            }
            for (const auto& run : outcome.archived) std::cout << "archived " << run << "\n";
            std::cout << "archive: " << outcome.archived.size() << " runs archived, "
                      << outcome.unchanged.size() << " already there, " << outcome.unfinished.size()
                      << " unfinished, in " << options->dest << "\n";
            return 0;
          }};
}

}  // namespace smarl::cli
