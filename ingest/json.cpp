// JSON logs: an array of sample objects, or columns {"mx": [...], ...},
// either optionally wrapped as {"metadata": {...}, "samples": ...}.
// Parsed to an nlohmann DOM, so memory is several times the file size.
#include "ingest/detail.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <utility>

namespace swinglab::ingest::detail {
namespace {

// ordered_json keeps keys in file order, so source_columns read as written.
using json = nlohmann::ordered_json;

std::string where(std::size_t index, std::string_view key) {
  return "samples[" + std::to_string(index) + "], key \"" + std::string(key) + "\"";
}

// A JSON number, or a string holding one (some loggers quote numbers).
std::expected<double, ParseError> value_of(const json& value, std::size_t index,
                                           std::string_view key) {
  if (value.is_number()) return value.get<double>();
  std::string shown = value.dump();
  if (value.is_string()) {
    double parsed = 0.0;
    const NumberStatus status = parse_number(value.get_ref<const std::string&>(), parsed);
    if (status == NumberStatus::Ok) return parsed;
    if (status == NumberStatus::NonFinite) {
      return std::unexpected(make_error(ParseError::Kind::NonFinite,
                                        where(index, key) + ": " + shown +
                                            " is not a finite number",
                                        0, 0, std::string(key)));
    }
  }
  return std::unexpected(make_error(ParseError::Kind::NotANumber,
                                    where(index, key) + ": " + shown + " is not a number", 0, 0,
                                    std::string(key)));
}

std::string metadata_text(const json& value) {
  return value.is_string() ? value.get<std::string>() : value.dump();
}

ParseError syntax_error(std::string_view bytes, const json::parse_error& error) {
  // nlohmann counts characters read, so the offending one is at byte - 1.
  const std::size_t offset = error.byte == 0 ? 0 : std::min<std::size_t>(error.byte - 1, bytes.size());
  const std::string_view before = bytes.substr(0, offset);
  const std::size_t line = 1 + static_cast<std::size_t>(std::count(before.begin(), before.end(), '\n'));
  const std::size_t last_newline = before.rfind('\n');
  const std::size_t column = last_newline == std::string_view::npos ? offset + 1 : offset - last_newline;
  std::string detail = error.what();
  const std::size_t colon = detail.find(": ", detail.find("parse error"));
  if (colon != std::string::npos) detail = detail.substr(colon + 2);
  return make_error(ParseError::Kind::BadJson,
                    "line " + std::to_string(line) + ", column " + std::to_string(column) +
                        ": invalid JSON: " + detail,
                    line, column);
}

struct TimeCheck {
  bool started = false;
  double previous = 0.0;
  std::size_t previous_index = 0;
};

std::expected<void, ParseError> check_time(TimeCheck& check, double t, std::size_t index,
                                           std::string_view key) {
  if (check.started && t < check.previous) {
    return std::unexpected(make_error(
        ParseError::Kind::TimeBackwards,
        where(index, key) + ": time goes backwards from " + format_double(check.previous) +
            " (samples[" + std::to_string(check.previous_index) + "]) to " + format_double(t),
        0, 0, std::string(key)));
  }
  check = TimeCheck{true, t, index};
  return {};
}

std::expected<void, ParseError> read_rows(const json& rows, const ParseOptions& options,
                                          ParsedLog& log) {
  if (rows.empty()) {
    return std::unexpected(make_error(ParseError::Kind::Empty, "no samples in the JSON array"));
  }
  if (!rows.front().is_object()) {
    return std::unexpected(
        make_error(ParseError::Kind::BadJson, "samples[0] is not an object of channel values"));
  }
  for (const auto& item : rows.front().items()) log.source_columns.push_back(item.key());
  auto bound = bind_columns(log.source_columns, options, log.unit, log.warnings);
  if (!bound) return std::unexpected(std::move(bound.error()));
  TimeCheck time;
  for (std::size_t k = 0; k < bound->size(); ++k) {
    if ((*bound)[k].channel) log.samples[*(*bound)[k].channel].reserve(rows.size());
  }
  for (std::size_t i = 0; i < rows.size(); ++i) {
    const json& row = rows[i];
    if (!row.is_object()) {
      return std::unexpected(make_error(ParseError::Kind::BadJson,
                                        "samples[" + std::to_string(i) + "] is not an object"));
    }
    for (std::size_t k = 0; k < bound->size(); ++k) {
      const ColumnBinding& binding = (*bound)[k];
      if (!binding.channel) continue;
      const std::string& key = log.source_columns[k];
      const auto found = row.find(key);
      if (found == row.end()) {
        return std::unexpected(make_error(
            ParseError::Kind::RaggedRow,
            "samples[" + std::to_string(i) + "]: key \"" + key + "\" missing (present in samples[0])",
            0, 0, key));
      }
      auto value = value_of(*found, i, key);
      if (!value) return std::unexpected(std::move(value.error()));
      const double scaled = *value * binding.scale;
      if (*binding.channel == Channel::t) {
        if (auto ok = check_time(time, scaled, i, key); !ok) return ok;
      }
      log.samples[*binding.channel].push_back(scaled);
    }
  }
  return {};
}

std::expected<void, ParseError> read_columns(const json& columns, const ParseOptions& options,
                                             ParsedLog& log) {
  std::vector<const json*> arrays;
  for (const auto& item : columns.items()) {
    if (item.value().is_array()) {
      log.source_columns.push_back(item.key());
      arrays.push_back(&item.value());
    } else if (item.key() != "metadata") {
      log.metadata[item.key()] = metadata_text(item.value());
    }
  }
  if (arrays.empty()) {
    return std::unexpected(make_error(
        ParseError::Kind::BadJson,
        "JSON object holds no sample columns (arrays) and no \"samples\" member"));
  }
  auto bound = bind_columns(log.source_columns, options, log.unit, log.warnings);
  if (!bound) return std::unexpected(std::move(bound.error()));
  std::optional<std::size_t> reference;
  for (std::size_t k = 0; k < bound->size(); ++k) {
    if (!(*bound)[k].channel) continue;
    if (!reference) {
      reference = k;
      continue;
    }
    if (arrays[k]->size() != arrays[*reference]->size()) {
      return std::unexpected(make_error(
          ParseError::Kind::RaggedRow,
          "column \"" + log.source_columns[k] + "\" has " + std::to_string(arrays[k]->size()) +
              " values where \"" + log.source_columns[*reference] + "\" has " +
              std::to_string(arrays[*reference]->size()),
          0, 0, log.source_columns[k]));
    }
  }
  if (arrays[*reference]->empty()) {
    return std::unexpected(make_error(ParseError::Kind::Empty, "the JSON columns are empty"));
  }
  for (std::size_t k = 0; k < bound->size(); ++k) {
    const ColumnBinding& binding = (*bound)[k];
    if (!binding.channel) continue;
    std::vector<double>& target = log.samples[*binding.channel];
    target.reserve(arrays[k]->size());
    TimeCheck time;
    for (std::size_t i = 0; i < arrays[k]->size(); ++i) {
      auto value = value_of((*arrays[k])[i], i, log.source_columns[k]);
      if (!value) return std::unexpected(std::move(value.error()));
      const double scaled = *value * binding.scale;
      if (*binding.channel == Channel::t) {
        if (auto ok = check_time(time, scaled, i, log.source_columns[k]); !ok) return ok;
      }
      target.push_back(scaled);
    }
  }
  return {};
}

}  // namespace

std::expected<ParsedLog, ParseError> parse_json(std::string_view bytes,
                                                const ParseOptions& options) {
  ParsedLog log;
  log.format = LogFormat::Json;
  json document;
  try {
    document = json::parse(bytes.begin(), bytes.end());
  } catch (const json::parse_error& error) {
    return std::unexpected(syntax_error(bytes, error));
  }

  const json* body = &document;
  if (document.is_object()) {
    if (const auto meta = document.find("metadata"); meta != document.end()) {
      if (!meta->is_object()) {
        return std::unexpected(
            make_error(ParseError::Kind::BadJson, "\"metadata\" must be an object"));
      }
      for (const auto& item : meta->items()) log.metadata[item.key()] = metadata_text(item.value());
    }
    for (const char* key : {"samples", "data"}) {
      if (const auto found = document.find(key); found != document.end()) {
        body = &*found;
        break;
      }
    }
  }
  std::expected<void, ParseError> read;
  if (body->is_array()) {
    read = read_rows(*body, options, log);
  } else if (body->is_object()) {
    read = read_columns(*body, options, log);
  } else {
    return std::unexpected(make_error(
        ParseError::Kind::BadJson,
        "expected an array of samples or an object of columns, found " +
            std::string(body->type_name())));
  }
  if (!read) return std::unexpected(std::move(read.error()));

  for (const char* key : {"unit", "units"}) {
    const auto found = log.metadata.find(key);
    if (found == log.metadata.end()) continue;
    if (log.unit.empty()) {
      log.unit = found->second;
    } else if (log.unit != found->second) {
      add_warning(log.warnings, "unit_conflict",
                  "metadata unit \"" + found->second + "\" differs from the column unit \"" +
                      log.unit + "\"; keeping \"" + log.unit + "\"");
    }
    break;
  }
  if (auto counted = check_sample_count(log.samples, options); !counted) {
    return std::unexpected(std::move(counted.error()));
  }
  return log;
}

}  // namespace swinglab::ingest::detail
