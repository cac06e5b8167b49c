// Column-name aliases and unit hints, number parsing and error wording shared
// by the delimited, JSON and NMEA parsers.
#include "ingest/detail.hpp"

#include <fast_float/fast_float.h>

#include <algorithm>
#include <array>
#include <charconv>
#include <cmath>
#include <numbers>
#include <unordered_map>
#include <utility>

namespace swinglab::ingest::detail {
namespace {

constexpr double kMillisecond = 1e-3;
constexpr double kMicrosecond = 1e-6;
constexpr double kNanosecond = 1e-9;
constexpr double kDegreesPerRadian = 180.0 / std::numbers::pi;

struct Alias {
  std::string_view name;  // normalized form (lower case, '_' separated)
  Channel channel;
  double scale;
};

// Names seen in real logs and common logger software. Normalized, so
// "Mag.X", "mag-x" and "MAG X" all match "mag_x".
constexpr std::array kAliases = {
    Alias{"t", Channel::t, 1.0}, Alias{"time", Channel::t, 1.0},
    Alias{"timestamp", Channel::t, 1.0}, Alias{"time_s", Channel::t, 1.0},
    Alias{"timestamp_s", Channel::t, 1.0}, Alias{"t_s", Channel::t, 1.0},
    Alias{"seconds", Channel::t, 1.0}, Alias{"sec", Channel::t, 1.0},
    Alias{"elapsed", Channel::t, 1.0}, Alias{"elapsed_s", Channel::t, 1.0},
    Alias{"time_ms", Channel::t, kMillisecond}, Alias{"timestamp_ms", Channel::t, kMillisecond},
    Alias{"t_ms", Channel::t, kMillisecond}, Alias{"ms", Channel::t, kMillisecond},
    Alias{"millis", Channel::t, kMillisecond}, Alias{"milliseconds", Channel::t, kMillisecond},
    Alias{"time_us", Channel::t, kMicrosecond}, Alias{"timestamp_us", Channel::t, kMicrosecond},
    Alias{"t_us", Channel::t, kMicrosecond}, Alias{"micros", Channel::t, kMicrosecond},
    Alias{"microseconds", Channel::t, kMicrosecond},

    Alias{"mx", Channel::mx, 1.0}, Alias{"magx", Channel::mx, 1.0},
    Alias{"mag_x", Channel::mx, 1.0}, Alias{"x", Channel::mx, 1.0},
    Alias{"bx", Channel::mx, 1.0}, Alias{"hx", Channel::mx, 1.0},
    Alias{"m_x", Channel::mx, 1.0}, Alias{"magn_x", Channel::mx, 1.0},
    Alias{"magnetometer_x", Channel::mx, 1.0}, Alias{"magnetic_x", Channel::mx, 1.0},
    Alias{"field_x", Channel::mx, 1.0}, Alias{"compass_x", Channel::mx, 1.0},
    Alias{"my", Channel::my, 1.0}, Alias{"magy", Channel::my, 1.0},
    Alias{"mag_y", Channel::my, 1.0}, Alias{"y", Channel::my, 1.0},
    Alias{"by", Channel::my, 1.0}, Alias{"hy", Channel::my, 1.0},
    Alias{"m_y", Channel::my, 1.0}, Alias{"magn_y", Channel::my, 1.0},
    Alias{"magnetometer_y", Channel::my, 1.0}, Alias{"magnetic_y", Channel::my, 1.0},
    Alias{"field_y", Channel::my, 1.0}, Alias{"compass_y", Channel::my, 1.0},
    Alias{"mz", Channel::mz, 1.0}, Alias{"magz", Channel::mz, 1.0},
    Alias{"mag_z", Channel::mz, 1.0}, Alias{"z", Channel::mz, 1.0},
    Alias{"bz", Channel::mz, 1.0}, Alias{"hz", Channel::mz, 1.0},
    Alias{"m_z", Channel::mz, 1.0}, Alias{"magn_z", Channel::mz, 1.0},
    Alias{"magnetometer_z", Channel::mz, 1.0}, Alias{"magnetic_z", Channel::mz, 1.0},
    Alias{"field_z", Channel::mz, 1.0}, Alias{"compass_z", Channel::mz, 1.0},

    Alias{"heading_ref", Channel::heading_ref, 1.0}, Alias{"heading", Channel::heading_ref, 1.0},
    Alias{"ref", Channel::heading_ref, 1.0}, Alias{"reference", Channel::heading_ref, 1.0},
    Alias{"ref_heading", Channel::heading_ref, 1.0},
    Alias{"reference_heading", Channel::heading_ref, 1.0},
    Alias{"heading_reference", Channel::heading_ref, 1.0},
    Alias{"turntable", Channel::heading_ref, 1.0}, Alias{"turntable_deg", Channel::heading_ref, 1.0},
    Alias{"turntable_angle", Channel::heading_ref, 1.0}, Alias{"yaw_ref", Channel::heading_ref, 1.0},
    Alias{"gnss_heading", Channel::heading_ref, 1.0}, Alias{"gps_heading", Channel::heading_ref, 1.0},

    Alias{"pitch", Channel::pitch, 1.0}, Alias{"ekf_pitch", Channel::pitch, 1.0},
    Alias{"roll", Channel::roll, 1.0}, Alias{"ekf_roll", Channel::roll, 1.0},

    Alias{"ax", Channel::ax, 1.0}, Alias{"acc_x", Channel::ax, 1.0},
    Alias{"accel_x", Channel::ax, 1.0}, Alias{"accx", Channel::ax, 1.0},
    Alias{"a_x", Channel::ax, 1.0}, Alias{"accelerometer_x", Channel::ax, 1.0},
    Alias{"acceleration_x", Channel::ax, 1.0},
    Alias{"ay", Channel::ay, 1.0}, Alias{"acc_y", Channel::ay, 1.0},
    Alias{"accel_y", Channel::ay, 1.0}, Alias{"accy", Channel::ay, 1.0},
    Alias{"a_y", Channel::ay, 1.0}, Alias{"accelerometer_y", Channel::ay, 1.0},
    Alias{"acceleration_y", Channel::ay, 1.0},
    Alias{"az", Channel::az, 1.0}, Alias{"acc_z", Channel::az, 1.0},
    Alias{"accel_z", Channel::az, 1.0}, Alias{"accz", Channel::az, 1.0},
    Alias{"a_z", Channel::az, 1.0}, Alias{"accelerometer_z", Channel::az, 1.0},
    Alias{"acceleration_z", Channel::az, 1.0},
};

// Unit suffixes written into a name ("heading_deg", "time_ms"); tried only
// when the full name is not an alias itself.
constexpr std::array<std::string_view, 12> kUnitSuffixes = {
    "_deg", "_degrees", "_rad", "_ms", "_us", "_s", "_ut", "_mg", "_gauss", "_nt", "_counts", "_g"};

bool is_field(Channel channel) {
  return channel == Channel::mx || channel == Channel::my || channel == Channel::mz;
}
bool is_angle(Channel channel) {
  return channel == Channel::heading_ref || channel == Channel::pitch || channel == Channel::roll;
}

// Hashed once: a header of a million names must not scan the table per name and suffix.
std::optional<Alias> find_alias(std::string_view base) {
  static const std::unordered_map<std::string_view, Alias> kByName = [] {
    std::unordered_map<std::string_view, Alias> map;
    for (const Alias& alias : kAliases) map.emplace(alias.name, alias);
    return map;
  }();
  const auto found = kByName.find(base);
  if (found == kByName.end()) return std::nullopt;
  return found->second;
}

// A header of a million columns must not become a message of megabytes.
constexpr std::size_t kMaxListedNames = 20;

std::string quoted_list(std::span<const std::string> names) {
  std::string out;
  for (std::size_t i = 0; i < names.size() && i < kMaxListedNames; ++i) {
    if (!out.empty()) out += ", ";
    out += '"';
    out += quote_input(names[i]);
    out += '"';
  }
  if (names.size() > kMaxListedNames) {
    out += " and " + std::to_string(names.size() - kMaxListedNames) + " more";
  }
  return out.empty() ? std::string("nothing") : out;
}

bool iequals(std::string_view a, std::string_view b) {
  return a.size() == b.size() && to_lower(a) == to_lower(b);
}

// Scale implied by a unit hint on a time or angle column; nullopt when the
// hint is not understood (the caller warns and keeps the value as is).
std::optional<double> unit_scale(Channel channel, std::string_view unit_hint) {
  const std::string unit = to_lower(unit_hint);
  if (unit.empty()) return 1.0;
  if (channel == Channel::t) {
    if (unit == "s" || unit == "sec" || unit == "seconds") return 1.0;
    if (unit == "ms") return kMillisecond;
    if (unit == "us" || unit == "\xC2\xB5s") return kMicrosecond;
    if (unit == "ns") return kNanosecond;
    return std::nullopt;
  }
  if (is_angle(channel)) {
    if (unit == "deg" || unit == "degrees" || unit == "\xC2\xB0") return 1.0;
    if (unit == "rad") return kDegreesPerRadian;
    return std::nullopt;
  }
  return 1.0;
}

// Resolves one name via the aliases: the full base first, then without a unit suffix.
std::optional<std::pair<Alias, std::string>> resolve_alias(std::string_view raw) {
  NormalizedName normalized = normalize_name(raw);
  if (std::optional<Alias> alias = find_alias(normalized.base)) {
    return std::pair{*alias, normalized.unit};
  }
  if (!normalized.unit.empty()) return std::nullopt;
  for (std::string_view suffix : kUnitSuffixes) {
    const std::string& base = normalized.base;
    if (base.size() > suffix.size() && base.ends_with(suffix)) {
      std::string_view stem(base.data(), base.size() - suffix.size());
      if (std::optional<Alias> alias = find_alias(stem)) {
        return std::pair{*alias, std::string(suffix.substr(1))};
      }
    }
  }
  return std::nullopt;
}

}  // namespace

std::string to_lower(std::string_view text) {
  std::string out(text);
  for (char& c : out) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return out;
}

std::string_view trim(std::string_view text) {
  while (!text.empty() && (text.front() == ' ' || text.front() == '\t')) text.remove_prefix(1);
  while (!text.empty() && (text.back() == ' ' || text.back() == '\t' || text.back() == '\r')) {
    text.remove_suffix(1);
  }
  return text;
}

NormalizedName normalize_name(std::string_view raw) {
  std::string_view text = trim(raw);
  if (text.starts_with(kUtf8Bom)) text = trim(text.substr(kUtf8Bom.size()));
  NormalizedName result;
  if (!text.empty() && (text.back() == ']' || text.back() == ')')) {
    const char open = text.back() == ']' ? '[' : '(';
    const std::size_t start = text.rfind(open);
    if (start != std::string_view::npos) {
      result.unit = std::string(trim(text.substr(start + 1, text.size() - start - 2)));
      text = trim(text.substr(0, start));
    }
  }
  for (char c : text) {
    const bool separator = c == ' ' || c == '\t' || c == '-' || c == '.' || c == '/' ||
                           c == ':' || c == '_';
    if (separator) {
      if (!result.base.empty() && result.base.back() != '_') result.base += '_';
      continue;
    }
    result.base += (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c;
  }
  while (!result.base.empty() && result.base.back() == '_') result.base.pop_back();
  return result;
}

bool names_have_required(std::span<const std::string> names, const ParseOptions& options) {
  auto has = [&](Channel channel) {
    const auto mapped = options.column_mapping.find(std::string(channel_name(channel)));
    if (mapped != options.column_mapping.end()) {
      return std::any_of(names.begin(), names.end(), [&](const std::string& name) {
        return iequals(trim(name), trim(mapped->second));
      });
    }
    return std::any_of(names.begin(), names.end(), [&](const std::string& name) {
      const auto alias = resolve_alias(name);
      return alias && alias->first.channel == channel;
    });
  };
  return has(Channel::mx) && has(Channel::my);
}

std::expected<std::vector<ColumnBinding>, ParseError> bind_columns(
    std::span<const std::string> names, const ParseOptions& options, std::string& unit,
    std::vector<ParseWarning>& warnings) {
  std::vector<ColumnBinding> bindings(names.size());
  std::vector<std::string> units(names.size());
  std::array<bool, kChannelCount> mapped{};
  std::array<std::optional<std::size_t>, kChannelCount> owner{};

  for (const auto& [channel_text, source] : options.column_mapping) {
    const std::optional<Channel> channel = channel_from_name(channel_text);
    if (!channel) {
      return std::unexpected(make_error(
          ParseError::Kind::BadMapping,
          "column mapping names unknown channel \"" + channel_text + "\"; channels are t, mx, "
          "my, mz, heading_ref, pitch, roll, ax, ay, az"));
    }
    const auto found = std::find_if(names.begin(), names.end(), [&](const std::string& name) {
      return iequals(trim(name), trim(source));
    });
    if (found == names.end()) {
      return std::unexpected(make_error(
          ParseError::Kind::MissingColumns,
          "mapped column \"" + source + "\" for channel \"" + channel_text +
              "\" not found; found " + quoted_list(names),
          0, 0, source));
    }
    const auto index = static_cast<std::size_t>(found - names.begin());
    if (bindings[index].channel) {
      return std::unexpected(make_error(
          ParseError::Kind::DuplicateColumn,
          "column \"" + quote_input(*found) + "\" is mapped to both \"" +
              std::string(channel_name(*bindings[index].channel)) + "\" and \"" + channel_text +
              "\"",
          0, index + 1, *found));
    }
    const std::size_t slot = static_cast<std::size_t>(*channel);
    bindings[index].channel = channel;
    units[index] = normalize_name(*found).unit;
    mapped[slot] = true;
    owner[slot] = index;
  }

  for (std::size_t i = 0; i < names.size(); ++i) {
    if (bindings[i].channel) continue;
    const auto alias = resolve_alias(names[i]);
    if (!alias) continue;
    const std::size_t slot = static_cast<std::size_t>(alias->first.channel);
    if (mapped[slot]) continue;  // the explicit mapping wins over aliases
    if (owner[slot]) {
      return std::unexpected(make_error(
          ParseError::Kind::DuplicateColumn,
          "columns \"" + quote_input(names[*owner[slot]]) + "\" and \"" + quote_input(names[i]) +
              "\" both mean \"" +
              std::string(channel_name(alias->first.channel)) +
              "\"; choose one with a column mapping",
          0, i + 1, names[i]));
    }
    owner[slot] = i;
    bindings[i].channel = alias->first.channel;
    bindings[i].scale = alias->first.scale;
    units[i] = alias->second;
  }

  std::vector<std::string> missing;
  for (Channel required : {Channel::mx, Channel::my}) {
    if (!owner[static_cast<std::size_t>(required)]) {
      missing.emplace_back(channel_name(required));
    }
  }
  if (!missing.empty()) {
    return std::unexpected(make_error(
        ParseError::Kind::MissingColumns,
        "missing required column(s) " + quoted_list(missing) + "; found " + quoted_list(names)));
  }

  std::vector<std::string> unused;
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (!bindings[i].channel) {
      unused.push_back(names[i]);
      continue;
    }
    const Channel channel = *bindings[i].channel;
    if (is_field(channel)) {
      if (units[i].empty()) continue;
      if (unit.empty()) {
        unit = units[i];
      } else if (unit != units[i]) {
        add_warning(warnings, "unit_conflict",
                    "column \"" + quote_input(names[i]) + "\" states unit \"" +
                        quote_input(units[i]) + "\" but \"" + quote_input(unit) +
                        "\" was stated first; keeping \"" + quote_input(unit) + "\"");
      }
      continue;
    }
    const std::optional<double> scale = unit_scale(channel, units[i]);
    if (!scale) {
      add_warning(warnings, "unknown_unit",
                  "column \"" + quote_input(names[i]) + "\": unit \"" + quote_input(units[i]) +
                      "\" not understood; values kept as they are");
      continue;
    }
    bindings[i].scale *= *scale;
  }
  if (!unused.empty()) {
    add_warning(warnings, "unused_columns",
                "columns not used (map them with a column mapping if needed): " +
                    quoted_list(unused));
  }
  return bindings;
}

NumberStatus parse_number(std::string_view text, double& value, char decimal_point) {
  text = trim(text);
  if (text.size() > 1 && text.front() == '+' && text[1] != '-' && text[1] != '+') {
    text.remove_prefix(1);
  }
  if (text.empty()) return NumberStatus::NotANumber;
  const char* first = text.data();
  const char* last = first + text.size();
  const fast_float::parse_options format(fast_float::chars_format::general, decimal_point);
  const fast_float::from_chars_result result =
      fast_float::from_chars_advanced(first, last, value, format);
  if (result.ec != std::errc() || result.ptr != last) return NumberStatus::NotANumber;
  if (!std::isfinite(value)) return NumberStatus::NonFinite;
  return NumberStatus::Ok;
}

std::string format_double(double value) {
  std::array<char, 32> buffer{};
  const std::to_chars_result result =
      std::to_chars(buffer.data(), buffer.data() + buffer.size(), value);
  return std::string(buffer.data(), result.ptr);
}

ParseError make_error(ParseError::Kind kind, std::string message, std::size_t line,
                      std::size_t column, std::string column_name) {
  return ParseError{kind, std::move(message), line, column, std::move(column_name), std::nullopt};
}

ParseError number_error(NumberStatus status, std::string_view text, std::size_t line,
                        std::size_t column, std::string_view column_name) {
  const std::string where =
      "line " + std::to_string(line) + ", column \"" + quote_input(column_name) + "\": ";
  const std::string shown = "\"" + quote_input(trim(text)) + "\"";
  if (status == NumberStatus::NonFinite) {
    return make_error(ParseError::Kind::NonFinite, where + shown + " is not a finite number",
                      line, column, std::string(column_name));
  }
  return make_error(ParseError::Kind::NotANumber, where + shown + " is not a number", line,
                    column, std::string(column_name));
}

ParseError conversion_error(std::string_view text, double scale, std::size_t line,
                            std::size_t column, std::string_view column_name) {
  return make_error(ParseError::Kind::NonFinite,
                    "line " + std::to_string(line) + ", column \"" + quote_input(column_name) +
                        "\": \"" + quote_input(trim(text)) +
                        "\" is outside the range of a double after unit conversion (x " +
                        format_double(scale) + ")",
                    line, column, std::string(column_name));
}

void add_warning(std::vector<ParseWarning>& warnings, std::string code, std::string message,
                 std::size_t line) {
  if (warnings.size() + 1 < kMaxWarnings) {
    warnings.push_back(ParseWarning{std::move(code), std::move(message), line});
  } else if (warnings.size() + 1 == kMaxWarnings) {
    warnings.push_back(ParseWarning{"more_warnings", "further warnings were left out", 0});
  }
}

std::expected<void, ParseError> check_sample_count(const SampleTable& samples,
                                                   const ParseOptions& options) {
  if (samples.size() >= options.min_samples) return {};
  return std::unexpected(make_error(ParseError::Kind::TooFewSamples,
                                    std::to_string(samples.size()) + " samples; at least " +
                                        std::to_string(options.min_samples) + " are needed"));
}

}  // namespace swinglab::ingest::detail
