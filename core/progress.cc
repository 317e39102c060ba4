#include "core/progress.h"

#include <unistd.h>

#include <cmath>
#include <cstdio>
#include <sstream>

namespace smarl::core {

bool stdout_is_terminal() { return ::isatty(STDOUT_FILENO) != 0; }

std::string format_duration(double seconds) {
  if (!std::isfinite(seconds) || seconds < 0) return "?";
  const auto total = static_cast<int64_t>(std::llround(seconds));
  const int64_t h = total / 3600, m = (total / 60) % 60, s = total % 60;
  char buffer[32];
  if (h > 0) {
    std::snprintf(buffer, sizeof(buffer), "%lld:%02lld:%02lld", static_cast<long long>(h),
                  static_cast<long long>(m), static_cast<long long>(s));
  } else {
    std::snprintf(buffer, sizeof(buffer), "%lld:%02lld", static_cast<long long>(m),
                  static_cast<long long>(s));
  }
  return buffer;
}

ProgressBar::ProgressBar(int64_t total, ProgressConfig config, std::ostream& out, bool terminal)
    : total_(total),
      config_(std::move(config)),
      out_(out),
      terminal_(terminal),
      start_(Clock::now()),
      last_draw_(start_) {}

void ProgressBar::restart_clock(int64_t done) {
  done_ = start_done_ = done;
  start_ = Clock::now();
}

std::string ProgressBar::render(Clock::time_point now) const {
  std::ostringstream line;
  line << config_.label << " ";
  const double fraction = total_ > 0 ? std::min(1.0, static_cast<double>(done_) / total_) : 0.0;
  if (terminal_) {
    const int width = 20;
    const int filled = static_cast<int>(std::floor(fraction * width));
    line << "[" << std::string(filled, '#') << std::string(width - filled, '-') << "] ";
  }
  line << done_ << "/" << total_ << " " << config_.unit;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  const int64_t progressed = done_ - start_done_;
  char buffer[64];
  if (elapsed > 0 && progressed > 0) {
    const double rate = progressed / elapsed;
    std::snprintf(buffer, sizeof(buffer), "  %.3g %s/s", rate, config_.unit.c_str());
    line << buffer << "  ETA " << format_duration((total_ - done_) / rate);
  }
  line << "  elapsed " << format_duration(elapsed);
  for (const auto& [name, value] : figures_) {
    std::snprintf(buffer, sizeof(buffer), "  %s=%.4g", name.c_str(), value);
    line << buffer;
  }
  return line.str();
}

void ProgressBar::update(int64_t done, const Figures& figures) {
  done_ = done;
  if (!figures.empty()) figures_ = figures;
  const auto now = Clock::now();
  const double since = std::chrono::duration<double>(now - last_draw_).count();
  const double interval = terminal_ ? config_.redraw_interval_s : config_.plain_interval_s;
  if (drawn_ && since < interval && (done_ < total_ || drawn_done_ == done_)) return;
  last_draw_ = now;
  drawn_ = true;
  drawn_done_ = done_;
  if (terminal_) {
    out_ << "\r\033[K" << render(now) << std::flush;
  } else {
    out_ << render(now) << "\n" << std::flush;
  }
}

void ProgressBar::finish() {
  if (finished_) return;
  finished_ = true;
  if (!terminal_ && drawn_done_ == done_) return;  // the final state is already printed
  if (terminal_) {
    out_ << "\r\033[K" << render(Clock::now()) << "\n" << std::flush;
  } else {
    out_ << render(Clock::now()) << "\n" << std::flush;
  }
}

}  // namespace smarl::core
