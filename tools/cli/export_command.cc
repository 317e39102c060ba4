// smarl export RUN [--checkpoint K]: writes policy.json into the checkpoints of a run trained before
// smarl described its actor, so the deployment API loads them (experiments/policy_export.h).
#include <cstdio>
#include <memory>

#include "experiments/policy_export.h"
#include "experiments/run_folder.h"
#include "tools/cli/command.h"

namespace smarl::cli {

namespace {
struct ExportOptions {
  std::string run;
  int64_t checkpoint = -1;
};
}  // namespace

Command add_export_command(CLI::App& root) {
  auto o = std::make_shared<ExportOptions>();
  CLI::App* app = root.add_subcommand(
      "export", "Write policy.json (for the deployment API) into a run's older checkpoints");
  app->add_option("run", o->run, "Run folder")->required();
  app->add_option("--checkpoint", o->checkpoint, "Only this checkpoint (default: every one)")
      ->check(CLI::Range(int64_t{0}, int64_t{1} << 62));
  return {app, [o](Registries& registries) {
            const auto result =
                experiments::export_policy_descriptions(o->run, o->checkpoint, registries);
            for (const int64_t k : result.written) {
              std::printf("wrote %s/policy.json\n",
                          experiments::checkpoint_dir(o->run, k).c_str());
            }
            std::printf("%zu checkpoint(s) described, %zu had policy.json already\n",
                        result.written.size(), result.present.size());
            return 0;
          }};
}

}  // namespace smarl::cli
