// Clocks, field units, calendar timestamps and the column-mapping syntax:
// the small grammars that every format shares.
#include "ingest/detail.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <utility>

namespace swinglab::ingest {
namespace {

bool is_digit(char c) { return c >= '0' && c <= '9'; }

struct UnitName {
  std::string_view spelling;  // lower case
  std::string_view canonical;
};

// Lower-cased spellings of the closed set; "µ" is U+00B5, "μ" U+03BC.
constexpr std::array kUnitNames = {
    UnitName{"t", "T"},          UnitName{"tesla", "T"},
    UnitName{"mt", "mT"},        UnitName{"millitesla", "mT"},
    UnitName{"ut", "uT"},        UnitName{"\xC2\xB5t", "uT"},
    UnitName{"\xCE\xBCt", "uT"}, UnitName{"microtesla", "uT"},
    UnitName{"nt", "nT"},        UnitName{"nanotesla", "nT"},
    UnitName{"g", "G"},          UnitName{"ga", "G"},
    UnitName{"gauss", "G"},      UnitName{"mg", "mG"},
    UnitName{"mga", "mG"},       UnitName{"mgauss", "mG"},
    UnitName{"milligauss", "mG"}, UnitName{"counts", "counts"},
    UnitName{"count", "counts"}, UnitName{"raw", "counts"},
    UnitName{"lsb", "counts"},
};

constexpr std::string_view kUnitList =
    "T, mT, uT (µT), nT, G (gauss), mG (milligauss), counts, or counts*SCALE UNIT (e.g. counts*0.15uT)";

std::optional<std::string_view> plain_unit(std::string_view text) {
  const std::string lower = detail::to_lower(detail::trim(text));
  for (const UnitName& name : kUnitNames) {
    if (name.spelling == lower) return name.canonical;
  }
  return std::nullopt;
}

double plain_microtesla(std::string_view canonical) {
  if (canonical == "T") return 1e6;
  if (canonical == "mT") return 1e3;
  if (canonical == "uT") return 1.0;
  if (canonical == "nT") return 1e-3;
  if (canonical == "G") return 100.0;
  if (canonical == "mG") return 0.1;
  return 0.0;
}

// Channel names of a mapping, with the short forms people write.
std::optional<std::string> mapping_channel(std::string_view text) {
  const std::string lower = detail::to_lower(detail::trim(text));
  if (channel_from_name(lower) || lower == detail::kCompassChannel) return lower;
  if (lower == "compass_heading") return std::string(detail::kCompassChannel);
  if (lower == "ref" || lower == "reference" || lower == "heading") return std::string("heading_ref");
  if (lower == "time") return std::string("t");
  return std::nullopt;
}

ParseError mapping_error(std::size_t column, const std::string& message) {
  return detail::make_error(ParseError::Kind::BadMapping,
                            "column mapping, character " + std::to_string(column) + ": " + message +
                                "; write it as columns=mx:NAME,my:NAME (or positions, mx:1,my:2)",
                            0, column);
}

std::string channel_list() {
  std::string out;
  for (std::string_view name : kChannelNames) {
    if (!out.empty()) out += ", ";
    out += name;
  }
  return out + ", compass (a swing table's compass heading; ref means heading_ref)";
}

std::expected<ColumnMapping, ParseError> mapping_from_json(std::string_view text) {
  const nlohmann::json doc = nlohmann::json::parse(text, nullptr, false);
  if (doc.is_discarded() || !doc.is_object()) {
    return std::unexpected(mapping_error(1, "not a JSON object of channel: column"));
  }
  ColumnMapping mapping;
  for (const auto& [key, value] : doc.items()) {
    const std::optional<std::string> channel = mapping_channel(key);
    if (!channel) {
      return std::unexpected(mapping_error(
          1, "unknown channel \"" + detail::quote_input(key) + "\"; channels are " + channel_list()));
    }
    std::string source;
    if (value.is_string()) {
      source = value.get<std::string>();
    } else if (value.is_number_unsigned() && value.get<std::uint64_t>() > 0) {
      source = std::to_string(value.get<std::uint64_t>());
    } else {
      return std::unexpected(mapping_error(
          1, "the column for \"" + *channel + "\" must be a name or a position from 1"));
    }
    if (detail::trim(source).empty()) {
      return std::unexpected(mapping_error(1, "the column for \"" + *channel + "\" is empty"));
    }
    if (!mapping.emplace(*channel, std::string(detail::trim(source))).second) {
      return std::unexpected(mapping_error(1, "channel \"" + *channel + "\" is mapped twice"));
    }
  }
  return mapping;
}

}  // namespace

std::string_view to_string(TimeUnit unit) {
  switch (unit) {
    case TimeUnit::Seconds: return "s";
    case TimeUnit::Milliseconds: return "ms";
    case TimeUnit::Microseconds: return "us";
    case TimeUnit::Nanoseconds: return "ns";
  }
  return "s";
}

std::optional<TimeUnit> time_unit_from_string(std::string_view name) {
  const std::string lower = detail::to_lower(detail::trim(name));
  if (lower == "s" || lower == "sec" || lower == "secs" || lower == "second" || lower == "seconds") {
    return TimeUnit::Seconds;
  }
  if (lower == "ms" || lower == "msec" || lower == "millisecond" || lower == "milliseconds") {
    return TimeUnit::Milliseconds;
  }
  if (lower == "us" || lower == "\xC2\xB5s" || lower == "\xCE\xBCs" || lower == "usec" ||
      lower == "microsecond" || lower == "microseconds") {
    return TimeUnit::Microseconds;
  }
  if (lower == "ns" || lower == "nsec" || lower == "nanosecond" || lower == "nanoseconds") {
    return TimeUnit::Nanoseconds;
  }
  return std::nullopt;
}

double seconds_per(TimeUnit unit) {
  switch (unit) {
    case TimeUnit::Seconds: return 1.0;
    case TimeUnit::Milliseconds: return 1e-3;
    case TimeUnit::Microseconds: return 1e-6;
    case TimeUnit::Nanoseconds: return 1e-9;
  }
  return 1.0;
}

std::expected<std::string, std::string> normalize_unit(std::string_view text) {
  const std::string_view trimmed = detail::trim(text);
  if (std::optional<std::string_view> plain = plain_unit(trimmed)) return std::string(*plain);
  const std::string lower = detail::to_lower(trimmed);
  const std::string refused = "unit \"" + detail::quote_input(trimmed) + "\" is not one of " +
                              std::string(kUnitList);
  if (!lower.starts_with("counts")) return std::unexpected(refused);
  std::string_view rest = detail::trim(std::string_view(trimmed).substr(6));
  if (!rest.starts_with('*')) return std::unexpected(refused);
  rest = detail::trim(rest.substr(1));
  std::size_t end = 0;
  while (end < rest.size() && (is_digit(rest[end]) || rest[end] == '.' || rest[end] == 'e' ||
                               rest[end] == 'E' || rest[end] == '-' || rest[end] == '+')) {
    ++end;
  }
  double scale = 0.0;
  if (end == 0 || detail::parse_number(rest.substr(0, end), scale) != detail::NumberStatus::Ok ||
      !(scale > 0.0)) {
    return std::unexpected(refused + " (the scale must be a positive number)");
  }
  const std::optional<std::string_view> target = plain_unit(rest.substr(end));
  if (!target || *target == "counts") {
    return std::unexpected(refused + " (the unit after the scale must be T, mT, uT, nT, G or mG)");
  }
  return "counts*" + detail::format_double(scale) + std::string(*target);
}

std::optional<double> microtesla_per(std::string_view canonical_unit) {
  if (const auto counts = detail::counts_scale(canonical_unit)) {
    return counts->first * plain_microtesla(counts->second);
  }
  const double per = plain_microtesla(canonical_unit);
  if (per == 0.0) return std::nullopt;
  return per;
}

std::expected<ColumnMapping, ParseError> parse_column_mapping(std::string_view text) {
  const std::string_view trimmed = detail::trim(text);
  if (trimmed.starts_with('{')) return mapping_from_json(trimmed);
  ColumnMapping mapping;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    // One entry: channel, ':' or '=', source up to the next unquoted ',' or ';'.
    const std::size_t start = pos;
    std::size_t end = pos;
    bool quoted = false;
    while (end < text.size() && (quoted || (text[end] != ',' && text[end] != ';'))) {
      if (text[end] == '"') quoted = !quoted;
      ++end;
    }
    const std::string_view entry = text.substr(start, end - start);
    pos = end + 1;
    if (detail::trim(entry).empty()) {
      if (end >= text.size() && !mapping.empty()) break;
      return std::unexpected(mapping_error(start + 1, "empty entry"));
    }
    const std::size_t split = entry.find_first_of(":=");
    if (split == std::string_view::npos) {
      return std::unexpected(mapping_error(
          start + 1, "\"" + detail::quote_input(detail::trim(entry)) + "\" has no ':' between channel and column"));
    }
    const std::string_view channel_text = detail::trim(entry.substr(0, split));
    const std::optional<std::string> channel = mapping_channel(channel_text);
    if (!channel) {
      return std::unexpected(mapping_error(
          start + 1, "unknown channel \"" + detail::quote_input(channel_text) + "\"; channels are " +
                         channel_list()));
    }
    std::string_view source = detail::trim(entry.substr(split + 1));
    if (source.size() >= 2 && source.front() == '"' && source.back() == '"') {
      source = source.substr(1, source.size() - 2);
    }
    if (source.empty()) {
      return std::unexpected(mapping_error(start + split + 2, "no column given for \"" + *channel + "\""));
    }
    if (std::all_of(source.begin(), source.end(), is_digit) &&
        std::all_of(source.begin(), source.end(), [](char c) { return c == '0'; })) {
      return std::unexpected(mapping_error(start + split + 2, "positions count from 1"));
    }
    if (!mapping.emplace(*channel, std::string(source)).second) {
      return std::unexpected(mapping_error(start + 1, "channel \"" + *channel + "\" is mapped twice"));
    }
    if (end >= text.size()) break;
  }
  return mapping;
}

