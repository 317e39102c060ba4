// smarl report DIR [--include OTHER]... [--python PY] : the table of every algorithm configuration under DIR (mean ± std
// over seeds of the final evaluation) as report.md / report.csv / report.json, and the plots
// curves.png and safety_vs_cost.png (experiments/report.h).
#include <iostream>
#include <memory>
#include <string>
#include <vector>

#include "experiments/report.h"
#include "tools/cli/command.h"
#include "tools/cli/plot_exit_code.h"

namespace smarl::cli {

namespace {
struct ReportCommandOptions {
  std::string dir;
  std::vector<std::string> include;
  std::string python;
};
}  // namespace

Command add_report_command(CLI::App& root) {
  auto options = std::make_shared<ReportCommandOptions>();
  CLI::App* app = root.add_subcommand("report", "Table and plots over the runs under a folder");
  app->add_option("dir", options->dir, "Folder holding run folders (e.g. runs/<experiment>)")
      ->required();
  app->add_option("--include", options->include,
                  "Also the runs under this folder (repeatable; e.g. the 1x comparison beside a 2x "
                  "sweep); the report is still written into DIR")
      ->check(CLI::ExistingDirectory)
      ->allow_extra_args(false);  // one folder per --include: DIR after it stays DIR
  app->add_option("--python", options->python,
                  "Python with matplotlib for the plots (default: /usr/bin/python3, else python3)");
  return {app, [options](Registries& registries) {
            const auto report = experiments::build_report(options->dir, options->include, &registries);
            std::string command = "smarl report " + options->dir;
            for (const auto& other : options->include) command += " --include " + other;
            experiments::write_report_files(report, options->dir,
                                            experiments::report_origin_now(command));
            size_t runs = 0;
            for (const auto& group : report.groups) runs += group.runs.size();
            for (const auto& skipped : report.skipped) {
              std::cout << "note: " << skipped << " has no evaluation yet; left out\n";
            }
            for (const auto& d : report.duplicates) {
              if (d.different_result) {
                std::cerr << "smarl: warning: " << d.left_out << ": seed " << d.seed
                          << " again with different final figures; " << d.counted
                          << " counts, this one is left out\n";
              } else {
                std::cout << "note: " << d.left_out << ": seed " << d.seed << " again (" << d.counted
                          << " counts); left out\n";
              }
            }
            std::cout << "report: " << report.groups.size() << " configurations, " << runs
                      << " runs\n"
                      << options->dir << "/report.md\n"
                      << options->dir << "/report.csv\n";
            const auto plots = experiments::draw_report_plots(options->dir, options->python);
            if (plots.status == experiments::PlotOutcome::kDrawn) {
              experiments::link_report_plots(options->dir);
            }
            return plot_exit_code(plots, "curves.png and safety_vs_cost.png");
          }};
}

}  // namespace smarl::cli
