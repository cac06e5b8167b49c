// Entry points: size and encoding checks, format detection, and the
// canonical CSV writer that parse_log reads back exactly.
#include "ingest/parse.hpp"

#include "ingest/detail.hpp"
#include "ingest/reader.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <optional>
#include <utility>

namespace swinglab::ingest {
namespace {

bool starts_like_nmea(std::string_view line) {
  line = detail::trim(line);
  if (line.starts_with('$')) return true;
  // A logger timestamp before the sentence: "12.50 $HCXDR,..." or "12.50,$HCXDR,...".
  const std::size_t dollar = line.find('$');
  if (dollar == std::string_view::npos || dollar == 0) return false;
  std::string_view prefix = detail::trim(line.substr(0, dollar));
  if (prefix.ends_with(',')) prefix.remove_suffix(1);
  double ignored = 0.0;
  return detail::parse_number(prefix, ignored) == detail::NumberStatus::Ok;
}

// JSON is known by a line's first character: no need to read a minified
// document, one long line, to its end.
bool starts_like_json(std::string_view line) {
  line = detail::trim(line);
  return line.starts_with('{') || line.starts_with('[');
}

// The format a text's first content line says (nullopt for blank and
// comment lines).
std::optional<LogFormat> format_of_line(std::string_view line) {
  line = detail::trim(line);
  if (line.empty() || line.starts_with('#') || line.starts_with("//")) return std::nullopt;
  if (starts_like_json(line)) return LogFormat::Json;
  if (detail::looks_like_dataflash_text(line)) return LogFormat::DataFlash;
  if (starts_like_nmea(line)) return LogFormat::Nmea;
  return LogFormat::Delimited;
}

// The format of the text from the reader's position, from its first content
// line, read ahead without consuming; Empty when the text holds only blanks.
std::expected<LogFormat, ParseError> detect(detail::ChunkReader& reader) {
  std::size_t want = 1;
  for (;;) {
    std::expected<std::string_view, ParseError> view = reader.peek(want);
    if (!view) return std::unexpected(std::move(view.error()));
    const bool ended = view->size() < want;
    std::size_t pos = 0;
    while (pos < view->size()) {
      const std::size_t end = view->find('\n', pos);
      if (end == std::string_view::npos && !ended) {
        if (starts_like_json(view->substr(pos))) return LogFormat::Json;
        break;  // the line goes on past the window
      }
      const std::size_t stop = end == std::string_view::npos ? view->size() : end;
      if (std::optional<LogFormat> format = format_of_line(view->substr(pos, stop - pos))) return *format;
      pos = stop + 1;
    }
    if (ended) break;
    want = view->size() * 2 + 1;
  }
  const std::string_view text = reader.available();
  if (text.find_first_not_of(" \t\r\n") == std::string_view::npos) {
    return std::unexpected(detail::make_error(ParseError::Kind::Empty, "file is empty"));
  }
  return LogFormat::Delimited;
}

// Byte order mark, UTF-16, encoding checks, format detection and dispatch of
// a text log.
std::expected<ParsedLog, ParseError> parse_text(detail::ChunkReader& reader, const ParseOptions& options) {
  using Kind = ParseError::Kind;
  constexpr std::size_t kTwoMarks = 6;  // enough to see a doubled or cut byte order mark
  std::expected<std::string_view, ParseError> head = reader.peek(kTwoMarks);
  if (!head) return std::unexpected(std::move(head.error()));
  std::expected<std::string_view, ParseError> text = detail::strip_bom(*head);
  if (!text) return std::unexpected(std::move(text.error()));
  reader.consume(head->size() - text->size());
  if (text->starts_with("\xFF\xFE") || text->starts_with("\xFE\xFF")) {
    return std::unexpected(detail::make_error(
        Kind::UnknownFormat, "UTF-16 text is not supported; save the log as UTF-8"));
  }
  // Before any format parser: names, cells, strings and metadata are then valid
  // UTF-8 wherever they travel (JSON documents, the archive, the web page).
  if (auto begun = reader.begin_text(); !begun) return std::unexpected(std::move(begun.error()));
  std::expected<LogFormat, ParseError> detected = detect(reader);
  if (!detected) return std::unexpected(std::move(detected.error()));
  const LogFormat format = options.format == LogFormat::Auto ? *detected : options.format;
  switch (format) {
    case LogFormat::Json: return detail::parse_json(reader, options);
    case LogFormat::Nmea: return detail::parse_nmea(reader, options);
    case LogFormat::DataFlash: return detail::parse_dataflash_text(reader, options);
    case LogFormat::ULog: return detail::parse_ulog(reader, options);
    case LogFormat::Delimited:
    case LogFormat::Auto: break;
  }
  return detail::parse_delimited(reader, options);
}

// Earth's field is 20-70 uT at the surface; a horizontal component alone is at most that.
constexpr double kEarthFieldMinUt = 20.0;
constexpr double kEarthFieldMaxUt = 70.0;

// The field unit in its canonical form (the uploader's, else the file's),
// counts with a scale converted, and a warning when the field's size is not
// Earth's in that unit.
std::expected<void, ParseError> finish_log(ParsedLog& log, const ParseOptions& options) {
  using Kind = ParseError::Kind;
  const bool given = !options.unit.empty();
  if (given || !log.unit.empty()) {
    std::expected<std::string, std::string> unit = normalize_unit(given ? options.unit : log.unit);
    if (!unit) {
      return std::unexpected(detail::make_error(
          Kind::BadUnit, "the file states " + unit.error() + "; give the unit with unit=uT (or the right one)"));
    }
    log.unit = *unit;
  }
  if (const std::optional<std::pair<double, std::string>> counts = detail::counts_scale(log.unit)) {
    // counts*S UNIT: one count is S of UNIT.
    for (Channel c : {Channel::mx, Channel::my, Channel::mz}) {
      for (double& value : log.samples[c]) value *= counts->first;
    }
    detail::add_warning(log.warnings, "counts_scaled",
                        "field converted from counts to " + counts->second + " (x " +
                            detail::format_double(counts->first) + ")");
    log.unit = counts->second;
  }
  if (const std::optional<double> per = microtesla_per(log.unit); per && log.samples.size() > 0) {
    const bool three_axis = log.samples.has(Channel::mz);
    std::vector<double> magnitude;
    magnitude.reserve(log.samples.size());
    for (std::size_t i = 0; i < log.samples.size(); ++i) {
      double sum = log.samples[Channel::mx][i] * log.samples[Channel::mx][i] +
                   log.samples[Channel::my][i] * log.samples[Channel::my][i];
      if (three_axis) sum += log.samples[Channel::mz][i] * log.samples[Channel::mz][i];
      magnitude.push_back(std::sqrt(sum) * *per);
    }
    auto middle = magnitude.begin() + static_cast<std::ptrdiff_t>(magnitude.size() / 2);
    std::nth_element(magnitude.begin(), middle, magnitude.end());
    const double median = *middle;
    const bool low = three_axis && median < kEarthFieldMinUt / 2.0;
    if (low || median > kEarthFieldMaxUt * 2.0) {
      detail::add_warning(
          log.warnings, "implausible_field",
          std::string(three_axis ? "median field magnitude " : "median horizontal field ") +
              detail::format_double(std::round(median / *per * 1000.0) / 1000.0) + " " + log.unit + " = " +
              detail::format_double(std::round(median * 10.0) / 10.0) +
              " uT, far from Earth's 20-70 uT: is the unit right (raw counts labelled as a field unit?)");
    }
  }
  return {};
}

}  // namespace

std::string_view to_string(LogFormat format) {
  switch (format) {
    case LogFormat::Auto: return "auto";
    case LogFormat::Delimited: return "csv";
    case LogFormat::Json: return "json";
    case LogFormat::Nmea: return "nmea";
    case LogFormat::ULog: return "ulog";
    case LogFormat::DataFlash: return "dataflash";
  }
  return "auto";
}

std::optional<LogFormat> from_string(std::string_view name) {
  const std::string lower = detail::to_lower(name);
  if (lower == "auto") return LogFormat::Auto;
  if (lower == "csv" || lower == "tsv" || lower == "txt" || lower == "delimited") {
    return LogFormat::Delimited;
  }
  if (lower == "json") return LogFormat::Json;
  if (lower == "nmea") return LogFormat::Nmea;
  if (lower == "ulog" || lower == "ulg" || lower == "px4") return LogFormat::ULog;
  if (lower == "dataflash" || lower == "bin" || lower == "ardupilot" || lower == "apm") {
    return LogFormat::DataFlash;
  }
  return std::nullopt;
}

std::string_view to_string(ParseError::Kind kind) {
  using Kind = ParseError::Kind;
  switch (kind) {
    case Kind::TooLarge: return "too_large";
    case Kind::TooWide: return "too_wide";
    case Kind::Empty: return "empty";
    case Kind::UnknownFormat: return "unknown_format";
    case Kind::MissingColumns: return "missing_columns";
    case Kind::BadMapping: return "bad_mapping";
    case Kind::DuplicateColumn: return "duplicate_column";
    case Kind::NotANumber: return "not_a_number";
    case Kind::NonFinite: return "non_finite";
    case Kind::RaggedRow: return "ragged_row";
    case Kind::TimeBackwards: return "time_backwards";
    case Kind::TooFewSamples: return "too_few_samples";
    case Kind::BadJson: return "bad_json";
    case Kind::BadNmea: return "bad_nmea";
    case Kind::BadEncoding: return "bad_encoding";
    case Kind::BadUnit: return "bad_unit";
    case Kind::BadULog: return "bad_ulog";
    case Kind::BadDataFlash: return "bad_dataflash";
    case Kind::ReadFailed: return "read_failed";
  }
  return "unknown";
}

namespace {

// The options' own checks, before any byte is read.
std::expected<void, ParseError> check_options(const ParseOptions& options) {
  using Kind = ParseError::Kind;
  for (const auto& [channel, source] : options.column_mapping) {
    if (!channel_from_name(channel) && channel != detail::kCompassChannel) {
      return std::unexpected(detail::make_error(
          Kind::BadMapping, "column mapping names unknown channel \"" + channel +
                                "\"; channels are " + detail::channel_name_list()));
    }
  }
  if (!options.unit.empty()) {
    if (std::expected<std::string, std::string> unit = normalize_unit(options.unit); !unit) {
      return std::unexpected(detail::make_error(Kind::BadUnit, "the unit given with the upload: " + unit.error()));
    }
  }
  return {};
}

std::expected<ParsedLog, ParseError> parse_from(detail::ChunkReader& reader, const ParseOptions& options) {
  if (auto checked = check_options(options); !checked) return std::unexpected(std::move(checked.error()));
  std::expected<ParsedLog, ParseError> parsed;
  // Binary formats are known by their first bytes, before any text check.
  constexpr std::size_t kMagicBytes = 8;
  std::expected<std::string_view, ParseError> head = reader.peek(kMagicBytes);
  if (!head) return std::unexpected(std::move(head.error()));
  const bool ulog = options.format == LogFormat::ULog ||
                    (options.format == LogFormat::Auto && detail::looks_like_ulog(*head));
  const bool dataflash_binary =
      (options.format == LogFormat::DataFlash || options.format == LogFormat::Auto) &&
      detail::looks_like_dataflash(*head);
  if (ulog) {
    parsed = detail::parse_ulog(reader, options);
  } else if (dataflash_binary) {
    parsed = detail::parse_dataflash(reader, options);
  } else {
    parsed = parse_text(reader, options);
  }
  if (parsed) {
    if (auto finished = finish_log(*parsed, options); !finished) return std::unexpected(std::move(finished.error()));
  }
  // A hostile header or key can be megabytes long; an error names it, capped.
  if (!parsed) parsed.error().column_name = detail::quote_input(parsed.error().column_name);
  return parsed;
}

}  // namespace

std::expected<ParsedLog, ParseError> parse_log(std::string_view bytes,
                                               const ParseOptions& options) {
  if (bytes.size() > options.max_bytes) {
    return std::unexpected(detail::make_error(
        ParseError::Kind::TooLarge, "file is " + std::to_string(bytes.size()) +
                                        " bytes, more than the limit of " + std::to_string(options.max_bytes)));
  }
  detail::ChunkReader reader(bytes);
  return parse_from(reader, options);
}

std::expected<ParsedLog, ParseError> parse_log(ByteSource& source, const ParseOptions& options,
                                               std::size_t chunk_bytes) {
  detail::ChunkReader reader(source, options.max_bytes, chunk_bytes);
  return parse_from(reader, options);
}

std::string write_csv(const SampleTable& samples, std::string_view unit) {
  std::vector<std::size_t> present;
  for (std::size_t i = 0; i < kChannelCount; ++i) {
    if (!samples.channels[i].empty()) present.push_back(i);
  }
  std::string out;
  // About 12 characters per shortest-form value.
  constexpr std::size_t kCharsPerValue = 12;
  out.reserve((samples.size() + 1) * present.size() * kCharsPerValue);
  for (std::size_t k = 0; k < present.size(); ++k) {
    if (k > 0) out += ',';
    const auto channel = static_cast<Channel>(present[k]);
    out += channel_name(channel);
    const bool field =
        channel == Channel::mx || channel == Channel::my || channel == Channel::mz;
    if (field && !unit.empty()) {
      out += " [";
      out += unit;
      out += ']';
    }
  }
  out += '\n';
  for (std::size_t row = 0; row < samples.size(); ++row) {
    for (std::size_t k = 0; k < present.size(); ++k) {
      if (k > 0) out += ',';
      const std::vector<double>& column = samples.channels[present[k]];
      // A channel shorter than mx breaks the SampleTable invariant; write what exists.
      if (row < column.size()) out += detail::format_double(column[row]);
    }
    out += '\n';
  }
  return out;
}

}  // namespace swinglab::ingest
