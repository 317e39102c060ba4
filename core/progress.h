// Progress of long work. On a terminal: one redrawn line with a bar, rate, ETA and a few live
// figures. Otherwise (a log file, CI): a plain line every `plain_interval_s` seconds and at the end.
#pragma once

#include <chrono>
#include <cstdint>
#include <ostream>
#include <string>
#include <utility>
#include <vector>

namespace smarl::core {

struct ProgressConfig {
  std::string label = "progress";
  std::string unit = "it";
  double plain_interval_s = 30.0;  // seconds between plain lines when not on a terminal
  double redraw_interval_s = 0.2;  // seconds between redraws on a terminal
};

class ProgressBar {
 public:
  using Clock = std::chrono::steady_clock;
  using Figures = std::vector<std::pair<std::string, double>>;

  // `terminal` says whether `out` is a terminal (see stdout_is_terminal()).
  ProgressBar(int64_t total, ProgressConfig config, std::ostream& out, bool terminal);

  // Reports that `done` of `total` units are complete, with live figures to show.
  void update(int64_t done, const Figures& figures = {});
  // Draws the final state and ends the line.
  void finish();

  // The text shown for the current state (no carriage return), e.g.
  // "train [#####-----]  50/100 it  2.00 it/s  ETA 0:25  reward=-1.2".
  std::string render(Clock::time_point now) const;

  // Restarts the rate and ETA clock at `done` units (a resumed run).
  void restart_clock(int64_t done);

 private:
  int64_t total_;
  ProgressConfig config_;
  std::ostream& out_;
  bool terminal_;
  int64_t done_ = 0;
  int64_t start_done_ = 0;
  Figures figures_;
  Clock::time_point start_, last_draw_;
  bool drawn_ = false, finished_ = false;
  int64_t drawn_done_ = -1;  // `done` at the last draw
};

bool stdout_is_terminal();

// "1:02:03" / "2:03"
std::string format_duration(double seconds);

}  // namespace smarl::core
