// Parsing of uploaded rotation logs into a SampleTable: delimited text with or
// without a header (CSV, semicolon, TSV, whitespace), JSON (rows or columns,
// with optional metadata), Honeywell HMR3000 NMEA 0183 output, PX4 ULog and
// ArduPilot DataFlash (binary .bin and text .log). Also the canonical CSV writer,
// the column-mapping syntax and the closed set of field units.
// docs/log-formats.md is the user's reference for all of it.
#pragma once

#include "core/sample_table.hpp"
#include "ingest/source.hpp"

#include <cstddef>
#include <expected>
#include <map>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace swinglab::ingest {

enum class LogFormat { Auto, Delimited, Json, Nmea, ULog, DataFlash };

// "auto", "csv", "json", "nmea", "ulog", "dataflash".
std::string_view to_string(LogFormat format);
// Accepts the names above (case-insensitive; "tsv"/"txt"/"delimited" also mean
// Delimited, "ulg" ULog, "bin"/"ardupilot" DataFlash); std::nullopt for anything else.
std::optional<LogFormat> from_string(std::string_view name);

// The clock of a time column.
enum class TimeUnit { Seconds, Milliseconds, Microseconds, Nanoseconds };
// "s", "ms", "us", "ns".
std::string_view to_string(TimeUnit unit);
// "s"/"sec"/"seconds", "ms", "us"/"µs"/"μs", "ns" and the spelled-out names
// (case-insensitive); std::nullopt for anything else.
std::optional<TimeUnit> time_unit_from_string(std::string_view name);
// Seconds per tick: 1, 1e-3, 1e-6, 1e-9.
double seconds_per(TimeUnit unit);

// Canonical channel name -> source column: a name (case-insensitive, as in the
// header or JSON key) or a 1-based position ("3") for files without a header.
using ColumnMapping = std::map<std::string, std::string>;

inline constexpr std::size_t kDefaultMaxBytes = 64U * 1024U * 1024U;
// The ellipse fit has 5 free parameters: fewer samples cannot determine it.
inline constexpr std::size_t kDefaultMinSamples = 5;
// ParseOptions::threads = 0 gives a thread no fewer bytes than this: starting
// one costs tens of microseconds and its columns are copied once more when
// the runs are joined, while a MiB of CSV takes over a millisecond to read.
inline constexpr std::size_t kMinChunkBytes = 1024U * 1024U;
// ParseOptions::threads is capped here: the row loop is bound by memory
// bandwidth long before, and a request must not start hundreds of threads.
inline constexpr std::size_t kMaxParseThreads = 16;

struct ParseOptions {
  LogFormat format = LogFormat::Auto;
  // Canonical channel name ("mx", "heading_ref", ...) -> source column/key name
  // (case-insensitive) or 1-based position. Overrides the built-in aliases for
  // that channel. parse_column_mapping reads the text form.
  ColumnMapping column_mapping;
  std::size_t max_bytes = kDefaultMaxBytes;
  std::size_t min_samples = kDefaultMinSamples;
  // Clock of the time column; overrides the name's suffix and the guess from
  // the sample spacing.
  std::optional<TimeUnit> time_unit;
  // Field unit of the magnetometer columns (see normalize_unit); overrides what
  // the file states. "counts*0.15uT" converts the values to that unit.
  std::string unit;
  // ULog / DataFlash: which magnetometer instance to read (0-based); default
  // the first, and the log says which it took.
  std::optional<std::size_t> instance;
  // Threads that read the rows of a delimited log held in memory, each a run
  // of whole lines: 0 one per hardware thread, as many as the text gives
  // kMinChunkBytes each; N exactly N threads however short their share (1:
  // one thread). At most kMaxParseThreads. The result, or the refusal, is the
  // same for any.
  // A streamed log is read by one thread.
  std::size_t threads = 0;
};

// Something accepted but worth telling the uploader (bad NMEA sentence,
// ignored column, unit conflict). line is 1-based, 0 = whole file.
struct ParseWarning {
  std::string code;
  std::string message;
  std::size_t line = 0;
};

