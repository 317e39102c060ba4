// How the reports (report.md/.csv/.json, scaling.*, selection.md) write numbers, in one place:
// a missing figure (NaN or infinite: no run logged it, or it is undefined) is "n/a" in a Markdown
// table, an empty CSV field and null in JSON; reading it back from JSON gives NaN.
#pragma once

#include <string>

#include "core/config.h"

namespace smarl::experiments {

// `value` through printf `format` ("%.3f", "%.10g"); "" for a missing value (a CSV field).
std::string format_number(double value, const char* format);

// A Markdown table cell: `value` to 3 decimals; "n/a" for a missing value.
std::string table_number(double value);

// A Markdown table cell over seeds: "mean ± std" through `format`; the mean alone where the std
// is missing (one seed); "n/a" where the mean is.
std::string table_mean_std(double mean, double std, const char* format = "%.3f");

// `value` as JSON; null for a missing value.
core::Json json_number(double value);

// object[key] where it is a number; NaN where it is absent, null or not a number.
double json_number_or_nan(const core::Json& object, const char* key);

}  // namespace smarl::experiments
