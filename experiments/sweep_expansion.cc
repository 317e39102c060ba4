#include "experiments/sweep_expansion.h"

#include <string>
#include <utility>

namespace smarl::experiments {

using core::ConfigError;
using core::Json;

namespace {

void apply_sweep_value(Json& doc, const std::string& path, const Json& value) {
  Json* node = &doc;
  size_t start = 0;
  while (true) {
    const auto dot = path.find('.', start);
    const std::string part = path.substr(start, dot == std::string::npos ? dot : dot - start);
    if (!node->is_object()) throw ConfigError("sweep." + path, "path crosses a non-object value");
    if (dot == std::string::npos) {
      Json& slot = (*node)[part];
      const bool same_id = slot.is_object() && value.is_object() &&
                           (!value.contains("id") || (slot.contains("id") && slot["id"] == value["id"]));
      if (same_id) {
        core::deep_merge(slot, value);
      } else {
        slot = value;
      }
      return;
    }
    node = &(*node)[part];
    if (node->is_null()) *node = Json::object();
    start = dot + 1;
  }
}

// Moves the "recipe" block's keys into "algo": every algorithm of a sweep gets the same values. An
// algo object that sets a recipe key itself is an error, so that no algorithm is tuned apart.
void apply_recipe(Json& run) {
  auto recipe = run.find("recipe");
  if (recipe == run.end()) return;
  if (!recipe->is_object()) {
    throw ConfigError("recipe", "expected an object of algo keys shared by every algorithm, got " +
                                    core::describe_json(*recipe));
  }
  auto algo = run.find("algo");
  if (algo == run.end() || !algo->is_object()) return;  // resolve_component names the problem
  for (const auto& item : recipe->items()) {
    if (item.key() == "id") throw ConfigError("recipe.id", "the recipe cannot name an algorithm");
    if (algo->contains(item.key())) {
      throw ConfigError("algo." + item.key(),
                        "is a recipe key: set it once under \"recipe\" (e.g. --set recipe." +
                            item.key() + "=...), the same for every algorithm");
    }
    (*algo)[item.key()] = item.value();
  }
  run.erase("recipe");
}

}  // namespace

std::vector<Json> expand_sweep_axes(const Json& doc) {
  Json base = doc;
  Json sweep = Json::object();
  if (auto it = base.find("sweep"); it != base.end()) {
    sweep = *it;
    base.erase("sweep");
  }
  if (!sweep.is_object()) throw ConfigError("sweep", "expected an object of dotted path -> array");
  std::vector<std::pair<std::string, Json>> axes;
  for (const auto& item : sweep.items()) {
    if (!item.value().is_array() || item.value().empty()) {
      throw ConfigError("sweep." + item.key(), "expected a non-empty array of values");
    }
    axes.emplace_back(item.key(), item.value());
  }
  std::vector<Json> runs = {base};
  for (const auto& [path, values] : axes) {
    std::vector<Json> next;
    for (const auto& run : runs) {
      for (const auto& value : values) {
        Json copy = run;
        apply_sweep_value(copy, path, value);
        next.push_back(std::move(copy));
      }
    }
    runs = std::move(next);
  }
  return runs;
}

std::vector<Json> expand_sweep(const Json& doc) {
  std::vector<Json> runs = expand_sweep_axes(doc);
  for (auto& run : runs) apply_recipe(run);
  return runs;
}

}  // namespace smarl::experiments
