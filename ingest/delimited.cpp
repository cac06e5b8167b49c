// Delimited text logs: a header row (comma, semicolon, tab or whitespace
// separated, detected from the header), optionally preceded by comment lines
// and "key,value" preamble lines such as the QMC5883L logger's "Fs,50.00".
#include "ingest/detail.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <utility>

namespace swinglab::ingest::detail {
namespace {

// Lines before the header that are not comments ("Fs,50.00") are accepted as
// preamble up to this count; beyond it the first line is taken as a bad header.
constexpr std::size_t kMaxPreambleLines = 16;

// Columns bound to no channel kept as extra columns, at most.
constexpr std::size_t kMaxExtraColumns = 256;
// A line with more fields than this is refused before any name or row is
// built: the widest real exports (every topic of a flight log flattened) have
// a few thousand columns, and a million-column header would otherwise cost
// over a hundred bytes per column in names, bindings and units.
constexpr std::size_t kMaxColumns = 16384;

// Longer "key: value" comments are prose, not metadata.
constexpr std::size_t kMaxMetadataKey = 32;

enum class Delimiter { Comma, Semicolon, Tab, Whitespace };

char delimiter_char(Delimiter delimiter) {
  switch (delimiter) {
    case Delimiter::Comma: return ',';
    case Delimiter::Semicolon: return ';';
    case Delimiter::Tab: return '\t';
    case Delimiter::Whitespace: return ' ';
  }
  return ',';
}

// Walks the text line by line without copying; numbers lines from 1.
class LineCursor {
 public:
  explicit LineCursor(std::string_view bytes) : bytes_(bytes) {}
  bool next(std::string_view& line) {
    if (pos_ >= bytes_.size()) return false;
    const std::size_t end = bytes_.find('\n', pos_);
    const std::size_t stop = end == std::string_view::npos ? bytes_.size() : end;
    line = bytes_.substr(pos_, stop - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = stop + 1;
    ++number_;
    return true;
  }
  std::size_t number() const { return number_; }
  std::string_view rest() const { return pos_ < bytes_.size() ? bytes_.substr(pos_) : ""; }

 private:
  std::string_view bytes_;
  std::size_t pos_ = 0;
  std::size_t number_ = 0;
};

bool is_blank(std::string_view line) { return trim(line).empty(); }

// Every field a number: the first line of a file without a header.
bool all_numbers(const std::vector<std::string>& fields, bool comma_decimals) {
  if (fields.empty()) return false;
  return std::all_of(fields.begin(), fields.end(), [&](const std::string& field) {
    double ignored = 0.0;
    if (parse_number(field, ignored) == NumberStatus::Ok) return true;
    return comma_decimals && parse_number(field, ignored, ',') == NumberStatus::Ok;
  });
}

// Lines holding anything but blanks: an upper bound on the data rows.
std::size_t count_content_lines(std::string_view text) {
  std::size_t count = 0;
  bool content = false;
  for (const char c : text) {
    if (c == '\n') {
      count += content ? 1U : 0U;
      content = false;
    } else if (c != ' ' && c != '\t' && c != '\r') {
      content = true;
    }
  }
  return count + (content ? 1U : 0U);
}

bool is_comment(std::string_view line) {
  const std::string_view text = trim(line);
  return text.starts_with('#') || text.starts_with("//");
}

Delimiter detect_delimiter(std::string_view header) {
  std::size_t tabs = 0;
  std::size_t semicolons = 0;
  std::size_t commas = 0;
  bool quoted = false;
  for (char c : header) {
    if (c == '"') quoted = !quoted;
    if (quoted) continue;
    tabs += c == '\t' ? 1U : 0U;
    semicolons += c == ';' ? 1U : 0U;
    commas += c == ',' ? 1U : 0U;
  }
  if (tabs == 0 && semicolons == 0 && commas == 0) return Delimiter::Whitespace;
  if (tabs >= semicolons && tabs >= commas) return Delimiter::Tab;
  if (semicolons >= commas) return Delimiter::Semicolon;
  return Delimiter::Comma;
}

// Splits one line into fields (views into the line). A quoted field loses its
// quotes; a doubled quote inside stays doubled (only header names unescape it).
void split_fields(std::string_view line, Delimiter delimiter, std::vector<std::string_view>& out) {
  out.clear();
  if (delimiter == Delimiter::Whitespace) {
    std::size_t pos = 0;
    while (true) {
      while (pos < line.size() && (line[pos] == ' ' || line[pos] == '\t')) ++pos;
      if (pos >= line.size()) return;
      if (line[pos] == '"') {
        const std::size_t close = line.find('"', pos + 1);
        const std::size_t stop = close == std::string_view::npos ? line.size() : close;
        out.push_back(line.substr(pos + 1, stop - pos - 1));
        pos = stop + 1;
        continue;
      }
      std::size_t end = pos;
      while (end < line.size() && line[end] != ' ' && line[end] != '\t') ++end;
      out.push_back(line.substr(pos, end - pos));
      pos = end;
    }
  }
  const char separator = delimiter_char(delimiter);
  std::size_t pos = 0;
  while (true) {
    std::size_t start = pos;
    while (start < line.size() && (line[start] == ' ' || line[start] == '\t') &&
           line[start] != separator) {
      ++start;
    }
    if (start < line.size() && line[start] == '"') {
      std::size_t close = start + 1;
      while (true) {
        close = line.find('"', close);
        if (close == std::string_view::npos || close + 1 >= line.size() || line[close + 1] != '"') {
          break;
        }
        close += 2;  // doubled quote inside the field
      }
      if (close == std::string_view::npos) {
        out.push_back(line.substr(start + 1));
        return;
      }
      out.push_back(line.substr(start + 1, close - start - 1));
      const std::size_t after = line.find(separator, close + 1);
      if (after == std::string_view::npos) return;
      pos = after + 1;
      continue;
    }
    const std::size_t next = line.find(separator, pos);
    if (next == std::string_view::npos) {
      out.push_back(trim(line.substr(pos)));
      return;
    }
    out.push_back(trim(line.substr(pos, next - pos)));
    pos = next + 1;
  }
}

std::vector<std::string> header_names(std::string_view line, Delimiter delimiter) {
  std::vector<std::string_view> fields;
  split_fields(line, delimiter, fields);
  std::vector<std::string> names;
  for (std::string_view field : fields) {
    std::string name;
    for (std::size_t i = 0; i < field.size(); ++i) {
      name += field[i];
      if (field[i] == '"' && i + 1 < field.size() && field[i + 1] == '"') ++i;
    }
    // "mx [uT]" split by whitespace: the unit token belongs to the name before it.
    if (delimiter == Delimiter::Whitespace && !names.empty() &&
        (name.starts_with('[') || name.starts_with('('))) {
      names.back() += " " + name;
      continue;
    }
    names.push_back(std::move(name));
  }
  return names;
}

// TooWide when the line has more than kMaxColumns fields, at the first field
// past the limit; nullopt otherwise.
std::optional<ParseError> refuse_wide_line(std::string_view line, std::size_t number) {
  std::vector<std::string_view> fields;
  split_fields(line, detect_delimiter(line), fields);
  if (fields.size() <= kMaxColumns) return std::nullopt;
  ParseError error = make_error(ParseError::Kind::TooWide,
                                "line " + std::to_string(number) + " has " + std::to_string(fields.size()) +
                                    " fields, more than the " + std::to_string(kMaxColumns) +
                                    " swinglab reads; export only the magnetometer columns (t, mx, my, ...)");
  error.line = number;
  error.column = kMaxColumns + 1;
  return error;
}

// "# unit: uT" / "# device = HMR3000" before the header become metadata.
// Returns the key read, if any.
std::optional<std::string> read_comment_metadata(std::string_view line,
                                                 std::map<std::string, std::string>& metadata) {
  std::string_view text = trim(line);
  text.remove_prefix(text.starts_with("//") ? 2 : 1);
  const std::size_t split = text.find_first_of(":=");
  if (split == std::string_view::npos) return std::nullopt;
  std::string key = normalize_name(text.substr(0, split)).base;
  const std::string_view value = trim(text.substr(split + 1));
  if (key.empty() || value.empty() || key.size() > kMaxMetadataKey) return std::nullopt;
  metadata[key] = std::string(value);
  return key;
}

struct SampleRate {
  double hz = 0.0;
  std::string key;
};

std::optional<SampleRate> sample_rate(const std::map<std::string, std::string>& metadata) {
  for (std::string_view key : {"fs", "sample_rate", "sampling_rate", "sample_rate_hz",
                               "sampling_frequency", "rate_hz"}) {
    const auto found = metadata.find(std::string(key));
    if (found == metadata.end()) continue;
    double rate = 0.0;
    if (parse_number(found->second, rate) == NumberStatus::Ok && rate > 0.0) {
      return SampleRate{rate, std::string(key)};
    }
  }
  return std::nullopt;
}

// t = index / rate for a log without a time column. A rate so small that the
// last index divided by it overflows (Fs = 1e-320) is refused at its line.
std::expected<void, ParseError> time_from_rate(ParsedLog& log, std::size_t rows,
                                               const std::map<std::string, std::size_t>& lines) {
  const std::optional<SampleRate> rate = sample_rate(log.metadata);
  if (!rate) return {};
  const double last = static_cast<double>(rows - 1) / rate->hz;
  if (!std::isfinite(last)) {
    const auto line = lines.find(rate->key);
    const std::size_t number = line == lines.end() ? 0 : line->second;
    return std::unexpected(make_error(
        ParseError::Kind::NonFinite,
        "line " + std::to_string(number) + ", metadata \"" + rate->key + "\": sample rate " +
            format_double(rate->hz) + " Hz makes the time of sample " + std::to_string(rows - 1) +
            " infinite",
        number, 0, rate->key));
  }
  std::vector<double>& t = log.samples[Channel::t];
  t.resize(rows);
  for (std::size_t i = 0; i < rows; ++i) t[i] = static_cast<double>(i) / rate->hz;
  add_warning(log.warnings, "time_from_sample_rate",
              "no time column: t = sample index / " + format_double(rate->hz) + " Hz from the preamble");
  return {};
}

}  // namespace

std::expected<ParsedLog, ParseError> parse_delimited(std::string_view bytes,
                                                     const ParseOptions& options) {
  ParsedLog log;
  log.format = LogFormat::Delimited;
  LineCursor cursor(bytes);
  std::string_view line;

  // Locate the header: the first non-comment line naming mx and my.
  std::size_t first_candidate_line = 0;
  std::string_view first_candidate;
  std::vector<std::pair<std::size_t, std::string_view>> preamble;
  std::map<std::string, std::size_t> metadata_lines;  // where each metadata key was read
  std::optional<std::size_t> header_line;
  std::string_view header;
  while (cursor.next(line)) {
    if (is_blank(line)) {
      ++log.skipped_lines;
      continue;
    }
    if (is_comment(line)) {
      ++log.skipped_lines;
      if (auto key = read_comment_metadata(line, log.metadata)) metadata_lines[*key] = cursor.number();
      continue;
    }
    if (first_candidate_line == 0) {
      first_candidate_line = cursor.number();
      first_candidate = line;
    }
    if (std::optional<ParseError> wide = refuse_wide_line(line, cursor.number())) return std::unexpected(*wide);
    const std::vector<std::string> names = header_names(line, detect_delimiter(line));
    if (names_have_required(names, options)) {
      header_line = cursor.number();
      header = line;
      break;
    }
    preamble.emplace_back(cursor.number(), line);
    if (preamble.size() > kMaxPreambleLines) break;
  }
  if (first_candidate_line == 0) {
    return std::unexpected(make_error(ParseError::Kind::Empty,
                                      "no header line: the file holds only blank or comment "
                                      "lines"));
  }
  if (!header_line) {
    // Report against the first line: it is the header in all but odd files.
    const std::vector<std::string> names =
        header_names(first_candidate, detect_delimiter(first_candidate));
    std::string unused_unit;
    std::vector<ParseWarning> unused_warnings;
    auto bound = bind_columns(names, options, unused_unit, unused_warnings);
    ParseError error = bound ? make_error(ParseError::Kind::MissingColumns,
                                          "no header line naming mx and my")
                             : bound.error();
    error.line = first_candidate_line;
    error.message = "line " + std::to_string(first_candidate_line) + ": " + error.message;
    return std::unexpected(std::move(error));
  }

  for (const auto& [number, text] : preamble) {
    std::vector<std::string_view> fields;
    split_fields(text, detect_delimiter(text), fields);
    if (fields.size() < 2) continue;
    const std::string key = normalize_name(fields[0]).base;
    if (!key.empty()) {
      log.metadata[key] = std::string(trim(fields[1]));
      metadata_lines[key] = number;
    }
    add_warning(log.warnings, "preamble_line",
                "line " + std::to_string(number) + " before the header read as metadata \"" +
                    quote_input(key) + "\"",
                number);
  }

  const Delimiter delimiter = detect_delimiter(header);
  log.source_columns = header_names(header, delimiter);
  // A "header" of numbers only matched because the mapping names positions:
  // the file has no header, its columns are called 1..N and that line is data.
  std::optional<std::string_view> first_row;
  if (all_numbers(log.source_columns, delimiter != Delimiter::Comma)) {
    first_row = header;
    for (std::size_t i = 0; i < log.source_columns.size(); ++i) log.source_columns[i] = std::to_string(i + 1);
    add_warning(log.warnings, "no_header",
                "line " + std::to_string(*header_line) +
                    " holds numbers: the file has no header, its columns are named by position 1.." +
                    std::to_string(log.source_columns.size()),
                *header_line);
  }
  auto bound = bind_columns(log.source_columns, options, log.unit, log.warnings);
  if (!bound) {
    ParseError error = std::move(bound.error());
    error.line = *header_line;
    error.message = "line " + std::to_string(*header_line) + ": " + error.message;
    return std::unexpected(std::move(error));
  }
  const std::vector<ColumnBinding>& bindings = *bound;
  if (log.unit.empty()) {
    for (std::string_view key : {"unit", "units", "field_unit", "mag_unit"}) {
      const auto found = log.metadata.find(std::string(key));
      if (found != log.metadata.end()) {
        log.unit = found->second;
        break;
      }
    }
  }

  // One vector per used column, reserved from the count of non-blank lines:
  // no regrowth, and a flood of blank lines reserves nothing.
  const std::size_t estimated_rows = count_content_lines(cursor.rest()) + (first_row ? 1U : 0U);
  std::vector<std::vector<double>*> targets(bindings.size(), nullptr);
  std::optional<std::size_t> time_column;
  // Columns bound to no channel are read too and kept when every cell is a
  // number; the first cell that is not drops the column (names, labels).
  // At most kMaxExtraColumns of them: a header of a million names must not
  // cost a vector each.
  std::vector<std::vector<double>> extras;
  std::vector<bool> extra_alive;
  std::vector<std::size_t> extra_column;
  std::size_t extra_count = 0;
  for (std::size_t i = 0; i < bindings.size(); ++i) {
    if (!bindings[i].channel) {
      if (extra_count < kMaxExtraColumns) {
        extras.emplace_back();
        extra_alive.push_back(true);
        extra_column.push_back(i);
      }
      ++extra_count;
      continue;
    }
    targets[i] = &log.samples[*bindings[i].channel];
    targets[i]->reserve(estimated_rows);
    if (*bindings[i].channel == Channel::t) time_column = i;
  }
  // A time column of calendar timestamps ("2024-05-01 12:00:00.25"): read as
  // seconds since the epoch, then made relative to the first sample.
  bool calendar_time = false;
  std::string first_time_text;

  // A comma decimal point is only possible when the comma is not the separator.
  const bool comma_decimals_possible = delimiter != Delimiter::Comma;
  std::vector<std::string_view> fields;
  fields.reserve(bindings.size());
  std::string_view previous_time_text;
  std::size_t previous_time_line = 0;
  double previous_time = 0.0;
  std::size_t rows = 0;
  while (first_row || cursor.next(line)) {
    std::size_t number = cursor.number();
    if (first_row) {
      line = *first_row;
      number = *header_line;
      first_row.reset();
    }
    if (is_blank(line) || is_comment(line)) {
      ++log.skipped_lines;
      continue;
    }
    split_fields(line, delimiter, fields);
    if (fields.size() != bindings.size()) {
      return std::unexpected(make_error(
          ParseError::Kind::RaggedRow,
          "line " + std::to_string(number) + ": " + std::to_string(fields.size()) +
              " fields where the header has " + std::to_string(bindings.size()),
          number, std::min(fields.size(), bindings.size()) + 1));
    }
    for (std::size_t i = 0; i < bindings.size(); ++i) {
      if (targets[i] == nullptr) continue;  // extra columns are read below
      double value = 0.0;
      const bool is_time = time_column && i == *time_column;
      NumberStatus status = NumberStatus::NotANumber;
      if (is_time && rows == 0) {
        if (std::optional<double> stamp = parse_datetime(fields[i])) {
          calendar_time = true;
          first_time_text = std::string(trim(fields[i]));
        }
      }
      if (is_time && calendar_time) {
        const std::optional<double> stamp = parse_datetime(fields[i]);
        if (!stamp) {
          return std::unexpected(make_error(
              ParseError::Kind::NotANumber,
              "line " + std::to_string(number) + ", column \"" + quote_input(log.source_columns[i]) +
                  "\": \"" + quote_input(trim(fields[i])) +
                  "\" is not a timestamp like the first one (YYYY-MM-DD HH:MM:SS[.fff][Z|+hh:mm])",
              number, i + 1, log.source_columns[i]));
        }
        value = *stamp;
        status = NumberStatus::Ok;
      } else {
        status = parse_number(fields[i], value);
        if (status == NumberStatus::NotANumber && comma_decimals_possible) {
          status = parse_number(fields[i], value, ',');
        }
      }
      if (status != NumberStatus::Ok) {
        ParseError error = number_error(status, fields[i], number, i + 1, log.source_columns[i]);
        if (is_time && status == NumberStatus::NotANumber) {
          error.message += " (a time column holds numbers or timestamps like 2024-05-01 12:00:00.250)";
        }
        return std::unexpected(std::move(error));
      }
      if (!(is_time && calendar_time)) value *= bindings[i].scale;
      if (!std::isfinite(value)) {
        return std::unexpected(
            conversion_error(fields[i], bindings[i].scale, number, i + 1, log.source_columns[i]));
      }
      if (time_column && i == *time_column) {
        if (rows > 0 && value < previous_time) {
          return std::unexpected(make_error(
              ParseError::Kind::TimeBackwards,
              "line " + std::to_string(number) + ", column \"" + quote_input(log.source_columns[i]) +
                  "\": time goes backwards from \"" + quote_input(previous_time_text) +
                  "\" (line " + std::to_string(previous_time_line) + ") to \"" +
                  quote_input(trim(fields[i])) + "\"",
              number, i + 1, log.source_columns[i]));
        }
        previous_time = value;
        previous_time_text = trim(fields[i]);
        previous_time_line = number;
      }
      targets[i]->push_back(value);
    }
    for (std::size_t k = 0; k < extras.size(); ++k) {
      if (!extra_alive[k]) continue;
      const std::string_view cell = fields[extra_column[k]];
      double value = 0.0;
      NumberStatus status = parse_number(cell, value);
      if (status == NumberStatus::NotANumber && comma_decimals_possible) status = parse_number(cell, value, ',');
      if (status == NumberStatus::Ok) {
        extras[k].push_back(value);
      } else {
        extra_alive[k] = false;
        std::vector<double>().swap(extras[k]);
      }
    }
    ++rows;
  }
  if (rows == 0) {
    return std::unexpected(make_error(
        ParseError::Kind::Empty,
        "header on line " + std::to_string(*header_line) + " but no data rows", *header_line));
  }

  if (!time_column) {
    if (auto timed = time_from_rate(log, rows, metadata_lines); !timed) {
      return std::unexpected(std::move(timed.error()));
    }
  } else if (calendar_time) {
    std::vector<double>& t = log.samples[Channel::t];
    const double start = t.front();
    for (double& value : t) value -= start;
    log.metadata["start_time"] = first_time_text;
    log.time_unit = TimeUnit::Seconds;
    add_warning(log.warnings, "time_from_timestamps",
                "column \"" + quote_input(log.source_columns[*time_column]) +
                    "\" holds calendar timestamps: t is seconds since the first one (" +
                    quote_input(first_time_text) + ", kept as metadata \"start_time\"; no zone means UTC)");
  } else {
    guess_clock(log, bindings, log.source_columns);
  }
  finish_swing_table(log, bindings, log.source_columns);
  for (std::size_t k = 0; k < extras.size(); ++k) {
    if (extra_alive[k] && extras[k].size() == rows) {
      log.extra_columns.push_back(NamedColumn{log.source_columns[extra_column[k]], std::move(extras[k])});
    }
  }
  if (extra_count > kMaxExtraColumns) {
    add_warning(log.warnings, "extra_columns_capped",
                std::to_string(extra_count) + " columns feed no channel; only the first " +
                    std::to_string(kMaxExtraColumns) + " are kept as extra columns (a mapping can still name any)");
  }
  if (auto counted = check_sample_count(log.samples, options); !counted) {
    return std::unexpected(std::move(counted.error()));
  }
  return log;
}

}  // namespace swinglab::ingest::detail
