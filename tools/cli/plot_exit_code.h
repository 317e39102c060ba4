// How a command ends after its plot script: drawn or skipped (a warning says why) exits 0, a failed
// script exits 1 with its error.
#pragma once

#include <iostream>
#include <string>

#include "experiments/report.h"

namespace smarl::cli {

// `files`: what the script draws, for the warning ("scaling.png").
inline int plot_exit_code(const experiments::PlotOutcome& plot, const std::string& files) {
  switch (plot.status) {
    case experiments::PlotOutcome::kDrawn:
      return 0;
    case experiments::PlotOutcome::kSkipped:
      std::cerr << "smarl: warning: " << files << " skipped: " << plot.message << "\n";
      return 0;
    case experiments::PlotOutcome::kFailed:
      std::cerr << "smarl: error: " << plot.message << "\n";
      return 1;
  }
  return 1;
}

}  // namespace smarl::cli
