#include "experiments/policy_export.h"

#include <filesystem>

#include "core/errors.h"
#include "experiments/run_folder.h"
#include "experiments/trainer.h"
#include "models/policy_description.h"

namespace smarl::experiments {

namespace fs = std::filesystem;

PolicyExportResult export_policy_descriptions(const std::string& run_dir, int64_t checkpoint,
                                              const Registries& registries) {
  const ExperimentSpec spec = load_run_spec(run_dir, registries);
  std::vector<int64_t> iterations = checkpoints_newest_first(run_dir);
  if (iterations.empty()) throw core::CheckpointError(run_dir + ": the run has no checkpoint");
  if (checkpoint >= 0) iterations = {checkpoint};  // a missing one: intact_checkpoint_dir below
  // The algorithm as `smarl eval` builds it: one env for its spec, the run's seed.
  auto env = registries.envs.get(spec.env_id).make(spec.env_config, envs::EnvBuildOptions{1, 1});
  const algos::AlgoContext context{env->spec(), spec.train.iterations,
                                   static_cast<uint64_t>(spec.train.seed), torch::kCPU};
  auto algorithm = registries.algos.get(spec.algo_id).make(spec.algo_config, context);
  const auto description = algorithm->actor_description();
  if (!description) {
    throw core::Error("algo " + spec.algo_id + " has no actor the deployment API can rebuild");
  }
  PolicyExportResult result;
  for (const int64_t iteration : iterations) {
    const std::string dir = checkpoint_dir(run_dir, iteration);
    if (fs::is_regular_file(fs::path(dir) / models::kPolicyDescriptionFile)) {
      result.present.push_back(iteration);
      continue;
    }
    intact_checkpoint_dir(run_dir, iteration);  // exists and matches its manifest, or throws
    algorithm->load(dir);  // the weights must fit the description
    models::write_policy_description(dir, *description);
    result.written.push_back(iteration);
  }
  return result;
}

}  // namespace smarl::experiments
