// Parsing of uploaded rotation logs into a SampleTable: delimited text with a
// header (CSV, semicolon, TSV, whitespace), JSON (rows or columns, with optional
// metadata) and Honeywell HMR3000 NMEA 0183 output. Also the canonical CSV writer.
#pragma once

#include "core/sample_table.hpp"

#include <cstddef>
#include <expected>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace swinglab::ingest {

enum class LogFormat { Auto, Delimited, Json, Nmea };

// "auto", "csv", "json", "nmea".
std::string_view to_string(LogFormat format);
// Accepts the names above (case-insensitive; "tsv"/"txt"/"delimited" also mean
// Delimited); std::nullopt for anything else.
std::optional<LogFormat> from_string(std::string_view name);

inline constexpr std::size_t kDefaultMaxBytes = 64U * 1024U * 1024U;
// The ellipse fit has 5 free parameters: fewer samples cannot determine it.
inline constexpr std::size_t kDefaultMinSamples = 5;

struct ParseOptions {
  LogFormat format = LogFormat::Auto;
  // Canonical channel name ("mx", "heading_ref", ...) -> source column/key name
  // (case-insensitive). Overrides the built-in aliases for that channel.
  std::map<std::string, std::string> column_mapping;
  std::size_t max_bytes = kDefaultMaxBytes;
  std::size_t min_samples = kDefaultMinSamples;
};

// Something accepted but worth telling the uploader (bad NMEA sentence,
// ignored column, unit conflict). line is 1-based, 0 = whole file.
struct ParseWarning {
  std::string code;
  std::string message;
  std::size_t line = 0;
};

struct ParsedLog {
  SampleTable samples;
  LogFormat format = LogFormat::Auto;  // the format actually parsed, never Auto
  std::string unit;                    // field unit if the file states it, else empty
  std::map<std::string, std::string> metadata;  // JSON "metadata" object (strings)
  std::vector<std::string> source_columns;      // header/keys as found in the file
  std::vector<ParseWarning> warnings;
  std::size_t bad_sentences = 0;  // NMEA sentences refused (checksum, malformed)
  std::size_t skipped_lines = 0;  // comment/blank lines, unused NMEA sentences
};

struct ParseError {
  enum class Kind {
    TooLarge,        // more than ParseOptions::max_bytes
    Empty,           // no data (only blanks/comments, header without rows)
    UnknownFormat,   // content matches no supported format
    MissingColumns,  // mx/my (or a mapped column) not found; message lists what was
    BadMapping,      // column_mapping names an unknown channel
    DuplicateColumn, // two source columns claim the same channel
    NotANumber,      // a field is not entirely a number
    NonFinite,       // nan / inf
    RaggedRow,       // row with a different field count than the header
    TimeBackwards,   // t strictly decreases between consecutive samples
    TooFewSamples,   // fewer than ParseOptions::min_samples
    BadJson,         // JSON syntax error or wrong structure
    BadNmea,         // no usable NMEA magnetometer sentence
    BadEncoding,     // not UTF-8 text: invalid byte sequence, doubled or partial BOM
  };
  Kind kind;
  std::string message;      // complete, e.g. line 17, column "my": "1.2.3" is not a number
  std::size_t line = 0;     // 1-based; 0 = whole file
  // 1-based field index (delimited rows), else character on the line (JSON, and
  // encoding errors in every format); 0 = n/a.
  std::size_t column = 0;
  std::string column_name;  // source column or key, when one is involved
  std::optional<std::size_t> byte_offset;  // 0-based offset in the file, when known
};

std::string_view to_string(ParseError::Kind kind);

// Parses a whole log held in memory. Returns the samples and what was learnt
// about the file, or the first reason the file is refused. Never throws for
// bad input. Choices, common to all formats:
// - The text must be UTF-8, with at most one byte order mark (stripped). An
//   invalid byte sequence anywhere (names, cells, strings, metadata, NMEA), a
//   second or an incomplete mark is BadEncoding with line, character column and
//   byte_offset; a NUL byte is UnknownFormat (binary), with the same position.
// - Time that goes strictly backwards is refused (TimeBackwards): a swing is one
//   recording, and a reordered or concatenated file would silently corrupt the
//   uniform-rotation reference. Equal consecutive timestamps are accepted
//   (coarse logger clocks, held samples). A log without time has no t channel.
// - Only mx and my are required. Columns that match no alias and no mapping are
//   ignored and listed in an "unused_columns" warning; gyro-integrated or EKF
//   yaw columns are not taken as heading_ref unless mapped explicitly.
// - Units: time columns in ms/us (name or hint) become seconds, angle columns
//   marked rad become degrees; the field keeps its unit, reported in `unit`.
//   A value that leaves the double range in that conversion (1e308 rad), or a
//   sample rate so small that index / rate overflows, is NonFinite at its line.
// Delimited: the header is the first non-comment line naming mx and my; up to
//   16 "key,value" lines before it (e.g. "Fs,50.00") and "# key: value"
//   comments become metadata, and a sample rate there (fs, sample_rate,
//   sampling_rate, rate_hz) gives t = index / rate when there is no time
//   column. A ';', tab or whitespace separated file may use decimal commas.
// JSON: read as SAX events, no DOM: memory follows the samples kept. Nesting
//   deeper than 64 levels is BadJson at the bracket that passes the limit; a
//   number outside the double range is NonFinite at the number. Quoted numbers
//   are accepted; keys of the first sample object define the columns; metadata
//   values that are not strings keep their JSON text. Value errors carry the
//   value's line, column and byte_offset.
// NMEA (HMR3000): checksums are required and verified. Samples come from
//   $--XDR sentences with MAGX and MAGY (unit "mG"), or, if there are none,
//   from $PTNTCCD (unit "counts", pitch/roll = atan(tilt / 32768)). Attitude is
//   the sentence's own PITCH/ROLL or the latest $PTNTHPR; samples before the
//   first attitude are dropped (warning). HPR/HDG/HDT headings are the
//   compass's own output, not an independent reference, so they are never
//   stored as heading_ref; $PTNTRCD (raw A/D) is not used. A number before the
//   '$' ("12.50 $HCXDR,...") is a logger timestamp in seconds. Bad sentences
//   are counted in bad_sentences with a warning each; none valid is BadNmea.
// Linear in the input size; delimited and NMEA memory is the file plus the
// columns (reserved once from the line count).
std::expected<ParsedLog, ParseError> parse_log(std::string_view bytes,
                                               const ParseOptions& options = {});

// Writes the canonical CSV: header of the channels present in kChannelNames
// order (field channels suffixed " [unit]" when unit is non-empty), then one
// row per sample with shortest round-trip numbers, '\n' line ends. parse_log
// reads it back to an identical SampleTable and the same unit.
std::string write_csv(const SampleTable& samples, std::string_view unit = {});

}  // namespace swinglab::ingest
