// Piecewise-constant schedules (optax piecewise_constant_schedule): the value is init times the
// product of the scales of every boundary with step >= boundary (the boundary step is already scaled).
#pragma once

#include <cstdint>
#include <utility>
#include <vector>

namespace smarl::algos {

class PiecewiseConstantSchedule {
 public:
  PiecewiseConstantSchedule(double init, std::vector<std::pair<int64_t, double>> boundaries_and_scales);
  // Constant `init`.
  explicit PiecewiseConstantSchedule(double init) : PiecewiseConstantSchedule(init, {}) {}

  double value(int64_t step) const;

  // init × scale from int(0.5·total_steps), × scale again from int(0.75·total_steps): DGPPO's CBF
  // weight (scale 2) and InforMARL's cost weight (scale 5).
  static PiecewiseConstantSchedule half_and_three_quarters(double init, int64_t total_steps,
                                                           double scale);

 private:
  double init_;
  std::vector<std::pair<int64_t, double>> boundaries_and_scales_;
};

}  // namespace smarl::algos
