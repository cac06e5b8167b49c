// Delimited text logs: a header row (comma, semicolon, tab or whitespace
// separated, detected from the header), optionally preceded by comment lines
// and "key,value" preamble lines such as the QMC5883L logger's "Fs,50.00".
#include "ingest/detail.hpp"
#include "ingest/reader.hpp"

#include <algorithm>
#include <atomic>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <exception>
#include <system_error>
#include <thread>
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

// The next line without its "\n" or "\r\n", nullopt at the end; valid until
// the reader's next reading call.
std::expected<std::optional<std::string_view>, ParseError> next_text_line(ChunkReader& reader) {
  std::expected<std::optional<std::string_view>, ParseError> line = reader.next_line();
  if (line && *line && (*line)->ends_with('\r')) (*line)->remove_suffix(1);
  return line;
}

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

std::size_t count_content_lines(std::string_view text);

// The rows to reserve the channels for. In memory: the count of non-blank
// lines, an upper bound (no regrowth; a flood of blank lines reserves
// nothing). Streamed from a source that knows its size: the rows of the
// window scaled to the bytes still to come, plus kRowEstimateSlack, so that
// a uniform log never regrows; otherwise nothing (the channels grow).
std::size_t rows_to_reserve(const ChunkReader& reader, std::size_t max_bytes) {
  // A sixteenth more than the window's line density predicts: rows a little
  // longer than the first ones are still read without a regrowth.
  constexpr double kRowEstimateSlack = 1.0 / 16.0;
  const std::string_view window = reader.available();
  if (reader.whole()) return count_content_lines(window);
  const std::optional<std::size_t> remaining = reader.remaining();
  if (!remaining || window.empty()) return 0;
  const std::size_t bytes = std::min(*remaining, max_bytes);
  const double per_byte = static_cast<double>(count_content_lines(window)) / static_cast<double>(window.size());
  return static_cast<std::size_t>(per_byte * static_cast<double>(bytes) * (1.0 + kRowEstimateSlack)) + 1;
}

// The bytes of a blank line: what trim() removes from its end.
constexpr std::string_view kBlankBytes = " \t\r";

// Lines holding anything but blanks: an upper bound on the data rows. A line
// at a time (memchr), and a data row is known by its first byte.
std::size_t count_content_lines(std::string_view text) {
  std::size_t count = 0;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t stop = std::min(text.find('\n', pos), text.size());
    const std::string_view line = text.substr(pos, stop - pos);
    count += line.find_first_not_of(kBlankBytes) != std::string_view::npos ? 1U : 0U;
    pos = stop + 1;
  }
  return count;
}

bool is_comment(std::string_view line) {
  const std::string_view text = trim(line);
  return text.starts_with('#') || text.starts_with("//");
}

