// The batched engine of the contact env family: B independent task instances (contact_task.h), each
// with its own Bullet world that is reused across episodes, stepped on a thread pool. Env i writes
// row i of every output tensor, so results are bitwise the same for every thread count.
//
// step() reports reward and cost of the pre-step state (spec §0). done[b] turns true on the step
// that completes max_steps steps since reset (a time limit; there is no auto-reset).
#pragma once

#include <cstddef>
#include <functional>
#include <memory>
#include <typeinfo>
#include <vector>

#include <torch/torch.h>

#include "core/errors.h"
#include "core/thread_pool.h"
#include "envs/contact/contact_task.h"
#include "envs/env_registry.h"
#include "envs/vec_env.h"

namespace smarl::envs::contact {

// Whether each world prefetches the next world of its thread's block while it steps
// (PlanarWorld::set_prefetched_while_stepping). kAuto: when the batch's worlds take more than four
// times a core's L2 cache, where a world a thread comes back to has left its L2 and most of a
// step's cache misses are that world's first reads (docs/performance.md); below that the
// prefetches cost more than they save. Results are the same either way.
enum class WorldPrefetch { kAuto, kOn, kOff };

// One core's L2 cache in bytes as the OS reports it (1 MiB if it does not).
std::size_t l2_cache_bytes();

class ContactVecEnv : public VecEnv {
 public:
  using TaskFactory = std::function<std::unique_ptr<ContactTask>()>;

  // spec: dimensions of one env; node_types: [V], the same for every env.
  ContactVecEnv(EnvSpec spec, std::vector<int64_t> node_types, const TaskFactory& make_task,
                const EnvBuildOptions& options);
  ~ContactVecEnv() override;

  const EnvSpec& spec() const override { return spec_; }
  int num_envs() const override { return static_cast<int>(tasks_.size()); }
  core::GraphBatch reset(const std::vector<uint64_t>& seeds) override;
  StepResult step(const torch::Tensor& actions) override;  // actions [B,N,2]
  torch::Tensor cost() const override;                     // [B,N,H]
  // [B] float64: 1 where env b's object is at its goal (ContactTask::at_goal), else 0. The object
  // has one tolerance, its reward's: both radii give the same.
  torch::Tensor goal_rate(GoalRadius radius) const override;
  Frame render_frame(int env_index) const override;

  // The graph of the current states of all envs.
  core::GraphBatch graph() const;

  void set_world_prefetch(WorldPrefetch prefetch) { world_prefetch_ = prefetch; }
  // Whether step() prefetches worlds now (kAuto decided by the worlds' current memory).
  bool prefetches_worlds() const;

  // Env i's task, for hand-built scenes and scripted controllers in tests.
  template <class Task>
  Task& task(int env_index) {
    SMARL_CHECK(env_index >= 0 && env_index < num_envs(), "env index " << env_index);
    auto* task = dynamic_cast<Task*>(tasks_[env_index].get());
    SMARL_CHECK(task != nullptr, "env " << spec_.id << " has no task " << typeid(Task).name());
    return *task;
  }

 private:
  // Zeroes env b's rows (all slots masked, pointing at their receiver), then lets its task write.
  void write_graph_rows(int64_t b, const GraphRows& rows) const;

  EnvSpec spec_;
  std::vector<int64_t> node_types_;  // [V]
  std::vector<std::unique_ptr<ContactTask>> tasks_;
  std::vector<int> steps_;  // [B] steps since reset
  std::vector<float> clipped_actions_;  // [B,N,2] scratch of step()
  mutable core::ThreadPool pool_;
  WorldPrefetch world_prefetch_ = WorldPrefetch::kAuto;
};

}  // namespace smarl::envs::contact
