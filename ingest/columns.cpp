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
  // Two columns of one channel: the higher rank takes it, the other stays a
  // plain column (Sensor Logger's "seconds_elapsed" beside its "time" in ns).
  // Equal ranks are a DuplicateColumn.
  int rank = 1;
  // A time name that says nothing of its clock ("time", "timestamp"): the clock
  // comes from the options, else from the sample spacing.
  bool clockless = false;
};

// Names seen in real logs and common logger software. Normalized, so
// "Mag.X", "mag-x" and "MAG X" all match "mag_x".
constexpr std::array kAliases = {
    Alias{"t", Channel::t, 1.0}, Alias{"time", Channel::t, 1.0, 1, true},
    Alias{"timestamp", Channel::t, 1.0, 1, true}, Alias{"elapsed_time", Channel::t, 1.0, 1, true},
    Alias{"seconds_elapsed", Channel::t, 1.0, 2}, Alias{"time_s", Channel::t, 1.0},
    Alias{"time_ns", Channel::t, kNanosecond}, Alias{"timestamp_ns", Channel::t, kNanosecond},
    Alias{"t_ns", Channel::t, kNanosecond}, Alias{"nanos", Channel::t, kNanosecond},
    Alias{"nanoseconds", Channel::t, kNanosecond}, Alias{"timeus", Channel::t, kMicrosecond, 2},
    Alias{"timems", Channel::t, kMillisecond, 2},
    Alias{"time_since_start_in_ms", Channel::t, kMillisecond},
    Alias{"time_since_start", Channel::t, 1.0, 1, true},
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
    Alias{"magnetometer_ga_0", Channel::mx, 1.0}, Alias{"magnetometer_0", Channel::mx, 1.0},
    Alias{"magnetic_field_x", Channel::mx, 1.0}, Alias{"magneticfieldx", Channel::mx, 1.0},
    Alias{"mag_field_x", Channel::mx, 1.0}, Alias{"b_x", Channel::mx, 1.0},
    Alias{"sensor_mag_x", Channel::mx, 1.0}, Alias{"mag_magx", Channel::mx, 1.0},

    Alias{"my", Channel::my, 1.0}, Alias{"magy", Channel::my, 1.0},
    Alias{"mag_y", Channel::my, 1.0}, Alias{"y", Channel::my, 1.0},
    Alias{"by", Channel::my, 1.0}, Alias{"hy", Channel::my, 1.0},
    Alias{"m_y", Channel::my, 1.0}, Alias{"magn_y", Channel::my, 1.0},
    Alias{"magnetometer_y", Channel::my, 1.0}, Alias{"magnetic_y", Channel::my, 1.0},
    Alias{"field_y", Channel::my, 1.0}, Alias{"compass_y", Channel::my, 1.0},
    Alias{"magnetometer_ga_1", Channel::my, 1.0}, Alias{"magnetometer_1", Channel::my, 1.0},
    Alias{"magnetic_field_y", Channel::my, 1.0}, Alias{"magneticfieldy", Channel::my, 1.0},
    Alias{"mag_field_y", Channel::my, 1.0}, Alias{"b_y", Channel::my, 1.0},
    Alias{"sensor_mag_y", Channel::my, 1.0}, Alias{"mag_magy", Channel::my, 1.0},
    Alias{"mz", Channel::mz, 1.0}, Alias{"magz", Channel::mz, 1.0},
    Alias{"mag_z", Channel::mz, 1.0}, Alias{"z", Channel::mz, 1.0},
    Alias{"bz", Channel::mz, 1.0}, Alias{"hz", Channel::mz, 1.0},
    Alias{"m_z", Channel::mz, 1.0}, Alias{"magn_z", Channel::mz, 1.0},
    Alias{"magnetometer_z", Channel::mz, 1.0}, Alias{"magnetic_z", Channel::mz, 1.0},
    Alias{"field_z", Channel::mz, 1.0}, Alias{"compass_z", Channel::mz, 1.0},
    Alias{"magnetometer_ga_2", Channel::mz, 1.0}, Alias{"magnetometer_2", Channel::mz, 1.0},
    Alias{"magnetic_field_z", Channel::mz, 1.0}, Alias{"magneticfieldz", Channel::mz, 1.0},
    Alias{"mag_field_z", Channel::mz, 1.0}, Alias{"b_z", Channel::mz, 1.0},
    Alias{"sensor_mag_z", Channel::mz, 1.0}, Alias{"mag_magz", Channel::mz, 1.0},

    Alias{"heading_ref", Channel::heading_ref, 1.0}, Alias{"heading", Channel::heading_ref, 1.0},
    Alias{"ref", Channel::heading_ref, 1.0}, Alias{"reference", Channel::heading_ref, 1.0},
    Alias{"ref_heading", Channel::heading_ref, 1.0},
    Alias{"reference_heading", Channel::heading_ref, 1.0},
    Alias{"heading_reference", Channel::heading_ref, 1.0},
    Alias{"turntable", Channel::heading_ref, 1.0}, Alias{"turntable_deg", Channel::heading_ref, 1.0},
    Alias{"turntable_angle", Channel::heading_ref, 1.0}, Alias{"yaw_ref", Channel::heading_ref, 1.0},
    Alias{"gnss_heading", Channel::heading_ref, 1.0}, Alias{"gps_heading", Channel::heading_ref, 1.0},
    Alias{"ship_head", Channel::heading_ref, 1.0}, Alias{"ships_head", Channel::heading_ref, 1.0},
    Alias{"true_heading", Channel::heading_ref, 1.0}, Alias{"magnetic_bearing", Channel::heading_ref, 1.0},

    Alias{"pitch", Channel::pitch, 1.0}, Alias{"ekf_pitch", Channel::pitch, 1.0},
    Alias{"roll", Channel::roll, 1.0}, Alias{"ekf_roll", Channel::roll, 1.0},
    Alias{"att_pitch", Channel::pitch, 1.0}, Alias{"att_roll", Channel::roll, 1.0},

    Alias{"ax", Channel::ax, 1.0}, Alias{"acc_x", Channel::ax, 1.0},
    Alias{"accel_x", Channel::ax, 1.0}, Alias{"accx", Channel::ax, 1.0},
    Alias{"a_x", Channel::ax, 1.0}, Alias{"accelerometer_x", Channel::ax, 1.0},
    Alias{"acceleration_x", Channel::ax, 1.0},
    Alias{"accelerometer_m_s2_0", Channel::ax, 1.0}, Alias{"imu_accx", Channel::ax, 1.0},
    Alias{"ay", Channel::ay, 1.0}, Alias{"acc_y", Channel::ay, 1.0},
    Alias{"accel_y", Channel::ay, 1.0}, Alias{"accy", Channel::ay, 1.0},
    Alias{"a_y", Channel::ay, 1.0}, Alias{"accelerometer_y", Channel::ay, 1.0},
    Alias{"acceleration_y", Channel::ay, 1.0},
    Alias{"accelerometer_m_s2_1", Channel::ay, 1.0}, Alias{"imu_accy", Channel::ay, 1.0},
    Alias{"az", Channel::az, 1.0}, Alias{"acc_z", Channel::az, 1.0},
    Alias{"accel_z", Channel::az, 1.0}, Alias{"accz", Channel::az, 1.0},
    Alias{"a_z", Channel::az, 1.0}, Alias{"accelerometer_z", Channel::az, 1.0},
    Alias{"acceleration_z", Channel::az, 1.0},
    Alias{"accelerometer_m_s2_2", Channel::az, 1.0}, Alias{"imu_accz", Channel::az, 1.0},

    // Angular rate in deg/s; a name or unit saying rad/s is converted (unit_scale).
    Alias{"gx", Channel::gx, 1.0},
    Alias{"gyro_x", Channel::gx, 1.0},
    Alias{"gyr_x", Channel::gx, 1.0},
    Alias{"gyrox", Channel::gx, 1.0},
    Alias{"gyrx", Channel::gx, 1.0},
    Alias{"gyroscope_x", Channel::gx, 1.0},
    Alias{"imu_gyrx", Channel::gx, 1.0},
    Alias{"angular_velocity_x", Channel::gx, 1.0},
    Alias{"rotation_rate_x", Channel::gx, 1.0},
    Alias{"gyro_rad_0", Channel::gx, kDegreesPerRadian},
    Alias{"gy", Channel::gy, 1.0},
    Alias{"gyro_y", Channel::gy, 1.0},
    Alias{"gyr_y", Channel::gy, 1.0},
    Alias{"gyroy", Channel::gy, 1.0},
    Alias{"gyry", Channel::gy, 1.0},
    Alias{"gyroscope_y", Channel::gy, 1.0},
    Alias{"imu_gyry", Channel::gy, 1.0},
    Alias{"angular_velocity_y", Channel::gy, 1.0},
    Alias{"rotation_rate_y", Channel::gy, 1.0},
    Alias{"gyro_rad_1", Channel::gy, kDegreesPerRadian},
    Alias{"gz", Channel::gz, 1.0},
    Alias{"gyro_z", Channel::gz, 1.0},
    Alias{"gyr_z", Channel::gz, 1.0},
    Alias{"gyroz", Channel::gz, 1.0},
    Alias{"gyrz", Channel::gz, 1.0},
    Alias{"gyroscope_z", Channel::gz, 1.0},
    Alias{"imu_gyrz", Channel::gz, 1.0},
    Alias{"angular_velocity_z", Channel::gz, 1.0},
    Alias{"rotation_rate_z", Channel::gz, 1.0},
    Alias{"gyro_rad_2", Channel::gz, kDegreesPerRadian},

    // Attitude quaternion, scalar first (q0 = w), body to NED (core/sample_table.hpp).
    Alias{"qw", Channel::qw, 1.0},
    Alias{"q0", Channel::qw, 1.0},
    Alias{"q_w", Channel::qw, 1.0},
    Alias{"quat_w", Channel::qw, 1.0},
    Alias{"quaternion_w", Channel::qw, 1.0},
    Alias{"q_0", Channel::qw, 1.0},
    Alias{"quaternion_0", Channel::qw, 1.0},
    Alias{"qx", Channel::qx, 1.0},
    Alias{"q1", Channel::qx, 1.0},
    Alias{"q_x", Channel::qx, 1.0},
    Alias{"quat_x", Channel::qx, 1.0},
    Alias{"quaternion_x", Channel::qx, 1.0},
    Alias{"q_1", Channel::qx, 1.0},
    Alias{"quaternion_1", Channel::qx, 1.0},
    Alias{"qy", Channel::qy, 1.0},
    Alias{"q2", Channel::qy, 1.0},
    Alias{"q_y", Channel::qy, 1.0},
    Alias{"quat_y", Channel::qy, 1.0},
    Alias{"quaternion_y", Channel::qy, 1.0},
    Alias{"q_2", Channel::qy, 1.0},
    Alias{"quaternion_2", Channel::qy, 1.0},
    Alias{"qz", Channel::qz, 1.0},
    Alias{"q3", Channel::qz, 1.0},
    Alias{"q_z", Channel::qz, 1.0},
    Alias{"quat_z", Channel::qz, 1.0},
    Alias{"quaternion_z", Channel::qz, 1.0},
    Alias{"q_3", Channel::qz, 1.0},
    Alias{"quaternion_3", Channel::qz, 1.0},
};

