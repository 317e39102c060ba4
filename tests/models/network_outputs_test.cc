// Today's networks against their outputs at cd6aaea, before issue 21's fused kernels
// (tests/models/network_outputs.h computed tests/data/network_outputs.json there): the same
// function within float rounding, outputs and every parameter's gradient.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <string>

#include "tests/models/network_outputs.h"
#include "tests/testing/test_paths.h"

namespace smarl::models {
namespace {

nlohmann::json stored_outputs() {
  std::ifstream in(std::string(smarl::testing::kSourceDir) + "/tests/data/network_outputs.json");
  EXPECT_TRUE(in.good()) << "tests/data/network_outputs.json missing";
  return nlohmann::json::parse(in);
}

TEST(NetworkOutputs, EqualTheStartOfTheFusedKernels) {
  const int threads = torch::get_num_threads();
  torch::set_num_threads(1);
  const nlohmann::json now = testing::network_outputs();
  torch::set_num_threads(threads);
  const nlohmann::json then = stored_outputs();
  for (const char* key : {"log_prob", "entropy", "mean", "Vl", "Vh"}) {
    SCOPED_TRACE(key);
    const auto a = then[key].get<std::vector<double>>(), b = now[key].get<std::vector<double>>();
    ASSERT_EQ(a.size(), b.size());
    for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(b[i], a[i], 1e-5 * (1.0 + std::abs(a[i])));
  }
  ASSERT_EQ(then["gradients"].size(), now["gradients"].size());
  for (const auto& [name, stored] : then["gradients"].items()) {
    SCOPED_TRACE(name);
    ASSERT_TRUE(now["gradients"].contains(name));
    const auto& current = now["gradients"][name];
    const double scale = stored["abs_sum"].get<double>();
    EXPECT_NEAR(current["abs_sum"].get<double>(), scale, 1e-5 * scale);
    EXPECT_NEAR(current["sum"].get<double>(), stored["sum"].get<double>(), 1e-5 * scale);
    const auto a = stored["first"].get<std::vector<double>>();
    const auto b = current["first"].get<std::vector<double>>();
    ASSERT_EQ(a.size(), b.size());
    double largest = 0.0;
    for (double v : a) largest = std::max(largest, std::abs(v));
    for (size_t i = 0; i < a.size(); ++i) EXPECT_NEAR(b[i], a[i], 1e-4 * largest);
  }
}

}  // namespace
}  // namespace smarl::models
