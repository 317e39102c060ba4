// Reproducible random streams. One root seed derives an independent stream per purpose and index
// (derive_seed(root, "env", i)), so adding a consumer never shifts the numbers another one sees.
// The generator is xoshiro256**, and every distribution is implemented here, so the same seed gives
// the same numbers on every platform and standard library.
#pragma once

#include <array>
#include <cstdint>
#include <string_view>

#include <torch/torch.h>

namespace smarl::core {

uint64_t splitmix64(uint64_t& state);

// A seed for the stream (purpose, index) of a run with seed `root`.
uint64_t derive_seed(uint64_t root, std::string_view purpose, uint64_t index = 0);

class Rng {
 public:
  using State = std::array<uint64_t, 4>;

  explicit Rng(uint64_t seed = 0);

  uint64_t next_u64();
  double uniform();                           // [0, 1)
  double uniform(double lo, double hi);       // [lo, hi)
  int64_t uniform_int(int64_t lo, int64_t hi);  // [lo, hi), unbiased
  double normal();                            // standard normal (Box-Muller, no cached pair)

  const State& state() const { return state_; }
  void set_state(const State& state) { state_ = state; }

 private:
  State state_;
};

// A LibTorch CPU generator seeded from `seed`, for torch::randn(..., generator).
torch::Generator make_torch_generator(uint64_t seed);

}  // namespace smarl::core