// is_blank(line) || is_comment(line) in one look, for every data row: a row
// is known by its first byte.
bool is_skipped(std::string_view line) {
  std::size_t first = 0;
  while (first < line.size() && is_blank_char(line[first])) ++first;
  const std::string_view text = line.substr(first);
  if (text.starts_with('#') || text.starts_with("//")) return true;
  return text.find_first_not_of(kBlankBytes) == std::string_view::npos;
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
      while (pos < line.size() && is_blank_char(line[pos])) ++pos;
      if (pos >= line.size()) return;
      if (line[pos] == '"') {
        const std::size_t close = line.find('"', pos + 1);
        const std::size_t stop = close == std::string_view::npos ? line.size() : close;
        out.push_back(line.substr(pos + 1, stop - pos - 1));
        pos = stop + 1;
        continue;
      }
      std::size_t end = pos;
      while (end < line.size() && !is_blank_char(line[end])) ++end;
      out.push_back(line.substr(pos, end - pos));
      pos = end;
    }
  }
  const char separator = delimiter_char(delimiter);
  std::size_t pos = 0;
  while (true) {
    std::size_t start = pos;
    while (start < line.size() && is_blank_char(line[start]) && line[start] != separator) ++start;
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


// A line before the header that is not a comment, read as "key,value".
struct PreambleLine {
  std::size_t number = 0;
  std::string key;
  std::string value;
};

// The preamble entry of a line of two or more fields.
std::optional<PreambleLine> preamble_entry(std::string_view line, std::size_t number) {
  std::vector<std::string_view> fields;
  split_fields(line, detect_delimiter(line), fields);
  if (fields.size() < 2) return std::nullopt;
  return PreambleLine{number, normalize_name(fields[0]).base, std::string(trim(fields[1]))};
}

// The header line and what the lines before it held.
struct Header {
  std::size_t line = 0;
  std::string text;
  std::vector<std::string> names;
  std::vector<PreambleLine> preamble;
  std::map<std::string, std::size_t> metadata_lines;  // where each metadata key was read
};

// No header found: reported against the first non-comment line, which is the
// header in all but odd files; Empty when there is none.
ParseError missing_header(std::size_t first_line, const std::vector<std::string>& first_names,
                          const ParseOptions& options) {
  if (first_line == 0) {
    return make_error(ParseError::Kind::Empty, "no header line: the file holds only blank or comment lines");
  }
  std::string unused_unit;
  std::vector<ParseWarning> unused_warnings;
  auto bound = bind_columns(first_names, options, unused_unit, unused_warnings);
  ParseError error =
      bound ? make_error(ParseError::Kind::MissingColumns, "no header line naming mx and my") : bound.error();
  error.line = first_line;
  error.message = "line " + std::to_string(first_line) + ": " + error.message;
  return error;
}

// Reads up to the header, the first non-comment line naming mx and my;
// comment metadata goes into the log, preamble lines are kept for later.
std::expected<Header, ParseError> find_header(ChunkReader& reader, const ParseOptions& options, ParsedLog& log) {
  Header header;
  std::size_t first_line = 0;
  std::vector<std::string> first_names;
  std::size_t preamble_lines = 0;
  for (;;) {
    std::expected<std::optional<std::string_view>, ParseError> next = next_text_line(reader);
    if (!next) return std::unexpected(std::move(next.error()));
    if (!*next) break;
    const std::string_view line = **next;
    const std::size_t number = reader.line_number();
    if (is_blank(line)) {
      ++log.skipped_lines;
      continue;
    }
    if (is_comment(line)) {
      ++log.skipped_lines;
      if (auto key = read_comment_metadata(line, log.metadata)) header.metadata_lines[*key] = number;
      continue;
    }
    if (std::optional<ParseError> wide = refuse_wide_line(line, number)) return std::unexpected(*wide);
    std::vector<std::string> names = header_names(line, detect_delimiter(line));
    if (names_have_required(names, options)) {
      header.line = number;
      header.text = line;
      header.names = std::move(names);
      return header;
    }
    if (first_line == 0) {
      first_line = number;
      first_names = std::move(names);
    }
    if (std::optional<PreambleLine> entry = preamble_entry(line, number)) header.preamble.push_back(std::move(*entry));
    if (++preamble_lines > kMaxPreambleLines) break;
  }
  return std::unexpected(missing_header(first_line, first_names, options));
}

// The preamble's "key,value" lines become metadata, each with a warning.
void apply_preamble(Header& header, ParsedLog& log) {
  for (const PreambleLine& entry : header.preamble) {
    if (!entry.key.empty()) {
      log.metadata[entry.key] = entry.value;
      header.metadata_lines[entry.key] = entry.number;
    }
    add_warning(log.warnings, "preamble_line",
                "line " + std::to_string(entry.number) + " before the header read as metadata \"" +
                    quote_input(entry.key) + "\"",
                entry.number);
  }
}

// Names the columns and binds them; the unit comes from the metadata when
// the names give none. A "header" of numbers only matched because the
// mapping names positions: the file has no header, its columns are called
// 1..N and that line is data (`headerless`).
std::expected<std::vector<ColumnBinding>, ParseError> bind_header(Header& header, Delimiter delimiter,
                                                                  const ParseOptions& options, ParsedLog& log,
                                                                  bool& headerless) {
  log.source_columns = std::move(header.names);
  headerless = all_numbers(log.source_columns, delimiter != Delimiter::Comma);
  if (headerless) {
    for (std::size_t i = 0; i < log.source_columns.size(); ++i) log.source_columns[i] = std::to_string(i + 1);
    add_warning(log.warnings, "no_header",
                "line " + std::to_string(header.line) +
                    " holds numbers: the file has no header, its columns are named by position 1.." +
                    std::to_string(log.source_columns.size()),
                header.line);
  }
  auto bound = bind_columns(log.source_columns, options, log.unit, log.warnings);
  if (!bound) {
    ParseError error = std::move(bound.error());
    error.line = header.line;
    error.message = "line " + std::to_string(header.line) + ": " + error.message;
    return std::unexpected(std::move(error));
  }
  if (log.unit.empty()) {
    for (std::string_view key : {"unit", "units", "field_unit", "mag_unit"}) {
      const auto found = log.metadata.find(std::string(key));
      if (found != log.metadata.end()) {
        log.unit = found->second;
        break;
      }
    }
  }
  return bound;
}

// The data rows into the log's channels and the extra columns.
class RowReader {
 public:
  // `lines_stay`: the lines read stay in memory (the whole input at once).
  RowReader(ParsedLog& log, const std::vector<ColumnBinding>& bindings, Delimiter delimiter,
            std::size_t estimated_rows, bool lines_stay);
  // One line after the header: blank and comment lines are skipped.
  std::expected<void, ParseError> read_line(std::string_view line, std::size_t number);
  std::size_t rows() const { return rows_; }
  // Appends the rows that `later` (over a log of its own) read from the
  // lines after these, its first line being line_base + 1: true when they
  // are what read_line would have read here, false (nothing changed) when
  // the time goes backwards across the join or the calendar test of the
  // first time cell decided otherwise. Its columns are emptied.
  bool append(RowReader& later, std::size_t line_base);
  // Time from the sample rate or the calendar, or its clock guessed; the
  // swing table's headings, the extra columns that stayed numbers.
  std::expected<void, ParseError> finish(const std::map<std::string, std::size_t>& metadata_lines);

 private:
  // The cell's value; false when it is refused, cell_error then says why.
  // Defined here, to be inlined: this is the loop's body.
  bool read_number(std::size_t column, std::string_view field, double& value) const {
    NumberStatus status = parse_number(field, value);
    if (status == NumberStatus::NotANumber && comma_decimals_) status = parse_number(field, value, ',');
    value *= bindings_[column].scale;
    return status == NumberStatus::Ok && std::isfinite(value);
  }
  bool read_time(std::string_view field, std::size_t number, double& value);
  // The fast path of read_line (see there); false leaves no trace.
  bool read_plain_row(std::string_view line, std::size_t number);
  bool read_plain_cell(std::size_t column, const char*& cell, const char* end);
  void keep_plain_row(std::string_view time_cell, std::size_t number);
  ParseError cell_error(std::size_t column, std::string_view field, std::size_t number) const;
  ParseError time_error(std::string_view field, std::size_t number) const;
  void read_extras();
  void finish_calendar_time();
  void keep_extras();

  ParsedLog& log_;
  const std::vector<ColumnBinding>& bindings_;
  Delimiter delimiter_;
  // A comma decimal point is only possible when the comma is not the separator.
  bool comma_decimals_;
  std::vector<std::vector<double>*> targets_;
  std::optional<std::size_t> time_column_;
  // Columns bound to no channel are read too and kept when every cell is a
  // number; the first cell that is not drops the column (names, labels).
  // At most kMaxExtraColumns of them: a header of a million names must not
  // cost a vector each.
  std::vector<std::vector<double>> extras_;
  std::vector<bool> extra_alive_;
  std::vector<std::size_t> extra_column_;
  std::size_t extra_count_ = 0;
  // A time column of calendar timestamps ("2024-05-01 12:00:00.25"): read as
  // seconds since the epoch, then made relative to the first sample.
  bool calendar_time_ = false;
  std::string first_time_text_;
  // The previous time cell: a view while the lines stay, else a copy (the
  // reader reuses its window).
  bool lines_stay_;
  std::string_view previous_time_cell_;
  std::string previous_time_copy_;
  std::size_t previous_time_line_ = 0;
  double previous_time_ = 0.0;
  std::vector<std::string_view> fields_;
  std::size_t rows_ = 0;
  // read_plain_row: the separator ('\0' for blanks, which it leaves to
  // split_fields), each column's index in extras_ (kNoExtra if none), and the
  // row's values until every cell was read.
  static constexpr std::size_t kNoExtra = static_cast<std::size_t>(-1);
  char separator_;
  std::vector<std::size_t> extra_of_column_;
  std::vector<double> row_;
};

RowReader::RowReader(ParsedLog& log, const std::vector<ColumnBinding>& bindings, Delimiter delimiter,
                     std::size_t estimated_rows, bool lines_stay)
    : log_(log),
      bindings_(bindings),
      delimiter_(delimiter),
      comma_decimals_(delimiter != Delimiter::Comma),
      targets_(bindings.size(), nullptr),
      lines_stay_(lines_stay),
      separator_(delimiter == Delimiter::Whitespace ? '\0' : delimiter_char(delimiter)),
      extra_of_column_(bindings.size(), kNoExtra),
      row_(bindings.size(), 0.0) {
  for (std::size_t i = 0; i < bindings.size(); ++i) {
    if (!bindings[i].channel) {
      if (extra_count_ < kMaxExtraColumns) {
        extra_of_column_[i] = extras_.size();
        extras_.emplace_back();
        extra_alive_.push_back(true);
        extra_column_.push_back(i);
      }
      ++extra_count_;
      continue;
    }
    targets_[i] = &log.samples[*bindings[i].channel];
    targets_[i]->reserve(estimated_rows);
    if (*bindings[i].channel == Channel::t) time_column_ = i;
  }
  fields_.reserve(bindings.size());
}

std::expected<void, ParseError> RowReader::read_line(std::string_view line, std::size_t number) {
  if (read_plain_row(line, number)) return {};
  if (is_skipped(line)) {
    ++log_.skipped_lines;
    return {};
  }
  split_fields(line, delimiter_, fields_);
  if (fields_.size() != bindings_.size()) {
    return std::unexpected(make_error(
        ParseError::Kind::RaggedRow,
        "line " + std::to_string(number) + ": " + std::to_string(fields_.size()) + " fields where the header has " +
            std::to_string(bindings_.size()),
        number, std::min(fields_.size(), bindings_.size()) + 1));
  }
  for (std::size_t i = 0; i < bindings_.size(); ++i) {
    if (targets_[i] == nullptr) continue;  // extra columns are read below
    double value = 0.0;
    const bool read = time_column_ == i ? read_time(fields_[i], number, value) : read_number(i, fields_[i], value);
    if (!read) return std::unexpected(time_column_ == i ? time_error(fields_[i], number)
                                                        : cell_error(i, fields_[i], number));
    targets_[i]->push_back(value);
  }
  read_extras();
  ++rows_;
  return {};
}

// A row of plain cells read straight from the line: every cell a number
// (or, in a column neither bound nor kept, any text not starting with a
// blank or quote) that fast_float
// reads up to the separator, with no blank, quote or '+' around it, and the
// time after the previous one. That is what split_fields, read_number and
// read_time would make of it; anything else (a first row, calendar time, a
// comma decimal point, a blank or comment line, a fault) is false, with
// nothing kept, and read_line reads the line field by field.
bool RowReader::read_plain_row(std::string_view line, std::size_t number) {
  if (separator_ == '\0' || rows_ == 0 || calendar_time_) return false;
  if (line.starts_with('#') || line.starts_with('/') || line.starts_with('\r')) return false;  // is_skipped's
  const char* cell = line.data();
  const char* const end = cell + line.size();
  const char* time_cell = nullptr;
  const char* time_end = nullptr;
  for (std::size_t i = 0; i < bindings_.size(); ++i) {
    if (i > 0) {
      if (cell == end || *cell != separator_) return false;
      ++cell;
    }
    const char* const start = cell;
    if (!read_plain_cell(i, cell, end)) return false;
    if (time_column_ == i) {
      time_cell = start;
      time_end = cell;
    }
  }
  if (cell != end) return false;
  if (time_column_ && row_[*time_column_] < previous_time_) return false;
  keep_plain_row(time_cell == nullptr ? std::string_view() : std::string_view(time_cell, time_end), number);
  return true;
}

// One cell of read_plain_row into row_[column]; `cell` moves to its end.
bool RowReader::read_plain_cell(std::size_t column, const char*& cell, const char* end) {
  if (cell == end || is_blank_char(*cell) || *cell == '"' || *cell == '+') return false;
  const std::size_t extra = extra_of_column_[column];
  if (targets_[column] == nullptr && (extra == kNoExtra || !extra_alive_[extra])) {
    const void* stop = std::memchr(cell, separator_, static_cast<std::size_t>(end - cell));
    cell = stop == nullptr ? end : static_cast<const char*>(stop);
    return true;
  }
  double& value = row_[column];
  const fast_float::from_chars_result read = fast_float::from_chars(cell, end, value);
  if (read.ec != std::errc() || !std::isfinite(value)) return false;
  if (targets_[column] != nullptr) {
    value *= bindings_[column].scale;
    if (!std::isfinite(value)) return false;
  }
  cell = read.ptr;
  return true;
}

// The values of a row read_plain_row accepted, and its time as the previous one.
void RowReader::keep_plain_row(std::string_view time_cell, std::size_t number) {
  for (std::size_t i = 0; i < bindings_.size(); ++i) {
    if (targets_[i] != nullptr) {
      targets_[i]->push_back(row_[i]);
    } else if (const std::size_t extra = extra_of_column_[i]; extra != kNoExtra && extra_alive_[extra]) {
      extras_[extra].push_back(row_[i]);
    }
  }
  if (time_column_) {
    previous_time_ = row_[*time_column_];
    if (lines_stay_) {
      previous_time_cell_ = time_cell;
    } else {
      previous_time_copy_.assign(time_cell);
      previous_time_cell_ = previous_time_copy_;
    }
    previous_time_line_ = number;
  }
  ++rows_;
}

bool RowReader::read_time(std::string_view field, std::size_t number, double& value) {
  if (rows_ == 0 && parse_datetime(field)) {
    calendar_time_ = true;
    first_time_text_ = trim(field);
  }
  if (calendar_time_) {
    const std::optional<double> stamp = parse_datetime(field);
    if (!stamp || !std::isfinite(*stamp)) return false;
    value = *stamp;
  } else if (!read_number(*time_column_, field, value)) {
    return false;
  }
  if (rows_ > 0 && value < previous_time_) return false;
  previous_time_ = value;
  if (lines_stay_) {
    previous_time_cell_ = field;
  } else {
    previous_time_copy_.assign(field);
    previous_time_cell_ = previous_time_copy_;
  }
  previous_time_line_ = number;
  return true;
}

// Why read_number refused a cell.
ParseError RowReader::cell_error(std::size_t column, std::string_view field, std::size_t number) const {
  double value = 0.0;
  NumberStatus status = parse_number(field, value);
  if (status == NumberStatus::NotANumber && comma_decimals_) status = parse_number(field, value, ',');
  const std::string& name = log_.source_columns[column];
  if (status != NumberStatus::Ok) return number_error(status, field, number, column + 1, name);
  return conversion_error(field, bindings_[column].scale, number, column + 1, name);
}

// Why read_time refused a cell (its state is that of before the cell).
ParseError RowReader::time_error(std::string_view field, std::size_t number) const {
  const std::size_t column = *time_column_;
  const std::string& name = log_.source_columns[column];
  double value = 0.0;
  if (calendar_time_) {
    const std::optional<double> stamp = parse_datetime(field);
    if (!stamp) {
      return make_error(ParseError::Kind::NotANumber,
                        "line " + std::to_string(number) + ", column \"" + quote_input(name) + "\": \"" +
                            quote_input(trim(field)) +
                            "\" is not a timestamp like the first one (YYYY-MM-DD HH:MM:SS[.fff][Z|+hh:mm])",
                        number, column + 1, name);
    }
    if (!std::isfinite(*stamp)) return conversion_error(field, bindings_[column].scale, number, column + 1, name);
    value = *stamp;
  } else if (!read_number(column, field, value)) {
    ParseError error = cell_error(column, field, number);
    if (error.kind == ParseError::Kind::NotANumber) {
      error.message += " (a time column holds numbers or timestamps like 2024-05-01 12:00:00.250)";
    }
    return error;
  }
  return make_error(ParseError::Kind::TimeBackwards,
                    "line " + std::to_string(number) + ", column \"" + quote_input(name) +
                        "\": time goes backwards from \"" + quote_input(trim(previous_time_cell_)) + "\" (line " +
                        std::to_string(previous_time_line_) + ") to \"" + quote_input(trim(field)) + "\"",
                    number, column + 1, name);
}

void RowReader::read_extras() {
  for (std::size_t k = 0; k < extras_.size(); ++k) {
    if (!extra_alive_[k]) continue;
    const std::string_view cell = fields_[extra_column_[k]];
    double value = 0.0;
    NumberStatus status = parse_number(cell, value);
    if (status == NumberStatus::NotANumber && comma_decimals_) status = parse_number(cell, value, ',');
    if (status == NumberStatus::Ok) {
      extras_[k].push_back(value);
    } else {
      extra_alive_[k] = false;
      std::vector<double>().swap(extras_[k]);
    }
  }
}

void RowReader::finish_calendar_time() {
  std::vector<double>& t = log_.samples[Channel::t];
  const double start = t.front();
  for (double& value : t) value -= start;
  log_.metadata["start_time"] = first_time_text_;
  log_.time_unit = TimeUnit::Seconds;
  add_warning(log_.warnings, "time_from_timestamps",
              "column \"" + quote_input(log_.source_columns[*time_column_]) +
                  "\" holds calendar timestamps: t is seconds since the first one (" +
                  quote_input(first_time_text_) + ", kept as metadata \"start_time\"; no zone means UTC)");
}

void RowReader::keep_extras() {
  for (std::size_t k = 0; k < extras_.size(); ++k) {
    if (extra_alive_[k] && extras_[k].size() == rows_) {
      log_.extra_columns.push_back(NamedColumn{log_.source_columns[extra_column_[k]], std::move(extras_[k])});
    }
  }
  if (extra_count_ > kMaxExtraColumns) {
    add_warning(log_.warnings, "extra_columns_capped",
                std::to_string(extra_count_) + " columns feed no channel; only the first " +
                    std::to_string(kMaxExtraColumns) +
                    " are kept as extra columns (a mapping can still name any)");
  }
}

bool RowReader::append(RowReader& later, std::size_t line_base) {
  if (later.rows_ > 0 && rows_ > 0 && time_column_) {
    if (later.calendar_time_ != calendar_time_) return false;
    if (later.targets_[*time_column_]->front() < previous_time_) return false;
  }
  for (std::size_t i = 0; i < targets_.size(); ++i) {
    if (targets_[i] == nullptr) continue;
    std::vector<double>& from = *later.targets_[i];
    targets_[i]->insert(targets_[i]->end(), from.begin(), from.end());
    std::vector<double>().swap(from);
  }
  for (std::size_t k = 0; k < extras_.size(); ++k) {
    extra_alive_[k] = extra_alive_[k] && later.extra_alive_[k];
    if (extra_alive_[k]) {
      extras_[k].insert(extras_[k].end(), later.extras_[k].begin(), later.extras_[k].end());
    } else {
      std::vector<double>().swap(extras_[k]);
    }
  }
  log_.skipped_lines += later.log_.skipped_lines;
  if (later.rows_ > 0) {
    if (rows_ == 0) {
      calendar_time_ = later.calendar_time_;
      first_time_text_ = later.first_time_text_;
    }
    previous_time_ = later.previous_time_;
    previous_time_cell_ = later.previous_time_cell_;  // both views into the text in memory
    previous_time_line_ = line_base + later.previous_time_line_;
  }
  rows_ += later.rows_;
  return true;
}

std::expected<void, ParseError> RowReader::finish(const std::map<std::string, std::size_t>& metadata_lines) {
  if (!time_column_) {
    if (auto timed = time_from_rate(log_, rows_, metadata_lines); !timed) return timed;
  } else if (calendar_time_) {
    finish_calendar_time();
  } else {
    guess_clock(log_, bindings_, log_.source_columns);
  }
  finish_swing_table(log_, bindings_, log_.source_columns);
  keep_extras();
  return {};
}

// Every line after the header, read as it arrives; the reader's first line
// is line line_base + 1 of the text.
std::expected<void, ParseError> read_rows(ChunkReader& reader, RowReader& rows, std::size_t line_base = 0) {
  for (;;) {
    std::expected<std::optional<std::string_view>, ParseError> next = next_text_line(reader);
    if (!next) return std::unexpected(std::move(next.error()));
    if (!*next) return {};
    if (auto read = rows.read_line(**next, line_base + reader.line_number()); !read) return read;
  }
}

// How many runs of lines `bytes` of rows are read in (ParseOptions::threads).
std::size_t run_count(std::size_t bytes, std::size_t requested) {
  if (requested > 0) return std::min(requested, kMaxParseThreads);
  const std::size_t hardware = std::max(1U, std::thread::hardware_concurrency());
  return std::clamp<std::size_t>(bytes / kMinChunkBytes, 1, std::min(hardware, kMaxParseThreads));
}

// `text` cut into `count` runs of whole lines (each but the last ends after a
// '\n'), about equally long; a short text leaves some empty.
std::vector<std::string_view> split_lines(std::string_view text, std::size_t count) {
  std::vector<std::string_view> runs;
  std::size_t begin = 0;
  for (std::size_t k = 1; k <= count; ++k) {
    std::size_t end = text.size();
    if (k < count) {
      const std::size_t newline = text.find('\n', std::max(begin, text.size() / count * k));
      end = newline == std::string_view::npos ? text.size() : newline + 1;
    }
    runs.push_back(text.substr(begin, end - begin));
    begin = end;
  }
  return runs;
}

// A run of lines after the first share, read by whichever thread takes it
// into a log of its own, later appended to the first share's rows.
struct Run {
  std::string_view text;
  ParsedLog log;
  std::optional<RowReader> rows;
  std::size_t lines = 0;
  bool clean = false;  // every line read; otherwise the run is read again, in order
};

// A worker's failure is a value: any fault, even a failed allocation, leaves
// the run unclean, and the reading in order then meets it where it is. A
// stop (the first run was refused) ends it at the next line.
void read_run(Run& run, const std::vector<ColumnBinding>& bindings, Delimiter delimiter,
              const std::vector<std::string>& names, const std::atomic<bool>& stop) noexcept {
  try {
    run.log.source_columns = names;  // for the messages of a refused cell
    run.rows.emplace(run.log, bindings, delimiter, count_content_lines(run.text), true);
    ChunkReader reader(run.text);
    for (;;) {
      std::expected<std::optional<std::string_view>, ParseError> next = next_text_line(reader);
      if (stop.load(std::memory_order_relaxed) || !next) return;
      if (!*next) break;
      if (!run.rows->read_line(**next, reader.line_number())) return;
    }
    run.lines = reader.line_number();
    run.clean = true;
  } catch (...) {
    run.clean = false;
  }
}

// The runs after the first are cut this much finer than one per thread, and
// each thread takes the next one when it is done: a thread slowed by other
// work on its core (a shared machine) leaves the rest of its share to the
// others, the first run's thread included, instead of keeping them waiting.
constexpr std::size_t kRunsPerThread = 4;

// Joins the workers on every way out of a scope (std::jthread would, but
// libc++ 16, which the fuzz build uses, does not have it yet); on a way out by
// an exception it stops them first, at their next line.
class JoinOnExit {
 public:
  JoinOnExit(std::vector<std::thread>& threads, std::atomic<bool>& stop)
      : threads_(threads), stop_(stop), exceptions_(std::uncaught_exceptions()) {}
  JoinOnExit(const JoinOnExit&) = delete;
  JoinOnExit& operator=(const JoinOnExit&) = delete;
  ~JoinOnExit() {
    if (std::uncaught_exceptions() > exceptions_) stop_ = true;
    for (std::thread& thread : threads_) thread.join();
  }

 private:
  std::vector<std::thread>& threads_;
  std::atomic<bool>& stop_;
  int exceptions_;
};

// The runs' rows appended to `rows` in file order, the first of them at line
// line_base + 1; from the first run not read cleanly or that does not follow
// on, the rest of `text` is read line by line instead.
std::expected<void, ParseError> append_in_order(std::vector<Run>& runs, std::string_view text, RowReader& rows,
                                                std::size_t line_base) {
  for (Run& run : runs) {
    if (!run.clean || !rows.append(*run.rows, line_base)) {
      ChunkReader rest(text.substr(static_cast<std::size_t>(run.text.data() - text.data())));
      return read_rows(rest, rows, line_base);
    }
    line_base += run.lines;
  }
  return {};
}

// The rows of a text held in memory, from the reader's position on, on
// run_count threads: the first thread's share by `rows` on this thread, the
// rest in runs (kRunsPerThread to a share) that the threads, this one too,
// take in turn, each into a log of its own; they are appended in file
// order. From the first run that was not read cleanly or does not follow on,
// the rest is read here line by line: a refusal is the one that reading in
// order gives, the first fault in the file, with its line and column.
std::expected<void, ParseError> read_rows_in_runs(ChunkReader& reader, RowReader& rows,
                                                  const std::vector<ColumnBinding>& bindings, Delimiter delimiter,
                                                  const ParsedLog& log, std::size_t threads) {
  const std::string_view text = reader.available();
  std::size_t line_base = reader.line_number();
  reader.consume(text.size());
  const std::size_t thread_count = run_count(text.size(), threads);
  const std::vector<std::string_view> pieces = split_lines(text, thread_count * kRunsPerThread);
  std::size_t first_bytes = 0;
  for (std::size_t k = 0; k < kRunsPerThread; ++k) first_bytes += pieces[k].size();
  std::vector<Run> runs(pieces.size() - kRunsPerThread);
  for (std::size_t k = 0; k < runs.size(); ++k) runs[k].text = pieces[kRunsPerThread + k];
  std::atomic<std::size_t> next{0};
  std::atomic<bool> stop{false};  // the first share was refused: the runs are not needed
  const auto take_runs = [&] {
    for (std::size_t k = next++; k < runs.size() && !stop.load(std::memory_order_relaxed); k = next++) {
      read_run(runs[k], bindings, delimiter, log.source_columns, stop);
    }
  };
  {
    std::vector<std::thread> workers;
    workers.reserve(thread_count - 1);
    const JoinOnExit join(workers, stop);
    for (std::size_t k = 1; k < thread_count; ++k) {
      try {
        workers.emplace_back(take_runs);
      } catch (const std::system_error&) {
        break;  // fewer threads: this one takes more runs
      }
    }
    ChunkReader first(text.substr(0, first_bytes));
    if (auto read = read_rows(first, rows, line_base); !read) {
      stop = true;  // the workers end at their next line and are joined
      return read;
    }
    line_base += first.line_number();
    take_runs();
  }
  return append_in_order(runs, text, rows, line_base);
}

}  // namespace

