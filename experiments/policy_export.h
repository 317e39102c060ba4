// `smarl export RUN`: writes policy.json (models/policy_description.h) into the checkpoints of a
// run that were written before smarl described its actor, so that the deployment API
// (experiments/deployed_policy.h) loads them too. The description comes from the algorithm the
// run's resolved config builds, and each checkpoint is loaded into it first, so a description is
// only written where the weights fit it.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "experiments/registries.h"

namespace smarl::experiments {

struct PolicyExportResult {
  std::vector<int64_t> written;  // checkpoints that got a policy.json
  std::vector<int64_t> present;  // checkpoints that had one already
};

// Every checkpoint of `run_dir`, or only `checkpoint` when >= 0. Throws CheckpointError for a
// missing or damaged checkpoint, core::Error for an algorithm without a deployable actor.
PolicyExportResult export_policy_descriptions(const std::string& run_dir, int64_t checkpoint,
                                              const Registries& registries);

}  // namespace smarl::experiments