// The compass-heading column of a swing table (reference and compass
// readings, no field): used only when the file has no mx/my.
constexpr std::array<std::string_view, 9> kCompassNames = {
    "compass",         "compass_heading", "compass_reading", "magnetic_heading", "heading_compass",
    "compass_hdg",     "hdg_compass",     "compass_read",    "compass_course"};

bool is_compass_name(std::string_view raw) {
  std::string base = normalize_name(raw).base;
  for (std::string_view suffix : {"_deg", "_degrees"}) {
    if (base.size() > suffix.size() && base.ends_with(suffix)) base.resize(base.size() - suffix.size());
  }
  return std::find(kCompassNames.begin(), kCompassNames.end(), base) != kCompassNames.end();
}

// Unit suffixes written into a name ("heading_deg", "time_ms"); tried only
// when the full name is not an alias itself.
constexpr std::array<std::string_view, 16> kUnitSuffixes = {
    "_deg_s", "_rad_s", "_dps", "_deg", "_degrees", "_rad", "_ms", "_us", "_ns", "_s", "_ut", "_mg", "_gauss", "_nt", "_counts", "_g"};

bool is_field(Channel channel) {
  return channel == Channel::mx || channel == Channel::my || channel == Channel::mz;
}
bool is_angle(Channel channel) {
  return channel == Channel::heading_ref || channel == Channel::pitch || channel == Channel::roll;
}
bool is_rate(Channel channel) {
  return channel == Channel::gx || channel == Channel::gy || channel == Channel::gz;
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
    const std::optional<TimeUnit> clock = time_unit_from_string(unit);
    if (!clock) return std::nullopt;
    return seconds_per(*clock);
  }
  if (is_angle(channel)) {
    if (unit == "deg" || unit == "degrees" || unit == "\xC2\xB0") return 1.0;
    if (unit == "rad") return kDegreesPerRadian;
    return std::nullopt;
  }
  if (is_rate(channel)) {
    if (unit == "deg/s" || unit == "deg_s" || unit == "dps" || unit == "deg" || unit == "\xC2\xB0/s") return 1.0;
    if (unit == "rad/s" || unit == "rad_s" || unit == "rps" || unit == "rad") return kDegreesPerRadian;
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

std::string channel_name_list() {
  std::string out;
  for (std::string_view name : kChannelNames) {
    if (!out.empty()) out += ", ";
    out += name;
  }
  return out;
}

std::string to_lower(std::string_view text) {
  std::string out(text);
  for (char& c : out) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return out;
}

NormalizedName normalize_name(std::string_view raw) {
  std::string_view text = trim(raw);
  if (text.starts_with(kUtf8Bom)) text = trim(text.substr(kUtf8Bom.size()));
  NormalizedName result;
  std::string index;  // "magnetometer_ga[0]": an array index, part of the name
  if (!text.empty() && (text.back() == ']' || text.back() == ')')) {
    const char open = text.back() == ']' ? '[' : '(';
    const std::size_t start = text.rfind(open);
    if (start != std::string_view::npos) {
      const std::string_view inside = trim(text.substr(start + 1, text.size() - start - 2));
      const bool is_index = open == '[' && !inside.empty() && inside.size() <= 3 &&
                            std::all_of(inside.begin(), inside.end(),
                                        [](char c) { return c >= '0' && c <= '9'; });
      if (is_index) {
        index = std::string(inside);
      } else {
        result.unit = std::string(inside);
      }
      text = trim(text.substr(0, start));
    }
  }
  if (!index.empty()) {
    NormalizedName inner = normalize_name(text);
    inner.base += (inner.base.empty() ? "" : "_") + index;
    return inner;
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

// The index of the column a mapping names: by name first, then, for a
// number, by 1-based position.
std::optional<std::size_t> find_source(std::span<const std::string> names, std::string_view source) {
  const std::string_view wanted = trim(source);
  const auto found = std::find_if(names.begin(), names.end(), [&](const std::string& name) {
    return iequals(trim(name), wanted);
  });
  if (found != names.end()) return static_cast<std::size_t>(found - names.begin());
  if (wanted.empty() || wanted.size() > 9 ||
      !std::all_of(wanted.begin(), wanted.end(), [](char c) { return c >= '0' && c <= '9'; })) {
    return std::nullopt;
  }
  const std::size_t position = std::stoul(std::string(wanted));
  if (position == 0 || position > names.size()) return std::nullopt;
  return position - 1;
}

namespace {

// A column that probably holds the missing channel ("mag_a" for mx is not
// guessed; "magnetometer x", "Bx_raw", "MAG[0]" are), for the fix in a refusal.
std::optional<std::size_t> likely_column(std::span<const std::string> names, Channel channel,
                                         const std::vector<ColumnBinding>& bindings) {
  const char axis = channel == Channel::mx ? 'x' : 'y';
  const char index = channel == Channel::mx ? '0' : '1';
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (bindings[i].channel) continue;
    const std::string base = normalize_name(names[i]).base;
    if (base.size() < 2 || base.find_first_of("abcdefghijklmnopqrstuvwxyz") == std::string::npos) continue;
    const bool magnetic = base.find("mag") != std::string::npos || base.starts_with('b') ||
                          base.starts_with('h') || base.find("field") != std::string::npos ||
                          base.find("compass") != std::string::npos;
    if (!magnetic) continue;
    const char last = base.back();
    if (last == axis || (last == index && base.size() >= 2 && base[base.size() - 2] == '_')) return i;
  }
  return std::nullopt;
}

std::string missing_fix(std::span<const std::string> names, const std::vector<std::string>& missing,
                        const std::vector<ColumnBinding>& bindings) {
  std::string mapping;
  std::string said;
  for (const std::string& channel : missing) {
    const std::optional<std::size_t> guess =
        likely_column(names, *channel_from_name(channel), bindings);
    if (!guess) continue;
    const std::string name = quote_input(trim(names[*guess]));
    said += (said.empty() ? "map \"" : " and \"") + name + "\" as " + channel;
    mapping += (mapping.empty() ? "" : ",") + channel + ":" + format_column_mapping({{channel, name}}).substr(channel.size() + 1);
  }
  if (!said.empty()) return "; " + said + " with columns=" + mapping;
  const bool numbers_only = !names.empty() && std::all_of(names.begin(), names.end(), [](const std::string& name) {
    double ignored = 0.0;
    return parse_number(name, ignored) == NumberStatus::Ok;
  });
  if (numbers_only) {
    return "; the first line holds numbers, so the file has no header: name the columns by position "
           "with columns=mx:1,my:2 (counting from 1)";
  }
  return "; name the magnetometer columns with a mapping such as columns=mx:NAME,my:NAME (or by "
         "position, columns=mx:1,my:2)";
}

}  // namespace

bool names_have_required(std::span<const std::string> names, const ParseOptions& options) {
  auto has = [&](Channel channel) {
    const auto mapped = options.column_mapping.find(std::string(channel_name(channel)));
    if (mapped != options.column_mapping.end()) return find_source(names, mapped->second).has_value();
    return std::any_of(names.begin(), names.end(), [&](const std::string& name) {
      const auto alias = resolve_alias(name);
      return alias && alias->first.channel == channel;
    });
  };
  if (has(Channel::mx) && has(Channel::my)) return true;
  // A compass swing table: a reference and a compass heading.
  const auto compass = options.column_mapping.find(std::string(kCompassChannel));
  const bool have_compass =
      compass != options.column_mapping.end()
          ? find_source(names, compass->second).has_value()
          : std::any_of(names.begin(), names.end(), [](const std::string& name) { return is_compass_name(name); });
  return have_compass && has(Channel::heading_ref);
}

std::expected<std::vector<ColumnBinding>, ParseError> bind_columns(
    std::span<const std::string> names, const ParseOptions& options, std::string& unit,
    std::vector<ParseWarning>& warnings) {
  std::vector<ColumnBinding> bindings(names.size());
  std::vector<std::string> units(names.size());
  std::array<bool, kChannelCount> mapped{};
  std::array<std::optional<std::size_t>, kChannelCount> owner{};
  std::array<int, kChannelCount> owner_rank{};

  for (const auto& [channel_text, source] : options.column_mapping) {
    if (channel_text == kCompassChannel) continue;  // bound below, for a swing table
    const std::optional<Channel> channel = channel_from_name(channel_text);
    if (!channel) {
      return std::unexpected(make_error(
          ParseError::Kind::BadMapping,
          "column mapping names unknown channel \"" + channel_text + "\"; channels are " +
              channel_name_list()));
    }
    const std::optional<std::size_t> found = find_source(names, source);
    if (!found) {
      return std::unexpected(make_error(
          ParseError::Kind::MissingColumns,
          "mapped column \"" + quote_input(source) + "\" for channel \"" + channel_text +
              "\" not found; found " + quoted_list(names) +
              (names.empty() ? std::string() : " (or a position from 1 to " + std::to_string(names.size()) + ")"),
          0, 0, source));
    }
    const std::size_t index = *found;
    if (bindings[index].channel) {
      return std::unexpected(make_error(
          ParseError::Kind::DuplicateColumn,
          "column \"" + quote_input(names[index]) + "\" is mapped to both \"" +
              std::string(channel_name(*bindings[index].channel)) + "\" and \"" + channel_text +
              "\"",
          0, index + 1, names[index]));
    }
    const std::size_t slot = static_cast<std::size_t>(*channel);
    bindings[index].channel = channel;
    const NormalizedName normalized = normalize_name(names[index]);
    units[index] = normalized.unit;
    if (*channel == Channel::t && units[index].empty()) {
      // "time_ms" mapped as t still says its clock; a bare name does not.
      const auto alias = resolve_alias(names[index]);
      if (alias && alias->first.channel == Channel::t && !alias->first.clockless) {
        bindings[index].scale = alias->first.scale;
        units[index] = alias->second;
      } else {
        bindings[index].guess_clock = true;
      }
    }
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
      if (alias->first.rank < owner_rank[slot]) continue;
      if (alias->first.rank > owner_rank[slot]) {
        bindings[*owner[slot]] = ColumnBinding{};
        units[*owner[slot]].clear();
      } else {
        return std::unexpected(make_error(
            ParseError::Kind::DuplicateColumn,
            "columns \"" + quote_input(names[*owner[slot]]) + "\" and \"" + quote_input(names[i]) +
                "\" both mean \"" + std::string(channel_name(alias->first.channel)) +
                "\"; choose one with a column mapping, e.g. columns=" +
                std::string(channel_name(alias->first.channel)) + ":" +
                format_column_mapping({{"c", quote_input(trim(names[i]))}}).substr(2),
            0, i + 1, names[i]));
      }
    }
    owner[slot] = i;
    owner_rank[slot] = alias->first.rank;
    bindings[i].channel = alias->first.channel;
    bindings[i].scale = alias->first.scale;
    bindings[i].guess_clock = alias->first.clockless && alias->second.empty();
    units[i] = alias->second;
  }

  // A swing table: no field columns, but a compass heading and a reference.
  if (!owner[static_cast<std::size_t>(Channel::mx)] && !owner[static_cast<std::size_t>(Channel::my)]) {
    std::optional<std::size_t> compass;
    if (const auto mapped_compass = options.column_mapping.find(std::string(kCompassChannel));
        mapped_compass != options.column_mapping.end()) {
      compass = find_source(names, mapped_compass->second);
      if (!compass) {
        return std::unexpected(make_error(
            ParseError::Kind::MissingColumns,
            "mapped column \"" + quote_input(mapped_compass->second) + "\" for \"compass\" not found; found " +
                quoted_list(names),
            0, 0, mapped_compass->second));
      }
    } else {
      for (std::size_t i = 0; i < names.size() && !compass; ++i) {
        if (!bindings[i].channel && is_compass_name(names[i])) compass = i;
      }
    }
    if (compass && bindings[*compass].channel) {
      return std::unexpected(make_error(ParseError::Kind::DuplicateColumn,
                                        "column \"" + quote_input(names[*compass]) + "\" is mapped twice", 0,
                                        *compass + 1, names[*compass]));
    }
    if (compass && owner[static_cast<std::size_t>(Channel::heading_ref)]) {
      bindings[*compass].channel = Channel::mx;
      bindings[*compass].compass_heading = true;
      units[*compass] = normalize_name(names[*compass]).unit;
      owner[static_cast<std::size_t>(Channel::mx)] = *compass;
      owner[static_cast<std::size_t>(Channel::my)] = *compass;
    } else if (compass) {
      return std::unexpected(make_error(
          ParseError::Kind::MissingColumns,
          "column \"" + quote_input(names[*compass]) + "\" is a compass heading, but a swing table also needs "
          "the reference heading; found " + quoted_list(names) + "; map it with columns=ref:NAME"));
    }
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
        "missing required column(s) " + quoted_list(missing) + "; found " + quoted_list(names) +
            missing_fix(names, missing, bindings)));
  }

  std::vector<std::string> unused;
  std::string stated_by;  // the column whose unit was taken
  for (std::size_t i = 0; i < names.size(); ++i) {
    if (!bindings[i].channel) {
      unused.push_back(names[i]);
      continue;
    }
    const Channel channel = *bindings[i].channel;
    if (bindings[i].compass_heading) {
      if (!units[i].empty() && to_lower(units[i]) == "rad") bindings[i].scale = 180.0 / std::numbers::pi;
      continue;
    }
    if (is_field(channel)) {
      if (units[i].empty()) continue;
      std::expected<std::string, std::string> canonical = normalize_unit(units[i]);
      if (!canonical) {
        if (!options.unit.empty()) continue;  // the uploader's unit replaces it
        return std::unexpected(make_error(
            ParseError::Kind::BadUnit,
            "column \"" + quote_input(names[i]) + "\": " + canonical.error() +
                "; give the unit with unit=uT (or the right one)",
            0, i + 1, names[i]));
      }
      if (unit.empty()) {
        unit = *canonical;
        stated_by = names[i];
      } else if (unit != *canonical) {
        add_warning(warnings, "unit_conflict",
                    "column \"" + quote_input(names[i]) + "\" states unit \"" +
                        quote_input(units[i]) + "\" but \"" + quote_input(unit) +
                        "\" was stated first; keeping \"" + quote_input(unit) + "\"");
      }
      continue;
    }
    if (channel == Channel::t && options.time_unit) {
      bindings[i].scale = seconds_per(*options.time_unit);
      bindings[i].guess_clock = false;
      continue;
    }
    const std::optional<double> scale = unit_scale(channel, units[i]);
    if (!scale) {
      if (channel == Channel::t) {
        return std::unexpected(make_error(
            ParseError::Kind::BadUnit,
            "column \"" + quote_input(names[i]) + "\": time unit \"" + quote_input(units[i]) +
                "\" is not s, ms, us or ns; give the clock with time_unit=s (or ms, us, ns)",
            0, i + 1, names[i]));
      }
      add_warning(warnings, "unknown_unit",
                  "column \"" + quote_input(names[i]) + "\": unit \"" + quote_input(units[i]) +
                      "\" not understood; values kept as they are");
      continue;
    }
    bindings[i].scale *= *scale;
  }
  if (!unused.empty()) {
    add_warning(warnings, "unused_columns",
                "columns bound to no channel, kept as extra columns when numeric (map one with "
                "columns=ref:NAME, for example): " +
                    quoted_list(unused));
  }
  return bindings;
}

