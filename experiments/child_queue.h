// Child processes run a few at a time: `smarl scaling --jobs` starts its `smarl eval` processes
// through it.
#pragma once

#include <cstddef>
#include <functional>
#include <optional>
#include <vector>

#include "experiments/child_process.h"

namespace smarl::experiments {

// Starts children[i] in order, at most `jobs` (>= 1) running at once, and waits for all of them;
// on_start(i) is called just before children[i] starts. Once one has failed (non-zero exit) no
// further child starts; those running are waited for. The result holds each child's exit, nullopt
// for the ones never started. Throws core::IoError as start_child does (after waiting for the
// running ones).
std::vector<std::optional<ChildExit>> run_child_queue(const std::vector<ChildSpec>& children,
                                                      int jobs,
                                                      const std::function<void(size_t)>& on_start);

}  // namespace smarl::experiments
