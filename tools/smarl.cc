// The smarl command line. User mistakes (core::Error, bad arguments) print one line and exit 2;
// a broken invariant (InternalError) exits 3.
#include <iostream>
#include <vector>

#include <CLI/CLI.hpp>

#include "core/build_info.h"
#include "core/errors.h"
#include "experiments/registries.h"
#include "tools/cli/command.h"
#include "tools/keep_freed_memory.h"

namespace {

int run(int argc, char** argv) {
  using namespace smarl;
  CLI::App app{"smarl: safe multi-agent reinforcement learning on graphs (DGPPO and baselines)"};
  app.require_subcommand(1);
  app.set_version_flag("--version", std::string("smarl ") + core::kVersion + " (commit " +
                                        core::kGitCommit + ")");
  std::vector<std::string> plugins;
  app.add_option("--plugin", plugins, "Load a plugin shared library (repeatable)");

  std::vector<cli::Command> commands = {
      cli::add_train_command(app, &plugins),
      cli::add_eval_command(app),
      cli::add_export_command(app),
      cli::add_sweep_command(app, &plugins),
      cli::add_report_command(app),
      cli::add_archive_command(app),
      cli::add_select_command(app),
      cli::add_average_command(app),
      cli::add_scaling_command(app, &plugins),
      cli::add_list_command(app),
      cli::add_check_command(app),
      cli::add_bench_command(app, &plugins),
  };

  try {
    app.parse(argc, argv);
  } catch (const CLI::CallForHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForAllHelp& e) {
    return app.exit(e);
  } catch (const CLI::CallForVersion& e) {
    return app.exit(e);
  } catch (const CLI::ParseError& e) {
    std::cerr << "smarl: error: " << e.what() << " (see smarl --help)\n";
    return 2;
  }

  Registries registries = experiments::make_builtin_registries();
  for (const auto& plugin : plugins) experiments::load_plugin(plugin, registries);
  for (auto& command : commands) {
    if (command.app->parsed()) return command.run(registries);
  }
  return 2;
}

}  // namespace

int main(int argc, char** argv) {
  smarl::tools::keep_freed_memory();
  try {
    return run(argc, argv);
  } catch (const smarl::core::Error& e) {
    std::cerr << "smarl: error: " << e.what() << "\n";
    return 2;
  } catch (const smarl::core::InternalError& e) {
    std::cerr << "smarl: internal error: " << e.what() << "\n";
    return 3;
  } catch (const std::exception& e) {
    std::cerr << "smarl: error: " << e.what() << "\n";
    return 1;
  }
}
