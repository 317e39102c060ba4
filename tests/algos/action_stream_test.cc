// The training rollouts' action stream (algos/on_policy_core.h): rollout n of a run draws from
// derive_seed(base, "actions[/rank<k>]", n), and a checkpoint holds only (base, n), so a loaded
// algorithm continues the stream bitwise; a checkpoint from before action_stream.json (with
// action_generator.pt) still loads and continues deterministically.
#include <filesystem>

#include <gtest/gtest.h>

#include "algos/informarl/informarl.h"
#include "core/atomic_file.h"
#include "core/errors.h"
#include "core/rng.h"
#include "tests/testing/counting_env.h"
#include "tests/testing/test_dir.h"

namespace smarl::algos {
namespace {

namespace fs = std::filesystem;

InformarlConfig small_config() {
  InformarlConfig config;
  config.common.batch_size = 16;
  config.common.use_rnn = false;
  return config;
}

TEST(ActionStream, ALoadedAlgorithmContinuesTheStreamAndAnOldCheckpointStillLoads) {
  const fs::path dir = testing::fresh_test_dir("smarl_action_stream");
  testing::CountingEnv env(2, 2, 8);
  const AlgoContext context{env.spec(), 10, 4, torch::kCPU, 2};
  Informarl trained(small_config(), context);
  trained.collect(env, {1, 2});  // rollout 0
  trained.save(dir.string());
  const Rollout next = trained.collect(env, {3, 4});  // rollout 1

  Informarl resumed(small_config(), context);
  resumed.load(dir.string());
  EXPECT_TRUE(torch::equal(resumed.collect(env, {3, 4}).actions, next.actions));

  // As an older checkpoint: a generator state instead of action_stream.json.
  fs::remove(dir / "action_stream.json");
  torch::save(core::make_torch_generator(99).get_state(), (dir / "action_generator.pt").string());
  Informarl old_a(small_config(), context), old_b(small_config(), context);
  old_a.load(dir.string());
  old_b.load(dir.string());
  const auto a = old_a.collect(env, {3, 4}).actions;
  EXPECT_TRUE(torch::equal(a, old_b.collect(env, {3, 4}).actions));  // deterministic
  EXPECT_FALSE(torch::equal(a, next.actions));                        // not the continued stream

  fs::remove(dir / "action_generator.pt");
  Informarl neither(small_config(), context);
  try {
    neither.load(dir.string());
    ADD_FAILURE() << "a checkpoint without either file loaded";
  } catch (const core::CheckpointError& e) {
    EXPECT_NE(std::string(e.what()).find("action_stream.json"), std::string::npos) << e.what();
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace smarl::algos
