#include "experiments/report_numbers.h"

#include <cmath>
#include <cstdio>

namespace smarl::experiments {

std::string format_number(double value, const char* format) {
  if (!std::isfinite(value)) return "";
  char buffer[64];
  std::snprintf(buffer, sizeof(buffer), format, value);
  return buffer;
}

std::string table_number(double value) {
  return std::isfinite(value) ? format_number(value, "%.3f") : "n/a";
}

std::string table_mean_std(double mean, double std, const char* format) {
  if (!std::isfinite(mean)) return "n/a";
  const std::string text = format_number(mean, format);
  return std::isfinite(std) ? text + " ± " + format_number(std, format) : text;
}

core::Json json_number(double value) {
  return std::isfinite(value) ? core::Json(value) : core::Json(nullptr);
}

double json_number_or_nan(const core::Json& object, const char* key) {
  const auto it = object.find(key);
  return it != object.end() && it->is_number() ? it->get<double>() : std::nan("");
}

}  // namespace smarl::experiments
