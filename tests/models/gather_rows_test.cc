// Rows by index: values, and a backward that sums the gradients of repeated rows.
#include <gtest/gtest.h>

#include "models/gather_rows.h"

namespace smarl::models {
namespace {

TEST(GatherRows, GathersAndScattersGradientsBack) {
  for (const auto dtype : {torch::kFloat64, torch::kFloat32}) {
    const auto table =
        torch::arange(8, torch::TensorOptions().dtype(dtype)).view({4, 2}).requires_grad_(true);
    const auto rows = torch::tensor({2, 0, 2, 3, 2}, torch::kInt64);
    const auto out = gather_rows(table, rows);
    ASSERT_EQ(out.sizes(), (std::vector<int64_t>{5, 2}));
    EXPECT_EQ(out[0][1].item<double>(), 5.0);  // table[2] = (4, 5)
    EXPECT_EQ(out[3][0].item<double>(), 6.0);  // table[3] = (6, 7)
    // Weights m + 1 on output row m: row 2 is read by m = 0, 2, 4 -> 1 + 3 + 5 = 9.
    const auto weights = torch::arange(1, 6, torch::TensorOptions().dtype(dtype)).view({5, 1});
    (out * weights).sum().backward();
    const double expected[4] = {2.0, 0.0, 9.0, 4.0};
    for (int r = 0; r < 4; ++r) {
      EXPECT_EQ(table.grad()[r][0].item<double>(), expected[r]) << r;
      EXPECT_EQ(table.grad()[r][1].item<double>(), expected[r]) << r;
    }
  }
}

TEST(GatherRows, RejectsBadRows) {
  const auto table = torch::zeros({3, 2});
  EXPECT_THROW(gather_rows(table, torch::tensor({0, 3}, torch::kInt64)), std::exception);
  EXPECT_THROW(gather_rows(table, torch::tensor({0, 1}, torch::kInt32)), std::exception);
  EXPECT_THROW(gather_rows(table.view({-1}), torch::tensor({0}, torch::kInt64)), std::exception);
}

}  // namespace
}  // namespace smarl::models
