// The element-wise mean of several saved copies of one network: the `torch::save(module, file)`
// archives of the same module at different iterations (a run's checkpoints), for
// `smarl average` (experiments/checkpoint_averaging.h). Averaging the weights of a policy over
// the tail of its training is stochastic weight averaging (Izmailov et al. 2018); the reference
// does not do it (docs/deviations.md).
#pragma once

#include <string>
#include <vector>

namespace smarl::experiments {

// Writes to `output` an archive of the same keys, nesting, shapes and dtypes as the `inputs`
// (at least one), each floating-point tensor the mean of the inputs' (summed in float64 in the
// given order, stored in its own dtype) and every other tensor (integer counters, flags) as the
// inputs hold it, which must be the same in all of them. Throws core::IoError for a file that
// cannot be read or written, core::Error for archives that differ in keys, nesting, shape, dtype
// or an integer tensor's value, and for an empty list.
void average_module_archives(const std::vector<std::string>& inputs, const std::string& output);

}  // namespace smarl::experiments
