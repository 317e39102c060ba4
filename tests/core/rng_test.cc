#include "core/rng.h"

#include <cmath>
#include <set>

#include <gtest/gtest.h>

namespace smarl::core {
namespace {

TEST(Rng, SplitMix64MatchesReferenceValues) {
  // Reference outputs of Vigna's splitmix64 from state 0.
  uint64_t state = 0;
  EXPECT_EQ(splitmix64(state), 0xE220A8397B1DCDAFull);
  EXPECT_EQ(splitmix64(state), 0x6E789E6AA1B965F4ull);
  EXPECT_EQ(splitmix64(state), 0x06C45D188009454Full);
}

TEST(Rng, SameSeedSameStreamDifferentSeedDifferent) {
  Rng a(42), b(42), c(43);
  for (int i = 0; i < 100; ++i) {
    const auto x = a.next_u64();
    EXPECT_EQ(x, b.next_u64());
    EXPECT_NE(x, c.next_u64());
  }
}

TEST(Rng, DerivedSeedsDependOnPurposeAndIndex) {
  std::set<uint64_t> seen;
  for (const char* purpose : {"env", "policy", "minibatch", "eval"}) {
    for (uint64_t index = 0; index < 64; ++index) {
      seen.insert(derive_seed(0, purpose, index));
      seen.insert(derive_seed(1, purpose, index));
    }
  }
  EXPECT_EQ(seen.size(), 4u * 64u * 2u);
  EXPECT_EQ(derive_seed(5, "env", 3), derive_seed(5, "env", 3));
}

TEST(Rng, UniformAndNormalMoments) {
  Rng rng(7);
  const int n = 200000;
  double sum = 0, sum_sq = 0, nsum = 0, nsum_sq = 0;
  for (int i = 0; i < n; ++i) {
    const double u = rng.uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
    sum_sq += u * u;
    const double z = rng.normal();
    nsum += z;
    nsum_sq += z * z;
  }
  // Standard errors: uniform mean 0.00065, normal mean 0.0022, normal var 0.0032.
  EXPECT_NEAR(sum / n, 0.5, 0.004);
  EXPECT_NEAR(sum_sq / n - 0.25, 1.0 / 12.0, 0.004);
  EXPECT_NEAR(nsum / n, 0.0, 0.012);
  EXPECT_NEAR(nsum_sq / n, 1.0, 0.02);
}

TEST(Rng, UniformIntCoversRangeEvenly) {
  Rng rng(3);
  std::vector<int> counts(6, 0);
  for (int i = 0; i < 60000; ++i) {
    const auto k = rng.uniform_int(-2, 4);
    ASSERT_GE(k, -2);
    ASSERT_LT(k, 4);
    ++counts[k + 2];
  }
  for (int c : counts) EXPECT_NEAR(c, 10000, 400);  // 4 standard deviations
}

TEST(Rng, StateRestoresTheStream) {
  Rng rng(11);
  rng.next_u64();
  const auto saved = rng.state();
  const double expected = rng.uniform();
  Rng other(0);
  other.set_state(saved);
  EXPECT_EQ(other.uniform(), expected);
}

TEST(Rng, TorchGeneratorIsReproducible) {
  auto a = torch::randn({5}, make_torch_generator(9));
  auto b = torch::randn({5}, make_torch_generator(9));
  auto c = torch::randn({5}, make_torch_generator(10));
  EXPECT_TRUE(torch::equal(a, b));
  EXPECT_FALSE(torch::equal(a, c));
}

}  // namespace
}  // namespace smarl::core