// A numeric column of the file that feeds no channel, kept under its source
// name (binary formats: "topic.field", e.g. "vehicle_attitude.yaw") so that a
// later analysis can map it, e.g. as the reference heading.
struct NamedColumn {
  std::string name;
  std::vector<double> values;  // one per sample, already in the sample order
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
  std::vector<NamedColumn> extra_columns;  // numeric columns bound to no channel
  std::optional<TimeUnit> time_unit;       // clock the time column was read in
  std::optional<std::size_t> instance;     // ULog/DataFlash magnetometer instance read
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
    TooWide,         // a delimited line with more than kMaxColumns fields
    TimeBackwards,   // t strictly decreases between consecutive samples
    TooFewSamples,   // fewer than ParseOptions::min_samples
    BadJson,         // JSON syntax error or wrong structure
    BadNmea,         // no usable NMEA magnetometer sentence
    BadEncoding,     // not UTF-8 text: invalid byte sequence, doubled or partial BOM
    BadUnit,         // a field unit outside the closed set (normalize_unit), or a bad time unit
    BadULog,         // PX4 ULog: truncated or corrupt (byte_offset says where)
    BadDataFlash,    // ArduPilot DataFlash: truncated or corrupt message (byte_offset / line)
    ReadFailed,      // the ByteSource failed (I/O error); message says after how many bytes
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
// - Clocks: the time column becomes seconds from options.time_unit, else its
//   name (hint or suffix: ms, us, ns), else, for a name that says nothing
//   ("time", "timestamp"), its sample spacing (warning "time_unit_guessed").
//   Calendar timestamps (ISO-8601, "YYYY-MM-DD HH:MM:SS.fff") become seconds
//   since the first, which is kept as metadata "start_time".
// - Units: angle columns marked rad become degrees; the field keeps its unit,
//   which must be of the closed set (normalize_unit; BadUnit otherwise) and is
//   reported canonical in `unit`; "counts*S UNIT" converts the values. A field
//   far from Earth's 20-70 uT in its unit is warned ("implausible_field").
//   A value that leaves the double range in a conversion (1e308 rad), or a
//   sample rate so small that index / rate overflows, is NonFinite at its line.
// - Columns: a mapping names columns by name or 1-based position; a first line
//   of numbers only is data (no header), its columns named "1".."N". Numeric
//   columns bound to no channel are kept in extra_columns (delimited, ULog,
//   DataFlash). A refusal for missing mx/my names the columns found and the fix.
// ULog and DataFlash are known by their first bytes; their refusals carry the
//   byte_offset of the message at fault (docs/log-formats.md).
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
// The same, read from `source` as the parsers move on, chunk_bytes at a time:
// memory is the longest line or message plus the columns, not the file. The
// result and every refusal (kind, message, line, column, byte_offset) are
// those of the in-memory form for the same bytes, except that a file with
// several faults is refused for the first one reached, and a failing source
// is ReadFailed. More than options.max_bytes is TooLarge once read.
std::expected<ParsedLog, ParseError> parse_log(ByteSource& source, const ParseOptions& options = {},
                                               std::size_t chunk_bytes = kDefaultChunkBytes);

// Writes the canonical CSV: header of the channels present in kChannelNames
// order (field channels suffixed " [unit]" when unit is non-empty), then one
// row per sample with shortest round-trip numbers, '\n' line ends. parse_log
// reads it back to an identical SampleTable and the same unit.
std::string write_csv(const SampleTable& samples, std::string_view unit = {});

// Reads a column mapping: "mx:mag_x,my:mag_y,t:time,ref:heading" (channel ':'
// or '=' source, separated by ',' or ';'; a source may be "quoted" when it
// holds those characters; a 1-based number names a position), or a JSON object
// {"mx": "mag_x", "my": 2}. Channels are the canonical names and the short
// forms ref/reference/heading (heading_ref), time (t). BadMapping with the
// character column of the first mistake otherwise.
std::expected<ColumnMapping, ParseError> parse_column_mapping(std::string_view text);
// The text form that parse_column_mapping reads back ("mx:mag_x,my:mag_y").
std::string format_column_mapping(const ColumnMapping& mapping);

// The closed set of field units. Accepts (case-sensitive where it matters: mG
// vs MG is not guessed) T, mT, uT/µT/μT/microtesla, nT/nanotesla, G/Ga/gauss,
// mG/mGa/mGauss/milligauss, counts/raw/LSB, and "counts*SCALE UNIT" (one count
// is SCALE of UNIT). Returns the canonical spelling ("T", "mT", "uT", "nT",
// "G", "mG", "counts", "counts*0.15uT"), or a message listing the set.
std::expected<std::string, std::string> normalize_unit(std::string_view text);
// Microtesla per unit of a canonical unit; std::nullopt for "counts" without scale.
std::optional<double> microtesla_per(std::string_view canonical_unit);

}  // namespace swinglab::ingest
