// policy.json, written into every checkpoint folder beside actor.pt: what rebuilds the actor
// without its env or algorithm (the deployment API, experiments/deployed_policy.h).
//   {"format": 1, "actor": PolicyConfig, "node_dim": F, "edge_dim": E, "action_dim": A,
//    "reflection": null | {"node_scale": [F], "node_offset": [F], "edge_scale": [E],
//                          "action_scale": [A]}}
#pragma once

#include <string>

#include "core/config.h"
#include "models/policy.h"

namespace smarl::models {

inline constexpr const char* kPolicyDescriptionFile = "policy.json";
inline constexpr int kPolicyDescriptionFormat = 1;

struct PolicyDescription {
  PolicyConfig config;
  PolicyDims dims;
};

core::Json policy_description_to_json(const PolicyDescription& description);
// Throws ConfigError (naming `file` and the key) for a document that is not a description.
PolicyDescription policy_description_from_json(const core::Json& doc, const std::string& file);

// <dir>/policy.json, written atomically.
void write_policy_description(const std::string& dir, const PolicyDescription& description);
// Throws CheckpointError when <dir>/policy.json is missing (a checkpoint written before smarl
// wrote descriptions), ConfigError when it is malformed.
PolicyDescription read_policy_description(const std::string& dir);

}  // namespace smarl::models
