// smarl scaling DIR --agents N... [--episodes E] [--episodes-at N=E...] [--no-keep-density]
// [--set env.K=V...] [--jobs J] [--checkpoints latest|selected|averaged] [--python PY] : every
// finished run under DIR evaluated at each agent count (trained densities kept), and the table and
// plot of safe rate and normalised cost against N (experiments/scaling_study.h).
#include <iostream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "core/errors.h"
#include "experiments/child_process.h"
#include "experiments/report_origin.h"
#include "experiments/scaling_study.h"
#include "tools/cli/command.h"
#include "tools/cli/plot_exit_code.h"

namespace smarl::cli {

namespace {
struct ScalingCommandOptions {
  std::string dir;
  experiments::ScalingOptions study;
  std::vector<std::string> episodes_at;  // "N=E"
  bool no_keep_density = false;
  std::string python;
  std::vector<std::string> overrides;  // "env.key=value"
  std::string checkpoints = "latest";
};

// "4096=8" -> {4096, 8}; anything else is a ConfigError naming the option.
std::pair<int, int> parse_count_episodes(const std::string& item) {
  const auto equals = item.find('=');
  try {
    if (equals != std::string::npos) {
      size_t used_count = 0, used_episodes = 0;
      const int count = std::stoi(item.substr(0, equals), &used_count);
      const int episodes = std::stoi(item.substr(equals + 1), &used_episodes);
      if (used_count == equals && used_episodes == item.size() - equals - 1)
        return {count, episodes};
    }
  } catch (const std::exception&) {
  }
  throw core::ConfigError("--episodes-at", "'" + item + "': give AGENTS=EPISODES, e.g. 4096=8");
}
}  // namespace

Command add_scaling_command(CLI::App& root, const std::vector<std::string>* plugins) {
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
  app->add_option(
      "--episodes-at", o->episodes_at,
      "Episodes at one agent count instead of --episodes (several: --episodes-at 4096=8)");
  app->add_flag("--no-keep-density", o->no_keep_density,
                "Keep the trained arena and obstacles instead of the trained densities");
  app->add_option("--set", o->overrides,
                  "Override an env value of every evaluation: env.key=value (repeatable; the "
                  "files are then scaling_set<h>.*)");
  app->add_option("-j,--jobs", o->study.jobs,
                  "Evaluations at a time, each a `smarl eval` process (default 1: in this process)")
      ->check(CLI::Range(1, 1024));
  app->add_option("--checkpoints", o->checkpoints,
                  "Which checkpoint of each run: latest (default), selected (the one `smarl "
                  "select DIR` chose; the files are then scaling_selected*) or averaged (the "
                  "actor `smarl average DIR` averaged; scaling_averaged*)")
      ->check(CLI::IsMember({"latest", "selected", "averaged"}));
  app->add_option("--python", o->python,
                  "Python with matplotlib for the plot (default: /usr/bin/python3, else python3)");
  return {app, [o, plugins](Registries& registries) {
            o->study.keep_density = !o->no_keep_density;
            o->study.checkpoints =
                o->checkpoints == "selected"   ? experiments::ScalingCheckpoints::kSelected
                : o->checkpoints == "averaged" ? experiments::ScalingCheckpoints::kAveraged
                                               : experiments::ScalingCheckpoints::kLatest;
            o->study.smarl_binary = experiments::current_executable("smarl");
            o->study.plugins = *plugins;
            o->study.env_overrides = env_overrides_of(o->overrides, "scaling");
            for (const auto& override : o->study.env_overrides) {
              const std::string key = override.substr(0, override.find('='));
              if (key == "num_agents" || key == "area_size" || key == "num_obstacles") {
                throw core::ConfigError("--set", "env." + override + ": the study sets " + key +
                                                     " at each agent count (--agents)");
              }
            }
            const std::string stem = experiments::scaling_files_stem(o->study);
            for (const auto& item : o->episodes_at)
              o->study.episodes_at.insert(parse_count_episodes(item));
            const auto study = experiments::run_scaling_study(
                o->dir, o->study, registries, [](const std::string& line) {
                  std::cout << line << std::endl;
                });
            std::string command = "smarl scaling " + o->dir + " --agents";
            for (int n : o->study.agents) command += " " + std::to_string(n);
            command += " --episodes " + std::to_string(o->study.episodes);
            for (const auto& [count, episodes] : o->study.episodes_at) {
              command += " --episodes-at " + std::to_string(count) + "=" + std::to_string(episodes);
            }
            if (o->no_keep_density) command += " --no-keep-density";
            if (o->checkpoints != "latest") command += " --checkpoints " + o->checkpoints;
            for (const auto& assignment : o->overrides) command += " --set " + assignment;
            experiments::write_scaling_files(study, o->dir, experiments::report_origin_now(command),
                                             stem);
            for (const auto& run : study.skipped) {
              std::cout << "note: " << run << " is unfinished or has no checkpoint; left out\n";
            }
            std::cout << "scaling: " << study.rows.size() << " configurations, " << study.evaluated
                      << " evaluations run, " << study.reused << " read back\n"
                      << o->dir << "/" << stem << ".md\n"
                      << o->dir << "/" << stem << ".csv\n";
            const auto plot = experiments::draw_scaling_plot(o->dir, o->python, stem);
            if (plot.status == experiments::PlotOutcome::kDrawn) {
              std::cout << o->dir << "/" << stem << ".png\n";
            }
            return plot_exit_code(plot, stem + ".png");
          }};
}

}  // namespace smarl::cli
