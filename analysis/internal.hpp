// Small helpers shared by the analysis sources (not part of the module's API):
// numbers in refusal messages, and the finiteness check of input series.
#pragma once

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <span>
#include <string>

namespace swinglab::analysis::internal {

// value with exactly `decimals` digits after the point, as messages quote it.
inline std::string fixed(double value, int decimals) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*f", decimals, value);
  return buffer;
}

inline bool all_finite(std::span<const double> values) {
  return std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); });
}

}  // namespace swinglab::analysis::internal