std::string format_column_mapping(const ColumnMapping& mapping) {
  std::string out;
  for (const auto& [channel, source] : mapping) {
    if (!out.empty()) out += ',';
    out += channel;
    out += ':';
    const bool quote = source.find_first_of(",;\"") != std::string::npos;
    if (quote) out += '"';
    out += source;
    if (quote) out += '"';
  }
  return out;
}

namespace detail {

std::optional<std::pair<double, std::string>> counts_scale(std::string_view canonical_unit) {
  if (!canonical_unit.starts_with("counts*")) return std::nullopt;
  const std::string_view rest = canonical_unit.substr(7);
  // The canonical form is the shortest number, then one of the plain units.
  for (std::string_view unit : {"mT", "uT", "nT", "mG", "T", "G"}) {
    if (!rest.ends_with(unit)) continue;
    double scale = 0.0;
    if (parse_number(rest.substr(0, rest.size() - unit.size()), scale) != NumberStatus::Ok) continue;
    return std::pair{scale, std::string(unit)};
  }
  return std::nullopt;
}

// Days from 1970-01-01 to a proleptic Gregorian date (H. Hinnant's algorithm).
std::int64_t days_from_civil(std::int64_t y, unsigned m, unsigned d) {
  y -= m <= 2 ? 1 : 0;
  const std::int64_t era = (y >= 0 ? y : y - 399) / 400;
  const auto yoe = static_cast<unsigned>(y - era * 400);
  const unsigned doy = (153 * (m + (m > 2 ? -3 : 9)) + 2) / 5 + d - 1;
  const unsigned doe = yoe * 365 + yoe / 4 - yoe / 100 + doy;
  return era * 146097 + static_cast<std::int64_t>(doe) - 719468;
}

std::optional<double> parse_datetime(std::string_view text) {
  text = trim(text);
  auto digits = [&](std::size_t at, std::size_t count, unsigned& value) {
    if (at + count > text.size()) return false;
    value = 0;
    for (std::size_t i = at; i < at + count; ++i) {
      if (!is_digit(text[i])) return false;
      value = value * 10 + static_cast<unsigned>(text[i] - '0');
    }
    return true;
  };
  unsigned year = 0, month = 0, day = 0, hour = 0, minute = 0, second = 0;
  if (!digits(0, 4, year) || text.size() < 19 || text[4] != '-' || !digits(5, 2, month) ||
      text[7] != '-' || !digits(8, 2, day) || (text[10] != 'T' && text[10] != ' ' && text[10] != 't') ||
      !digits(11, 2, hour) || text[13] != ':' || !digits(14, 2, minute) || text[16] != ':' ||
      !digits(17, 2, second)) {
    return std::nullopt;
  }
  static constexpr std::array<unsigned, 12> kDays = {31, 29, 31, 30, 31, 30, 31, 31, 30, 31, 30, 31};
  if (month < 1 || month > 12 || day < 1 || day > kDays[month - 1] || hour > 23 || minute > 59 ||
      second > 60) {
    return std::nullopt;
  }
  std::size_t pos = 19;
  double fraction = 0.0;
  if (pos < text.size() && (text[pos] == '.' || text[pos] == ',')) {
    double scale = 0.1;
    std::size_t count = 0;
    for (++pos; pos < text.size() && is_digit(text[pos]); ++pos, ++count) {
      fraction += scale * (text[pos] - '0');
      scale /= 10.0;
    }
    if (count == 0) return std::nullopt;
  }
  int offset_minutes = 0;
  if (pos < text.size()) {
    const char sign = text[pos];
    if ((sign == 'Z' || sign == 'z') && pos + 1 == text.size()) {
      ++pos;
    } else if (sign == '+' || sign == '-') {
      unsigned oh = 0, om = 0;
      if (!digits(pos + 1, 2, oh)) return std::nullopt;
      std::size_t next = pos + 3;
      if (next < text.size() && text[next] == ':') ++next;
      if (next < text.size()) {
        if (!digits(next, 2, om)) return std::nullopt;
        next += 2;
      }
      if (next != text.size() || oh > 23 || om > 59) return std::nullopt;
      offset_minutes = static_cast<int>(oh * 60 + om) * (sign == '-' ? -1 : 1);
      pos = next;
    } else {
      return std::nullopt;
    }
  }
  if (pos != text.size()) return std::nullopt;
  const std::int64_t days = days_from_civil(year, month, day);
  const double seconds = static_cast<double>(days) * 86400.0 + hour * 3600.0 + minute * 60.0 + second -
                         offset_minutes * 60.0;
  return seconds + fraction;
}

TimeUnit guess_time_unit(std::span<const double> raw) {
  std::vector<double> steps;
  steps.reserve(raw.size());
  for (std::size_t i = 1; i < raw.size(); ++i) {
    if (raw[i] > raw[i - 1]) steps.push_back(raw[i] - raw[i - 1]);
  }
  if (steps.empty()) return TimeUnit::Seconds;
  auto middle = steps.begin() + static_cast<std::ptrdiff_t>(steps.size() / 2);
  std::nth_element(steps.begin(), middle, steps.end());
  const double step = *middle;
  // A swing is sampled between a few per minute and a few kHz: as seconds,
  // any step up to 30 is believable, and seconds is what the file means
  // unless said otherwise.
  constexpr double kLongestSecondsStep = 30.0;
  if (step <= kLongestSecondsStep) return TimeUnit::Seconds;
  // Otherwise the finer clock whose step (around 20 Hz) and duration (around
  // five minutes) are likeliest for a swing.
  // The first value tells too: a clock since boot is below a day, one since
  // the Unix epoch is near 1.7e9 s.
  const double duration = raw.back() - raw.front();
  TimeUnit best = TimeUnit::Milliseconds;
  double best_score = 0.0;
  bool first = true;
  for (TimeUnit unit : {TimeUnit::Milliseconds, TimeUnit::Microseconds, TimeUnit::Nanoseconds}) {
    const double per = seconds_per(unit);
    const double start = std::abs(raw.front()) * per;
    const bool start_plausible = start < 86400.0 || (start > 1e9 && start < 2.5e9);
    const double score = std::abs(std::log10(step * per / 0.05)) +
                         0.35 * std::abs(std::log10(std::max(duration * per, 1e-12) / 300.0)) +
                         (start_plausible ? 0.0 : 1.0);
    if (first || score < best_score) {
      best = unit;
      best_score = score;
      first = false;
    }
  }
  return best;
}

}  // namespace detail
}  // namespace swinglab::ingest
