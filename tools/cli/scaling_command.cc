// smarl scaling DIR --agents N... [--episodes E] [--no-keep-density] [--python PY] : every finished
// run under DIR evaluated at each agent count (trained densities kept), and the table and plot of
// safe rate and normalised cost against N (experiments/scaling_study.h).
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "experiments/report_origin.h"
#include "experiments/scaling_study.h"
#include "tools/cli/command.h"

namespace smarl::cli {

namespace {
struct ScalingCommandOptions {
  std::string dir;
  experiments::ScalingOptions study;
  bool no_keep_density = false;
  std::string python;
};
}  // namespace

Command add_scaling_command(CLI::App& root) {
  auto o = std::make_shared<ScalingCommandOptions>();
  CLI::App* app = root.add_subcommand(
      "scaling", "Evaluate every finished run under a folder at several agent counts: safe rate and "
                 "normalised cost against N");
  app->add_option("dir", o->dir, "Folder holding run folders (e.g. runs/generalise_LidarSpread)")
      ->required()
      ->check(CLI::ExistingDirectory);
  app->add_option("--agents", o->study.agents, "Agent counts (several: --agents 8 16 64 512)")
      ->required()
      ->check(CLI::Range(1, 100000));
  app->add_option("--episodes", o->study.episodes, "Episodes per run and agent count")
      ->check(CLI::Range(1, 100000));
  app->add_flag("--no-keep-density", o->no_keep_density,
                "Keep the trained arena and obstacles instead of the trained densities");
  app->add_option("--python", o->python,
                  "Python with matplotlib for the plot (default: /usr/bin/python3, else python3)");
  return {app, [o](Registries& registries) {
            o->study.keep_density = !o->no_keep_density;
            const auto study = experiments::run_scaling_study(
                o->dir, o->study, registries, [](const std::string& line) {
                  std::cout << line << std::endl;
                });
            std::string command = "smarl scaling " + o->dir + " --agents";
            for (int n : o->study.agents) command += " " + std::to_string(n);
            command += " --episodes " + std::to_string(o->study.episodes);
            if (o->no_keep_density) command += " --no-keep-density";
            experiments::write_scaling_files(study, o->dir, experiments::report_origin_now(command));
            for (const auto& run : study.skipped) {
              std::cout << "note: " << run << " is unfinished or has no checkpoint; left out\n";
            }
            std::cout << "scaling: " << study.rows.size() << " configurations, " << study.evaluated
                      << " evaluations run, " << study.reused << " read back\n"
                      << o->dir << "/scaling.md\n"
                      << o->dir << "/scaling.csv\n";
            const auto plot = experiments::draw_scaling_plot(o->dir, o->python);
            switch (plot.status) {
              case experiments::PlotOutcome::kDrawn:
                std::cout << o->dir << "/scaling.png\n";
                return 0;
              case experiments::PlotOutcome::kSkipped:
                std::cerr << "smarl: warning: scaling.png skipped: " << plot.message << "\n";
                return 0;
              case experiments::PlotOutcome::kFailed:
                std::cerr << "smarl: error: " << plot.message << "\n";
                return 1;
            }
            return 1;
          }};
}

}  // namespace smarl::cli
