// The network parameters stored in one checkpoint folder of a run trained with `spec`, loaded
// through the algorithm's own load() (so a damaged or mismatched checkpoint throws as it would on
// --resume). For tests that compare a resumed run's networks with an uninterrupted one's.
#pragma once

#include <string>
#include <vector>

#include <torch/torch.h>

#include "experiments/experiment_spec.h"
#include "experiments/registries.h"

namespace smarl::testing {

inline std::vector<torch::Tensor> checkpoint_parameters(const std::string& checkpoint,
                                                        const Registries& registries,
                                                        const experiments::ExperimentSpec& spec) {
  auto env = registries.envs.get(spec.env_id).make(spec.env_config, envs::EnvBuildOptions{1, 1});
  algos::AlgoContext context{env->spec(), spec.train.iterations, 99, torch::kCPU};
  auto algo = registries.algos.get(spec.algo_id).make(spec.algo_config, context);
  algo->load(checkpoint);
  return algo->parameters();
}

}  // namespace smarl::testing
