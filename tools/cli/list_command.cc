// smarl list envs|algos|experiments [--defaults]
#include <iostream>
#include <memory>

#include "experiments/experiment_spec.h"
#include "tools/cli/command.h"

namespace smarl::cli {

namespace {
struct ListOptions {
  std::string what;
  bool defaults = false;
};

template <class RegistryT>
void print_registry(const RegistryT& registry, bool defaults) {
  if (registry.size() == 0) std::cout << "(no " << registry.kind() << "s registered)\n";
  for (const auto& id : registry.ids()) {
    const auto& entry = registry.get(id);
    std::cout << id;
    if (!entry.description.empty()) std::cout << "  " << entry.description;
    std::cout << "\n";
    if (defaults) std::cout << "  " << entry.defaults().dump() << "\n";
  }
}
}  // namespace

Command add_list_command(CLI::App& root) {
  auto options = std::make_shared<ListOptions>();
  CLI::App* app = root.add_subcommand("list", "List registered envs, algorithms or experiments");
  app->add_option("what", options->what, "envs | algos | experiments")
      ->required()
      ->check(CLI::IsMember({"envs", "algos", "experiments"}));
  app->add_flag("--defaults", options->defaults, "Also print each entry's default config");
  return {app, [options](Registries& registries) {
            if (options->what == "envs") {
              print_registry(registries.envs, options->defaults);
            } else if (options->what == "algos") {
              print_registry(registries.algos, options->defaults);
            } else {
              const auto names = experiments::list_experiments();
              if (names.empty()) {
                std::cout << "(no experiment files in " << experiments::experiments_dir() << ")\n";
              }
              for (const auto& name : names) std::cout << name << "\n";
            }
            return 0;
          }};
}

}  // namespace smarl::cli
