#include "algos/schedule.h"

namespace smarl::algos {

PiecewiseConstantSchedule::PiecewiseConstantSchedule(
    double init, std::vector<std::pair<int64_t, double>> boundaries_and_scales)
    : init_(init), boundaries_and_scales_(std::move(boundaries_and_scales)) {}

double PiecewiseConstantSchedule::value(int64_t step) const {
  double value = init_;
  for (const auto& [boundary, scale] : boundaries_and_scales_) {
    if (step >= boundary) value *= scale;
  }
  return value;
}

PiecewiseConstantSchedule PiecewiseConstantSchedule::half_and_three_quarters(double init,
                                                                             int64_t total_steps,
                                                                             double scale) {
  return PiecewiseConstantSchedule(
      init, {{static_cast<int64_t>(0.5 * total_steps), scale},
             {static_cast<int64_t>(0.75 * total_steps), scale}});
}

}  // namespace smarl::algos
