// The log filter's names and the canonical form of its timestamps.
#include "pipeline/log_filter.hpp"

#include "analysis/swing_analysis.hpp"

#include <algorithm>
#include <array>
#include <charconv>
#include <chrono>
#include <cstdio>

namespace swinglab::pipeline {
namespace {

using storage::LogFilter;

constexpr std::array<LogFilterField, 11> kFields = {{
    {"device_id", &LogFilter::device, false, "", "Exact device id"},
    {"platform", &LogFilter::platform, false, "", "Exact platform"},
    {"case_label", &LogFilter::case_label, false, "", "Exact case label"},
    {"session_id", &LogFilter::session, false, "", "Exact session id"},
    {"tag", &LogFilter::tag, false, "", "A tag the log carries"},
    {"q", &LogFilter::text, false, "", "Substring of the file name or notes, case-insensitive"},
    {"from", &LogFilter::uploaded_from, true, "", "Uploaded at or after (ISO-8601 date or date-time)"},
    {"to", &LogFilter::uploaded_to, true, "", "Uploaded before (ISO-8601 date or date-time)"},
    {"status", &LogFilter::outcome, false, "",
     "Analysis outcome for the current analysis version: ok, refused, queued, running, succeeded, failed or none"},
    {"device", &LogFilter::device, false, "device_id", "Deprecated name of device_id"},
    {"session", &LogFilter::session, false, "session_id", "Deprecated name of session_id"},
}};

// Reads exactly `digits` decimal digits at `pos`; nullopt otherwise.
std::optional<int> digits_at(std::string_view text, std::size_t pos, std::size_t digits) {
  if (pos + digits > text.size()) return std::nullopt;
  int value = 0;
  const auto [end, ec] = std::from_chars(text.data() + pos, text.data() + pos + digits, value);
  if (ec != std::errc{} || end != text.data() + pos + digits) return std::nullopt;
  for (std::size_t i = pos; i < pos + digits; ++i) {
    if (text[i] < '0' || text[i] > '9') return std::nullopt;
  }
  return value;
}

constexpr std::string_view kForm = "use YYYY-MM-DD or YYYY-MM-DDTHH:MM:SS with Z or an offset like +01:00";

struct Clock {
  int hour = 0, minute = 0, second = 0, millisecond = 0, offset_minutes = 0;
};

// "THH:MM[:SS[.fff...]][Z|±HH:MM]" from `pos`; the error says what is wrong.
std::expected<Clock, std::string> parse_clock(std::string_view text, std::size_t pos) {
  Clock clock;
  const auto hour = digits_at(text, pos + 1, 2);
  const auto minute = digits_at(text, pos + 4, 2);
  if (!hour || !minute || text.size() < pos + 6 || text[pos + 3] != ':') return std::unexpected(std::string(kForm));
  clock.hour = *hour;
  clock.minute = *minute;
  pos += 6;
  if (pos < text.size() && text[pos] == ':') {
    const auto second = digits_at(text, pos + 1, 2);
    if (!second) return std::unexpected(std::string(kForm));
    clock.second = *second;
    pos += 3;
    if (pos < text.size() && (text[pos] == '.' || text[pos] == ',')) {
      std::size_t end = pos + 1;
      while (end < text.size() && text[end] >= '0' && text[end] <= '9') ++end;
      if (end == pos + 1) return std::unexpected(std::string(kForm));
      // Milliseconds are the stored resolution: further digits are truncated.
      std::string ms(text.substr(pos + 1, std::min<std::size_t>(3, end - pos - 1)));
      ms.resize(3, '0');
      clock.millisecond = std::stoi(ms);
      pos = end;
    }
  }
  if (clock.hour > 23) return std::unexpected("hour " + std::to_string(clock.hour) + " is not 0-23");
  if (clock.minute > 59) return std::unexpected("minute " + std::to_string(clock.minute) + " is not 0-59");
  if (clock.second > 59) return std::unexpected("second " + std::to_string(clock.second) + " is not 0-59");
  if (pos == text.size()) return std::unexpected("the time needs a zone: Z or an offset like +01:00");
  if (text[pos] == 'Z' || text[pos] == 'z') {
    if (pos + 1 != text.size()) return std::unexpected(std::string(kForm));
    return clock;
  }
  const auto off_hour = digits_at(text, pos + 1, 2);
  const auto off_minute = digits_at(text, pos + 4, 2);
  if ((text[pos] != '+' && text[pos] != '-') || !off_hour || !off_minute || text[pos + 3] != ':' ||
      pos + 6 != text.size() || *off_hour > 23 || *off_minute > 59) {
    return std::unexpected(std::string(kForm));
  }
  clock.offset_minutes = (text[pos] == '-' ? -1 : 1) * (*off_hour * 60 + *off_minute);
  return clock;
}

}  // namespace

std::span<const LogFilterField> log_filter_fields() { return kFields; }

std::string log_filter_names() {
  std::string out;
  for (const LogFilterField& field : log_filter_fields()) {
    if (!field.alias_of.empty()) continue;
    if (!out.empty()) out += ", ";
    out += field.name;
  }
  return out;
}

const LogFilterField* find_log_filter_field(std::string_view name) {
  for (const LogFilterField& field : log_filter_fields()) {
    if (field.name == name) return &field;
  }
  return nullptr;
}

std::expected<std::string, std::string> canonical_timestamp(std::string_view text) {
  const auto year = digits_at(text, 0, 4);
  const auto month = digits_at(text, 5, 2);
  const auto day = digits_at(text, 8, 2);
  if (!year || !month || !day || text[4] != '-' || text[7] != '-') return std::unexpected(std::string(kForm));
  if (*month < 1 || *month > 12) return std::unexpected("month " + std::to_string(*month) + " is not 1-12");
  const std::chrono::year_month_day date{std::chrono::year(*year), std::chrono::month(static_cast<unsigned>(*month)),
                                         std::chrono::day(static_cast<unsigned>(*day))};
  if (!date.ok()) return std::unexpected("day " + std::to_string(*day) + " is not in that month");
  Clock clock;
  if (text.size() > 10) {
    if (text[10] != 'T' && text[10] != 't' && text[10] != ' ') return std::unexpected(std::string(kForm));
    std::expected<Clock, std::string> parsed = parse_clock(text, 10);
    if (!parsed) return std::unexpected(parsed.error());
    clock = *parsed;
  }
  using namespace std::chrono;
  const sys_time<milliseconds> utc = sys_days(date) + hours(clock.hour) + minutes(clock.minute) +
                                     seconds(clock.second) + milliseconds(clock.millisecond) -
                                     minutes(clock.offset_minutes);
  const sys_days utc_day = floor<days>(utc);
  const year_month_day ymd(utc_day);
  const hh_mm_ss<milliseconds> time(utc - utc_day);
  const int y = static_cast<int>(ymd.year());
  if (y < 0 || y > 9999) return std::unexpected("the time is outside years 0000-9999 in UTC");
  char out[48];
  std::snprintf(out, sizeof out, "%04d-%02u-%02uT%02lld:%02lld:%02lld.%03lldZ", y, static_cast<unsigned>(ymd.month()),
                static_cast<unsigned>(ymd.day()), static_cast<long long>(time.hours().count()),
                static_cast<long long>(time.minutes().count()), static_cast<long long>(time.seconds().count()),
                static_cast<long long>(time.subseconds().count()));
  return std::string(out);
}

std::expected<void, std::string> set_log_filter_field(storage::LogFilter& filter, const LogFilterField& field,
                                                      std::string_view value) {
  if (value.empty()) return {};
  if (field.member == &LogFilter::outcome) {
    const auto* known = std::find(std::begin(storage::kOutcomeStatuses), std::end(storage::kOutcomeStatuses), value);
    if (known == std::end(storage::kOutcomeStatuses)) {
      std::string choices;
      for (std::string_view status : storage::kOutcomeStatuses) choices += (choices.empty() ? "" : ", ") + std::string(status);
      return std::unexpected("status \"" + std::string(value.substr(0, 64)) + "\" is not one of " + choices);
    }
    filter.outcome = std::string(value);
    // The outcome is judged against results of the version that runs now.
    filter.analysis_version = std::string(analysis::kAnalysisVersion);
    return {};
  }
  if (!field.timestamp) {
    filter.*(field.member) = std::string(value);
    return {};
  }
  std::expected<std::string, std::string> stamp = canonical_timestamp(value);
  if (!stamp) return std::unexpected(std::string(field.name) + " \"" + std::string(value) + "\": " + stamp.error());
  filter.*(field.member) = std::move(*stamp);
  return {};
}

}  // namespace swinglab::pipeline
