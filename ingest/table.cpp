// The common end of the binary parsers: a table of named columns bound to
// channels like a header, and the resampling of one series at another's times.
#include "ingest/detail.hpp"

#include <algorithm>
#include <cmath>

namespace swinglab::ingest::detail {

std::expected<void, ParseError> assemble_table(NamedTable&& table, const ParseOptions& options,
                                               ParsedLog& log) {
  // A column with a NaN or infinity (an EKF not yet aligned, a sensor
  // failure) is left out whole: every value a log keeps is finite. The
  // parsers have refused such time and field values already.
  for (std::size_t i = table.names.size(); i-- > 0;) {
    const std::vector<double>& values = table.columns[i];
    if (std::all_of(values.begin(), values.end(), [](double v) { return std::isfinite(v); })) continue;
    add_warning(log.warnings, "non_finite_column",
                "column \"" + table.names[i] + "\" holds NaN or infinite values and was left out");
    table.names.erase(table.names.begin() + static_cast<std::ptrdiff_t>(i));
    table.columns.erase(table.columns.begin() + static_cast<std::ptrdiff_t>(i));
  }
  std::string unit;
  std::expected<std::vector<ColumnBinding>, ParseError> bound =
      bind_columns(table.names, options, unit, log.warnings);
  if (!bound) return std::unexpected(std::move(bound.error()));
  log.source_columns = table.names;
  for (std::size_t i = 0; i < table.names.size(); ++i) {
    const ColumnBinding& binding = (*bound)[i];
    if (!binding.channel) {
      log.extra_columns.push_back(NamedColumn{table.names[i], std::move(table.columns[i])});
      continue;
    }
    std::vector<double>& target = log.samples[*binding.channel];
    target = std::move(table.columns[i]);
    // Time is in seconds already; a mapped angle column in rad is still scaled.
    if (*binding.channel != Channel::t && binding.scale != 1.0) {
      for (double& value : target) value *= binding.scale;
    }
  }
  if (!unit.empty()) log.unit = unit;
  return {};
}

std::vector<double> resample(std::span<const double> x, std::span<const double> values,
                             std::span<const double> at, bool angle) {
  std::vector<double> out;
  out.reserve(at.size());
  if (x.empty() || values.size() != x.size()) {
    out.assign(at.size(), 0.0);
    return out;
  }
  std::size_t j = 0;
  for (const double where : at) {
    while (j + 1 < x.size() && x[j + 1] <= where) ++j;
    if (where <= x.front()) {
      out.push_back(values.front());
      continue;
    }
    if (j + 1 >= x.size()) {
      out.push_back(values.back());
      continue;
    }
    const double span = x[j + 1] - x[j];
    const double f = span > 0.0 ? (where - x[j]) / span : 0.0;
    double a = values[j];
    double b = values[j + 1];
    if (angle) {
      double d = std::fmod(b - a, 360.0);
      if (d > 180.0) d -= 360.0;
      if (d < -180.0) d += 360.0;
      double v = std::fmod(a + f * d, 360.0);
      if (v < 0.0) v += 360.0;
      out.push_back(v);
    } else {
      out.push_back(a + f * (b - a));
    }
  }
  return out;
}

}  // namespace swinglab::ingest::detail
