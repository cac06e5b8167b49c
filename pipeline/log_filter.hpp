// The log filter's vocabulary, shared by GET /api/v1/logs (query parameters),
// POST /api/v1/reprocess ("filter" object) and the CLI: one table of names, the
// deprecated aliases kept for one version, and the timestamp form of from/to.
#pragma once

#include <expected>
#include <optional>
#include <span>
#include <string>
#include <string_view>

#include "storage/store.hpp"

namespace swinglab::pipeline {

struct LogFilterField {
  std::string_view name;
  std::optional<std::string> storage::LogFilter::*member;
  bool timestamp;              // from/to: an ISO-8601 date or date-time
  std::string_view alias_of;   // non-empty: a deprecated name of that field
  std::string_view description;
};

// Every filter field, canonical names first, then the deprecated aliases.
std::span<const LogFilterField> log_filter_fields();

// "device_id, platform, ..." for messages: the canonical names only.
std::string log_filter_names();

// The field of that name (canonical or alias), or nullptr.
const LogFilterField* find_log_filter_field(std::string_view name);

// An ISO-8601 date ("2026-12-01", midnight UTC) or date-time with optional
// fraction and offset ("2026-12-01T08:30:00+01:00") as the stored form,
// "YYYY-MM-DDTHH:MM:SS.mmmZ" in UTC, so text order is time order. The error
// names what is wrong ("month 13 is not 1-12").
std::expected<std::string, std::string> canonical_timestamp(std::string_view text);

// Sets the named field; an empty value means "any". The error names the field
// and says what form it takes. Precondition: `field` from log_filter_fields().
std::expected<void, std::string> set_log_filter_field(storage::LogFilter& filter, const LogFilterField& field,
                                                      std::string_view value);

}  // namespace swinglab::pipeline
