#include "experiments/experiment_spec.h"

#include <cstdlib>
#include <filesystem>

#include "core/install_paths.h"

namespace smarl::experiments {

namespace fs = std::filesystem;
using core::ConfigError;
using core::Json;

namespace {

const std::vector<std::string> kTopLevelKeys = {"name", "description", "env", "algo", "recipe",
                                                "train", "sweep"};

// Splits {"id": ..., rest} and looks the id up; returns the registry entry's full config.
template <class RegistryT>
std::pair<std::string, Json> resolve_component(const Json& doc, const char* key,
                                               const RegistryT& registry) {
  auto it = doc.find(key);
  if (it == doc.end()) throw ConfigError(key, "missing; it must name an \"id\"");
  if (!it->is_object()) {
    throw ConfigError(key, "expected an object with an \"id\", got " + core::describe_json(*it));
  }
  auto id_it = it->find("id");
  if (id_it == it->end() || !id_it->is_string()) {
    throw ConfigError(std::string(key) + ".id", "missing or not a string");
  }
  const std::string id = id_it->get<std::string>();
  if (!registry.contains(id)) {
    throw ConfigError(std::string(key) + ".id",
                      core::unknown_id_message(registry.kind(), id, registry.ids()));
  }
  Json config = *it;
  config.erase("id");
  const auto& entry = registry.get(id);
  entry.validate(config, key);
  Json full = entry.defaults();
  core::deep_merge(full, config);
  return {id, full};
}

}  // namespace

Json ExperimentSpec::resolved() const {
  Json env = env_config;
  env["id"] = env_id;
  Json algo = algo_config;
  algo["id"] = algo_id;
  Json doc = {{"name", name}, {"env", env}, {"algo", algo}, {"train", core::config_to_json(train)}};
  if (!description.empty()) doc["description"] = description;
  return doc;
}

ExperimentSpec parse_experiment(const Json& doc, const Registries& registries) {
  if (!doc.is_object()) throw ConfigError("<root>", "expected a JSON object");
  for (const auto& item : doc.items()) {
    if (std::find(kTopLevelKeys.begin(), kTopLevelKeys.end(), item.key()) == kTopLevelKeys.end()) {
      std::string allowed;
      for (const auto& k : kTopLevelKeys) allowed += (allowed.empty() ? "" : ", ") + k;
      throw ConfigError(item.key(), "unknown key; allowed: " + allowed + ", extends");
    }
  }
  ExperimentSpec spec;
  if (auto it = doc.find("name"); it != doc.end()) {
    if (!it->is_string() || it->get<std::string>().empty()) {
      throw ConfigError("name", "expected a non-empty string");
    }
    spec.name = it->get<std::string>();
  } else {
    throw ConfigError("name", "missing");
  }
  if (auto it = doc.find("description"); it != doc.end()) {
    if (!it->is_string()) throw ConfigError("description", "expected a string");
    spec.description = it->get<std::string>();
  }
  spec.sweep = doc.value("sweep", Json::object());
  const std::vector<Json> runs = expand_sweep(doc);
  // Validate every expansion; the spec itself describes the first one.
  for (size_t i = runs.size(); i-- > 0;) {
    const Json& run = runs[i];
    auto [env_id, env_config] = resolve_component(run, "env", registries.envs);
    auto [algo_id, algo_config] = resolve_component(run, "algo", registries.algos);
    TrainConfig train;
    core::read_config(run.value("train", Json::object()), "train", train);
    if (i == 0) {
      spec.env_id = env_id;
      spec.env_config = env_config;
      spec.algo_id = algo_id;
      spec.algo_config = algo_config;
      spec.train = train;
    }
  }
  return spec;
}

ExperimentSpec load_experiment(const std::string& file, const std::vector<std::string>& overrides,
                               const Registries& registries) {
  try {
    Json doc = core::read_json_with_extends(file);
    for (const auto& assignment : overrides) core::apply_override(doc, assignment);
    return parse_experiment(doc, registries);
  } catch (const ConfigError& e) {
    throw e.in_file(file);
  }
}

std::string experiments_dir() {
  if (const char* env = std::getenv("SMARL_EXPERIMENTS_DIR"); env && *env) return env;
  if (fs::is_directory("experiments") && fs::exists("experiments/CMakeLists.txt")) {
    return "experiments";
  }
  return core::data_path("experiments");
}

std::vector<std::string> list_experiments() {
  std::vector<std::string> names;
  const fs::path root = experiments_dir();
  if (!fs::is_directory(root)) return names;
  for (const auto& entry : fs::recursive_directory_iterator(root)) {
    if (!entry.is_regular_file() || entry.path().extension() != ".json") continue;
    const fs::path relative = fs::relative(entry.path(), root);
    // base/ holds the files others extend; results/ the committed reports and archived runs.
    if (*relative.begin() == "base" || *relative.begin() == "results") continue;
    names.push_back(relative.parent_path().empty()
                        ? relative.stem().string()
                        : (relative.parent_path() / relative.stem()).string());
  }
  std::sort(names.begin(), names.end());
  return names;
}

std::string find_experiment_file(const std::string& name_or_path) {
  if (fs::is_regular_file(name_or_path)) return name_or_path;
  const fs::path candidate = fs::path(experiments_dir()) / (name_or_path + ".json");
  if (fs::is_regular_file(candidate)) return candidate.string();
  throw ConfigError("", core::unknown_id_message("experiment", name_or_path, list_experiments()),
                    name_or_path);
}

}  // namespace smarl::experiments
