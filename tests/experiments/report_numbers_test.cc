#include "experiments/report_numbers.h"

#include <cmath>
#include <limits>

#include <gtest/gtest.h>

namespace smarl::experiments {
namespace {

using core::Json;

constexpr double kMissing = std::numeric_limits<double>::quiet_NaN();
constexpr double kInfinite = std::numeric_limits<double>::infinity();

TEST(ReportNumbers, MarkdownCellsRoundToThreeDecimalsAndSayNaForAMissingFigure) {
  EXPECT_EQ(table_number(0.91249), "0.912");
  EXPECT_EQ(table_number(0.9125001), "0.913");
  EXPECT_EQ(table_number(-12.5), "-12.500");
  EXPECT_EQ(table_number(kMissing), "n/a");
  EXPECT_EQ(table_number(kInfinite), "n/a");
}

TEST(ReportNumbers, MeanAndStdOverSeedsDropTheStdOfOneSeed) {
  EXPECT_EQ(table_mean_std(0.922, 0.028), "0.922 ± 0.028");
  EXPECT_EQ(table_mean_std(0.922, kMissing), "0.922");  // one seed: no std
  EXPECT_EQ(table_mean_std(kMissing, 0.028), "n/a");
  EXPECT_EQ(table_mean_std(3.14159, 0.5, "%.1f"), "3.1 ± 0.5");
}

TEST(ReportNumbers, CsvFieldsKeepTheFormatAndLeaveAMissingFigureEmpty) {
  EXPECT_EQ(format_number(0.1, "%.10g"), "0.1");
  EXPECT_EQ(format_number(1234.5, "%.0f"), "1234");  // printf rounds half to even
  EXPECT_EQ(format_number(kMissing, "%.10g"), "");
}

TEST(ReportNumbers, JsonWritesNullForAMissingFigureAndReadsItBackAsNan) {
  const Json doc = {{"safe_rate", json_number(0.875)},
                    {"normalized_cost", json_number(kMissing)},
                    {"label", "dgppo"}};
  EXPECT_EQ(doc.dump(), R"({"label":"dgppo","normalized_cost":null,"safe_rate":0.875})");
  EXPECT_EQ(json_number_or_nan(doc, "safe_rate"), 0.875);
  EXPECT_TRUE(std::isnan(json_number_or_nan(doc, "normalized_cost")));  // null
  EXPECT_TRUE(std::isnan(json_number_or_nan(doc, "label")));            // not a number
  EXPECT_TRUE(std::isnan(json_number_or_nan(doc, "reward")));           // absent
  EXPECT_TRUE(std::isnan(json_number_or_nan(Json(), "safe_rate")));     // not an object
}

}  // namespace
}  // namespace smarl::experiments
