#include "core/progress.h"

#include <sstream>

#include <gmock/gmock.h>
#include <gtest/gtest.h>

namespace smarl::core {
namespace {

using ::testing::HasSubstr;

TEST(Progress, FormatDuration) {
  EXPECT_EQ(format_duration(0), "0:00");
  EXPECT_EQ(format_duration(65.4), "1:05");
  EXPECT_EQ(format_duration(3723), "1:02:03");
  EXPECT_EQ(format_duration(-1), "?");
}

TEST(Progress, TerminalRendersBarRateEtaAndFigures) {
  std::ostringstream out;
  ProgressBar bar(100, ProgressConfig{"train", "it", 30.0, 0.0}, out, /*terminal=*/true);
  bar.update(50, {{"reward", -1.5}});
  const std::string line = bar.render(ProgressBar::Clock::now() + std::chrono::seconds(25));
  EXPECT_THAT(line, HasSubstr("train [##########----------] 50/100 it"));
  EXPECT_THAT(line, HasSubstr("2 it/s"));  // 50 in ~25 s
  EXPECT_THAT(line, HasSubstr("ETA 0:25"));
  EXPECT_THAT(line, HasSubstr("reward=-1.5"));
  EXPECT_THAT(out.str(), HasSubstr("\r"));
}

TEST(Progress, PlainOutputPrintsFirstThenOnlyEveryIntervalAndAtTheEnd) {
  std::ostringstream out;
  ProgressBar bar(10, ProgressConfig{"eval", "ep", 3600.0, 0.2}, out, /*terminal=*/false);
  for (int i = 1; i <= 9; ++i) bar.update(i);
  bar.update(10);  // completion always prints
  bar.update(10);  // ... once
  bar.finish();    // already shown: nothing more
  const std::string text = out.str();
  EXPECT_EQ(std::count(text.begin(), text.end(), '\n'), 2);
  EXPECT_THAT(text, HasSubstr("eval 1/10 ep"));
  EXPECT_THAT(text, HasSubstr("eval 10/10 ep"));
  EXPECT_EQ(text.find('\r'), std::string::npos);
  EXPECT_EQ(text.find('['), std::string::npos);
  std::ostringstream stopped;
  ProgressBar early(10, ProgressConfig{"eval", "ep", 3600.0, 0.2}, stopped, false);
  early.update(1);
  early.update(4);
  early.finish();  // stopped early: the last state is printed
  EXPECT_THAT(stopped.str(), HasSubstr("eval 4/10 ep"));
}

}  // namespace
}  // namespace smarl::core
