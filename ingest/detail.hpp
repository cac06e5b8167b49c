// Internal pieces shared by the format parsers: column-name aliases, number
// parsing, error construction and the final checks. Not part of the public API.
#pragma once

#include "ingest/parse.hpp"

#include <fast_float/fast_float.h>

#include <cmath>
#include <cstddef>
#include <expected>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <system_error>
#include <utility>
#include <vector>

namespace swinglab::ingest::detail {

// At most this many warnings are kept; a noisy NMEA capture could otherwise
// produce one per line. The last kept one says that more were left out.
inline constexpr std::size_t kMaxWarnings = 100;

// Quotations of input in messages (a bad value, a header name) are cut after
// this many characters and marked with an ellipsis: a 10 MB field or a deeply
// nested JSON value must not travel back whole in an error document.
inline constexpr std::size_t kMaxQuotedChars = 64;

// U+FEFF in UTF-8: stripped once at the start of a file; spreadsheet exports
// also leave it inside the first quoted header name.
inline constexpr std::string_view kUtf8Bom = "\xEF\xBB\xBF";

// 1-based line and character (code point) column of a byte offset.
struct TextPosition {
  std::size_t line = 1;
  std::size_t column = 1;
};
TextPosition locate(std::string_view bytes, std::size_t offset);
// "line 3, column 7".
std::string position_text(const TextPosition& position);

// Sets line, column and byte_offset of the error to those of bytes[offset].
void set_position(ParseError& error, std::string_view bytes, std::size_t offset);

// An error whose message starts with the line and column of bytes[offset],
// with line, column and byte_offset filled in.
ParseError error_at(ParseError::Kind kind, std::string_view bytes, std::size_t offset,
                    const std::string& message, std::string column_name = {});

// Removes exactly one UTF-8 byte order mark; a second one, or an incomplete one
// (EF BB without BF), is refused as BadEncoding at line 1, column 1.
std::expected<std::string_view, ParseError> strip_bom(std::string_view bytes);

// Checks that the whole text is well-formed UTF-8 (no overlong forms, no
// surrogates); BadEncoding at the first offending byte otherwise.
std::expected<void, ParseError> check_utf8(std::string_view bytes);
// Index of the first byte of `bytes` that starts no well-formed UTF-8
// sequence (a sequence cut by the end counts as ill-formed), if any.
std::optional<std::size_t> first_invalid_utf8(std::string_view bytes);
// "invalid UTF-8 (byte 0xFF at offset 12); save the log as UTF-8".
std::string invalid_utf8_message(unsigned char byte, std::size_t file_offset);
// Why a NUL byte at file_offset refuses a text log, and what the binary formats start with.
std::string binary_content_message(std::size_t file_offset);

// The text itself when at most kMaxQuotedChars characters long, otherwise its
// first kMaxQuotedChars characters and an ellipsis.
std::string quote_input(std::string_view text);

// "t, mx, my, ...": every channel name (kChannelNames), for messages.
std::string channel_name_list();

// The mapping key of a compass swing table's compass-heading column: not a
// channel of the SampleTable, it becomes mx = cos(h), my = -sin(h).
inline constexpr std::string_view kCompassChannel = "compass";

// How a source column (CSV header field or JSON key) feeds a channel.
struct ColumnBinding {
  std::optional<Channel> channel;  // nullopt: column not used
  double scale = 1.0;              // applied to every value (ms -> s, rad -> deg)
  // A time column whose clock neither its name nor the options state: read
  // raw, then guess_clock() rescales it from the sample spacing.
  bool guess_clock = false;
  // A compass swing table's compass heading (degrees), read into mx and turned
  // into the unit vector by finish_swing_table.
  bool compass_heading = false;
};

// For a log whose bindings hold a compass heading (a swing table without
// field columns): mx, my become the unit vector of that heading, so that the
// deviation analysis sees the compass's own heading; says so in a warning.
void finish_swing_table(ParsedLog& log, const std::vector<ColumnBinding>& bindings,
                        std::span<const std::string> names);

// A source name split into its comparable base ("mag_x") and a unit hint
// taken from "[uT]", "(mG)" or a known suffix ("_deg", "_ms").
struct NormalizedName {
  std::string base;
  std::string unit;
};
NormalizedName normalize_name(std::string_view raw);

// Binds source names to channels: explicit mapping first, then aliases.
// Fills `unit` from the field channels' unit hints and adds warnings (unused
// columns, conflicting units). Fails with BadMapping, MissingColumns (mx/my
// or a mapped name absent; the message lists what was found) or DuplicateColumn.
std::expected<std::vector<ColumnBinding>, ParseError> bind_columns(
    std::span<const std::string> names, const ParseOptions& options, std::string& unit,
    std::vector<ParseWarning>& warnings);

// The column a mapping's source names: by name (case-insensitive), else a
// 1-based position when the source is a number.
std::optional<std::size_t> find_source(std::span<const std::string> names, std::string_view source);

// True when bind_columns would find both mx and my (used to locate the header).
bool names_have_required(std::span<const std::string> names, const ParseOptions& options);

// After the rows of a log are read: when the time column was bound with
// guess_clock, takes its clock from the sample spacing (guess_time_unit),
// rescales it to seconds and says so in a warning; sets log.time_unit.
void guess_clock(ParsedLog& log, const std::vector<ColumnBinding>& bindings,
                 std::span<const std::string> names);

// The clock a raw time column most likely counts in: seconds when its median
// step is at most 30, else ms, us or ns, whichever gives a step and duration
// closest to those of a swing (20 Hz, five minutes).
TimeUnit guess_time_unit(std::span<const double> raw);

// The scale and unit of a canonical "counts*0.15uT"; nullopt for any other unit.
std::optional<std::pair<double, std::string>> counts_scale(std::string_view canonical_unit);

// "2024-05-01T12:00:00.25Z", "2024-05-01 12:00:00", with an optional
// fraction and zone offset (none means UTC): seconds since 1970-01-01 UTC.
std::optional<double> parse_datetime(std::string_view text);

// A table that a binary parser built, by source name ("sensor_mag.x"): bound
// to channels through bind_columns (aliases and the mapping) like a header.
struct NamedTable {
  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;  // all of one length
  // Unit of each column for the field channels ("G", "mG"), empty if unknown.
  std::vector<std::string> units;
};
// Binds the table's names, fills log.samples, log.extra_columns,
// log.source_columns and log.unit. Time columns are in seconds already.
std::expected<void, ParseError> assemble_table(NamedTable&& table, const ParseOptions& options,
                                               ParsedLog& log);

// Value of `sorted_x`-indexed series at x, linear between neighbours, held at
// the ends; `angle` interpolates degrees the short way round.
std::vector<double> resample(std::span<const double> x, std::span<const double> values,
                             std::span<const double> at, bool angle = false);

// A blank between or around the fields of a line: space or tab.
inline bool is_blank_char(char c) { return c == ' ' || c == '\t'; }

// Without the blanks before and the blanks and '\r' after.
// Inline, with parse_number: both run for every cell of a delimited log.
inline std::string_view trim(std::string_view text) {
  while (!text.empty() && is_blank_char(text.front())) text.remove_prefix(1);
  while (!text.empty() && (is_blank_char(text.back()) || text.back() == '\r')) text.remove_suffix(1);
  return text;
}

enum class NumberStatus { Ok, NotANumber, NonFinite };
// Parses the whole of `text` (surrounding blanks allowed, a leading '+' allowed)
// as a double; decimal_point is '.' or ','.
inline NumberStatus parse_number(std::string_view text, double& value, char decimal_point = '.') {
  text = trim(text);
  if (text.size() > 1 && text.front() == '+' && text[1] != '-' && text[1] != '+') {
    text.remove_prefix(1);
  }
  if (text.empty()) return NumberStatus::NotANumber;
  const char* first = text.data();
  const char* last = first + text.size();
  const fast_float::parse_options format(fast_float::chars_format::general, decimal_point);
  const fast_float::from_chars_result result = fast_float::from_chars_advanced(first, last, value, format);
  if (result.ec != std::errc() || result.ptr != last) return NumberStatus::NotANumber;
  if (!std::isfinite(value)) return NumberStatus::NonFinite;
  return NumberStatus::Ok;
}

// Shortest text that reads back to the same double.
std::string format_double(double value);

ParseError make_error(ParseError::Kind kind, std::string message, std::size_t line = 0,
                      std::size_t column = 0, std::string column_name = {});

// "line 17, column \"my\": \"1.2.3\" is not a number" and its non-finite twin.
ParseError number_error(NumberStatus status, std::string_view text, std::size_t line,
                        std::size_t column, std::string_view column_name);

// A value after unit conversion (ms -> s, rad -> deg) that left the double
// range: "line 4, column \"pitch_rad\": \"1e308\" is outside the range of a
// double after unit conversion (x 57.29577951308232)". NonFinite.
ParseError conversion_error(std::string_view text, double scale, std::size_t line,
                            std::size_t column, std::string_view column_name);

// Appends a warning while fewer than kMaxWarnings are held.
void add_warning(std::vector<ParseWarning>& warnings, std::string code, std::string message,
                 std::size_t line = 0);

// Checks the sample count against options.min_samples (TooFewSamples).
std::expected<void, ParseError> check_sample_count(const SampleTable& samples,
                                                   const ParseOptions& options);

// ASCII lower-case copy.
std::string to_lower(std::string_view text);

class ChunkReader;

// The individual parsers. The text parsers read from the reader's position (after the byte order
// mark, begin_text called): line by line, JSON through its window.
std::expected<ParsedLog, ParseError> parse_delimited(ChunkReader& reader, const ParseOptions& options);
std::expected<ParsedLog, ParseError> parse_json(ChunkReader& reader, const ParseOptions& options);
std::expected<ParsedLog, ParseError> parse_nmea(ChunkReader& reader, const ParseOptions& options);
// The text form of DataFlash ("FMT, 128, 89, FMT, BBnNZ, ..." lines), line by line.
std::expected<ParsedLog, ParseError> parse_dataflash_text(ChunkReader& reader, const ParseOptions& options);
// Binary formats: the reader is at file offset 0 (no BOM handling); they read
// message by message.
std::expected<ParsedLog, ParseError> parse_ulog(ChunkReader& reader, const ParseOptions& options);
std::expected<ParsedLog, ParseError> parse_dataflash(ChunkReader& reader, const ParseOptions& options);
// "ULog\x01\x12\x35": the ULog magic; 0xA3 0x95: a DataFlash message header.
bool looks_like_ulog(std::string_view bytes);
bool looks_like_dataflash(std::string_view bytes);
bool looks_like_dataflash_text(std::string_view bytes);

}  // namespace swinglab::ingest::detail
