#include "models/policy_description.h"

#include <filesystem>

#include "core/atomic_file.h"
#include "core/errors.h"

namespace smarl::models {

namespace {

int64_t positive_dim(const core::Json& doc, const char* key, const std::string& file) {
  const auto it = doc.find(key);
  if (it == doc.end() || !it->is_number_integer() || it->get<int64_t>() <= 0) {
    throw core::ConfigError(key, "expected a positive integer", file);
  }
  return it->get<int64_t>();
}

std::vector<float> floats(const core::Json& reflection, const char* key, int64_t size,
                          const std::string& file) {
  const std::string path = std::string("reflection.") + key;
  const auto it = reflection.find(key);
  if (it == reflection.end() || !it->is_array() || static_cast<int64_t>(it->size()) != size) {
    throw core::ConfigError(path, "expected an array of " + std::to_string(size) + " numbers",
                            file);
  }
  std::vector<float> out;
  for (const auto& v : *it) {
    if (!v.is_number()) throw core::ConfigError(path, "expected numbers", file);
    out.push_back(v.get<float>());
  }
  return out;
}

}  // namespace

core::Json policy_description_to_json(const PolicyDescription& d) {
  core::Json reflection = nullptr;
  if (d.dims.reflection) {
    const auto& r = *d.dims.reflection;
    reflection = {{"node_scale", r.node_scale},
                  {"node_offset", r.node_offset},
                  {"edge_scale", r.edge_scale},
                  {"action_scale", r.action_scale}};
  }
  return {{"format", kPolicyDescriptionFormat},
          {"actor", core::config_to_json(d.config)},
          {"node_dim", d.dims.graph.node_dim},
          {"edge_dim", d.dims.graph.edge_dim},
          {"action_dim", d.dims.action_dim},
          {"reflection", reflection}};
}

PolicyDescription policy_description_from_json(const core::Json& doc, const std::string& file) {
  if (!doc.is_object()) throw core::ConfigError("<root>", "expected a JSON object", file);
  const auto format = doc.find("format");
  if (format == doc.end() || *format != kPolicyDescriptionFormat) {
    throw core::ConfigError("format",
                            "expected " + std::to_string(kPolicyDescriptionFormat) +
                                " (a description this smarl version can read)",
                            file);
  }
  PolicyDescription d;
  if (!doc.contains("actor")) throw core::ConfigError("actor", "missing", file);
  try {
    d.config = core::parse_config<PolicyConfig>(doc.at("actor"), "actor");
  } catch (const core::ConfigError& e) {
    throw e.in_file(file);
  }
  d.dims.graph.node_dim = positive_dim(doc, "node_dim", file);
  d.dims.graph.edge_dim = positive_dim(doc, "edge_dim", file);
  d.dims.action_dim = positive_dim(doc, "action_dim", file);
  const auto reflection = doc.find("reflection");
  if (reflection != doc.end() && !reflection->is_null()) {
    if (!reflection->is_object()) {
      throw core::ConfigError("reflection", "expected null or an object", file);
    }
    core::GraphReflection r;
    r.node_scale = floats(*reflection, "node_scale", d.dims.graph.node_dim, file);
    r.node_offset = floats(*reflection, "node_offset", d.dims.graph.node_dim, file);
    r.edge_scale = floats(*reflection, "edge_scale", d.dims.graph.edge_dim, file);
    r.action_scale = floats(*reflection, "action_scale", d.dims.action_dim, file);
    d.dims.reflection = std::move(r);
  }
  if (d.config.equivariant && !d.dims.reflection) {
    throw core::ConfigError("reflection", "an equivariant actor needs the env's reflection", file);
  }
  return d;
}

void write_policy_description(const std::string& dir, const PolicyDescription& description) {
  core::write_file_atomic(dir + "/" + kPolicyDescriptionFile,
                          policy_description_to_json(description).dump(2) + "\n");
}

PolicyDescription read_policy_description(const std::string& dir) {
  const std::string file = dir + "/" + kPolicyDescriptionFile;
  if (!std::filesystem::is_regular_file(file)) {
    throw core::CheckpointError(dir + ": no " + kPolicyDescriptionFile +
                                " (a checkpoint written before smarl 0.1.0 described its actor; "
                                "`smarl eval` still reads it)");
  }
  return policy_description_from_json(core::read_json_file(file), file);
}

}  // namespace smarl::models
