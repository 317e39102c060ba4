// Sweep expansion (DESIGN §8): an experiment document with a "sweep" block becomes the list of its
// runs. JSON in, JSON out, no registries: experiment_spec.h validates the runs afterwards.
#pragma once

#include <vector>

#include "core/config.h"

namespace smarl::experiments {

// The runs of a sweep: the cartesian product of the sweep block's value lists (keys in sorted
// order, the last key varying fastest), each applied onto `doc` without its "sweep". A value that is
// an object is merged into the object at its path, unless it names a different "id" than the one
// there, in which case it replaces it (so {"id": "informarl"} does not inherit DGPPO's keys). A doc
// without a sweep expands to itself. Each expansion then has its "recipe" merged into "algo".
std::vector<core::Json> expand_sweep(const core::Json& doc);
// The same runs with their "recipe" block still apart (parse_experiment merges it), so that
// `smarl sweep` can apply --set recipe.KEY=... to every run after its axes.
std::vector<core::Json> expand_sweep_axes(const core::Json& doc);

}  // namespace smarl::experiments