void finish_swing_table(ParsedLog& log, const std::vector<ColumnBinding>& bindings,
                        std::span<const std::string> names) {
  for (std::size_t i = 0; i < bindings.size(); ++i) {
    if (!bindings[i].compass_heading) continue;
    std::vector<double>& mx = log.samples[Channel::mx];
    std::vector<double>& my = log.samples[Channel::my];
    my.resize(mx.size());
    for (std::size_t k = 0; k < mx.size(); ++k) {
      const double angle = mx[k] * std::numbers::pi / 180.0;
      mx[k] = std::cos(angle);
      my[k] = -std::sin(angle);
    }
    log.unit.clear();
    add_warning(log.warnings, "swing_table",
                "no field columns: a compass swing table. mx, my are the unit vector of the compass heading \"" +
                    (i < names.size() ? quote_input(names[i]) : std::string("compass")) +
                    "\", so the ellipse is the unit circle and the deviation is reference - compass");
    return;
  }
}

void guess_clock(ParsedLog& log, const std::vector<ColumnBinding>& bindings,
                 std::span<const std::string> names) {
  for (std::size_t i = 0; i < bindings.size(); ++i) {
    if (bindings[i].channel != Channel::t) continue;
    if (!bindings[i].guess_clock) {
      const double scale = bindings[i].scale;
      log.time_unit = scale == 1e-3   ? TimeUnit::Milliseconds
                      : scale == 1e-6 ? TimeUnit::Microseconds
                      : scale == 1e-9 ? TimeUnit::Nanoseconds
                                      : TimeUnit::Seconds;
      return;
    }
    std::vector<double>& t = log.samples[Channel::t];
    const TimeUnit unit = guess_time_unit(t);
    log.time_unit = unit;
    if (unit == TimeUnit::Seconds) return;
    const double per = seconds_per(unit);
    for (double& value : t) value *= per;
    const std::string name = i < names.size() ? quote_input(names[i]) : std::string("t");
    add_warning(log.warnings, "time_unit_guessed",
                "column \"" + name + "\" states no clock; its sample spacing says " +
                    std::string(to_string(unit)) + ", so it was read as " +
                    std::string(to_string(unit)) + "; give time_unit=s (or ms, us, ns) if that is wrong");
    return;
  }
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