std::expected<ParsedLog, ParseError> parse_delimited(ChunkReader& reader, const ParseOptions& options) {
  ParsedLog log;
  log.format = LogFormat::Delimited;
  std::expected<Header, ParseError> header = find_header(reader, options, log);
  if (!header) return std::unexpected(std::move(header.error()));
  apply_preamble(*header, log);
  const Delimiter delimiter = detect_delimiter(header->text);
  bool headerless = false;
  auto bound = bind_header(*header, delimiter, options, log, headerless);
  if (!bound) return std::unexpected(std::move(bound.error()));

  const std::size_t estimated_rows = rows_to_reserve(reader, options.max_bytes) + (headerless ? 1U : 0U);
  RowReader rows(log, *bound, delimiter, estimated_rows, reader.whole());
  if (headerless) {
    if (auto read = rows.read_line(header->text, header->line); !read) return std::unexpected(std::move(read.error()));
  }
  std::expected<void, ParseError> read =
      reader.whole() ? read_rows_in_runs(reader, rows, *bound, delimiter, log, options.threads) : read_rows(reader, rows);
  if (!read) return std::unexpected(std::move(read.error()));
  if (rows.rows() == 0) {
    return std::unexpected(make_error(ParseError::Kind::Empty,
                                      "header on line " + std::to_string(header->line) + " but no data rows",
                                      header->line));
  }
  if (auto finished = rows.finish(header->metadata_lines); !finished) {
    return std::unexpected(std::move(finished.error()));
  }
  if (auto counted = check_sample_count(log.samples, options); !counted) {
    return std::unexpected(std::move(counted.error()));
  }
  return log;
}

}  // namespace swinglab::ingest::detail
