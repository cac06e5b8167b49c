// JSON logs: an array of sample objects, or columns {"mx": [...], ...},
// either optionally wrapped as {"metadata": {...}, "samples": ...}.
// Read with nlohmann's SAX interface from the reader's window: no DOM is
// built, nothing recurses per nesting level, and memory follows the longest
// token and the samples kept, not the file.
#include "ingest/detail.hpp"
#include "ingest/reader.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <istream>
#include <limits>
#include <streambuf>
#include <unordered_map>
#include <utility>

namespace swinglab::ingest::detail {
namespace {

using json = nlohmann::json;

// A log nests three levels (wrapper, samples, sample object) and metadata
// rarely more than two below that. 64 levels leave room for any metadata while
// refusing, where it is passed, the nesting bombs that overflow DOM parsers.
constexpr std::size_t kMaxJsonDepth = 64;

// nlohmann's error id for a number outside the range of a double (out_of_range.406).
constexpr int kNumberOverflowId = 406;

// Bytes between tokens: what separates the end of one SAX event from the first
// byte of the next token.
constexpr std::string_view kBetweenTokens = " \t\r\n,:";

// A UTF-8 sequence is at most 4 bytes: reading this many past the window's end
// completes (and so checks) any sequence the reader held back at its edge.
constexpr std::size_t kMaxSequenceBytes = 4;

// Of a container's text that only a message quotes, enough bytes for the
// kMaxQuotedChars characters quote_input shows and the start of one more, which
// tells it to cut.
constexpr std::size_t kQuotedTextBytes = kMaxQuotedChars * kMaxSequenceBytes + 1;

// A byte's file offset and, when the input is streamed, its line and column,
// taken while the byte was in the window. In memory the position is found
// from the text only when an error needs it.
struct Mark {
  std::size_t offset = 0;
  TextPosition position;
};

// Line and column after `bytes`, which follow a byte at `from`.
TextPosition advanced(TextPosition from, std::string_view bytes) {
  const auto is_character = [](char c) { return (static_cast<unsigned char>(c) & 0xC0U) != 0x80U; };
  const std::size_t last = bytes.rfind('\n');
  const std::string_view tail = last == std::string_view::npos ? bytes : bytes.substr(last + 1);
  const auto characters = static_cast<std::size_t>(std::count_if(tail.begin(), tail.end(), is_character));
  if (last == std::string_view::npos) return TextPosition{from.line, from.column + characters};
  const auto lines = static_cast<std::size_t>(std::count(bytes.begin(), bytes.end(), '\n'));
  return TextPosition{from.line + lines, characters + 1};
}

// The bytes nlohmann reads (through an std::istream over this buffer), pulled
// from the reader a window at a time. Knows the file offset of every byte
// read, keeps the current token's bytes in the window until its SAX event (so
// that its start can be searched backwards), copies a container's text as it
// passes, and follows the line and column of the bytes it marks.
class Input final : public std::streambuf {
 public:
  explicit Input(ChunkReader& reader);

  // File offset of the first byte of the text.
  std::size_t origin() const { return origin_; }
  // File offset of the next byte to read: every byte before it was read.
  std::size_t here() const { return view_offset_ + static_cast<std::size_t>(gptr() - eback()); }
  // The bytes read from `offset` (still in the window) on.
  std::string_view read_from(std::size_t offset) const {
    if (offset < view_offset_) return reader_.held(offset).substr(0, here() - offset);
    return {eback() + (offset - view_offset_), gptr()};
  }
  // File offset of the first byte of the text still in the window.
  std::size_t text_start() const { return std::max(origin_, reader_.window_start()); }

  // A SAX event ended the current token at here().
  void event() {
    last_event_ = here();
    token_.reset();
  }
  // First byte of the current token: the first byte after the last event
  // that is not blank, ',' or ':' (here() if none was read yet).
  std::size_t token_start();

  Mark mark(std::size_t offset);
  // The error at the marked byte: its fields and, like every ParseError
  // message, the message itself name the line and column.
  ParseError place(ParseError error, const Mark& where) const;
  ParseError error_at(ParseError::Kind kind, std::size_t offset, const std::string& message,
                      std::string column_name = {}) {
    return place(make_error(kind, message, 0, 0, std::move(column_name)), mark(offset));
  }

  // Copies the bytes from `offset` (just read) on, at most `limit` of them,
  // until captured() hands them over.
  void capture(std::size_t offset, std::size_t limit);
  std::string captured();

  // A failure of the reader (read, size, encoding): the input ended there.
  const std::optional<ParseError>& failure() const { return failure_; }
  // Checks the bytes the reader held back at the window's end, which nlohmann
  // may have read: a parse that stops early is refused for a bad byte read.
  std::expected<void, ParseError> settle();

 private:
  struct Capture {
    std::size_t from = 0;  // first byte not yet copied
    std::size_t limit = 0;
    std::string text;
  };

  int_type underflow() override { return refill() ? traits_type::to_int_type(*gptr()) : traits_type::eof(); }
  bool refill();
  // Makes `view` (the reader's, never written) the bytes to read.
  void read_next(std::string_view view);
  TextPosition position_of(std::size_t offset);
  void copy_captured();

  ChunkReader& reader_;
  std::size_t origin_;
  std::size_t view_offset_ = 0;  // file offset of eback()[0]
  std::size_t last_event_ = 0;
  std::optional<std::size_t> token_;  // token_start() once found
  Mark tracked_;                      // streamed: the last byte whose position is known
  std::optional<Capture> capture_;
  std::optional<ParseError> failure_;
};

Input::Input(ChunkReader& reader) : reader_(reader), origin_(reader.offset()), last_event_(origin_) {
  read_next(reader.available());
  if (!reader.whole()) tracked_ = Mark{origin_, reader.position(origin_)};
}

void Input::read_next(std::string_view view) {
  char* bytes = const_cast<char*>(view.data());  // NOLINT(cppcoreguidelines-pro-type-const-cast): only read
  setg(bytes, bytes, bytes + view.size());
  view_offset_ = reader_.offset();
}

std::size_t Input::token_start() {
  if (token_) return *token_;
  const std::string_view gap = read_from(last_event_);
  const std::size_t found = gap.find_first_not_of(kBetweenTokens);
  if (found == std::string_view::npos) {
    last_event_ = here();  // only blanks so far: nothing of them is needed
    return last_event_;
  }
  token_ = last_event_ + found;
  return *token_;
}

// At the end of the window: keeps the current token's bytes and the last
// byte read (a number's lookahead, where nlohmann may place an error), brings
// the position and any capture up to what leaves, and reads on.
bool Input::refill() {
  if (reader_.whole() || failure_) return false;
  const std::size_t end = here();
  const std::size_t keep = std::min(token_start(), end > origin_ ? end - 1 : end);
  if (keep > tracked_.offset) position_of(keep);
  copy_captured();
  reader_.consume(end - reader_.offset());
  reader_.pin(keep);
  std::expected<std::string_view, ParseError> view = reader_.peek(1);
  if (!view) {
    failure_ = std::move(view.error());
    // The window may have moved: nothing more to read, and no pointer into the old one.
    read_next(reader_.available().substr(0, 0));
    return false;
  }
  read_next(*view);
  return !view->empty();
}

TextPosition Input::position_of(std::size_t offset) {
  if (offset < tracked_.offset) return reader_.position(offset);
  const std::string_view bytes = reader_.held(tracked_.offset).substr(0, offset - tracked_.offset);
  tracked_ = Mark{offset, advanced(tracked_.position, bytes)};
  return tracked_.position;
}

Mark Input::mark(std::size_t offset) {
  if (reader_.whole()) return Mark{offset, {}};
  return Mark{offset, position_of(offset)};
}

ParseError Input::place(ParseError error, const Mark& where) const {
  const TextPosition position = reader_.whole() ? reader_.position(where.offset) : where.position;
  error.line = position.line;
  error.column = position.column;
  error.byte_offset = where.offset;
  error.message = position_text(position) + ": " + error.message;
  return error;
}

void Input::capture(std::size_t offset, std::size_t limit) { capture_ = Capture{offset, limit, {}}; }

void Input::copy_captured() {
  if (!capture_) return;
  const std::size_t room = capture_->limit - std::min(capture_->limit, capture_->text.size());
  capture_->text.append(read_from(capture_->from).substr(0, room));
  capture_->from = here();
}

std::string Input::captured() {
  copy_captured();
  std::string text = std::move(capture_->text);
  capture_.reset();
  return text;
}

std::expected<void, ParseError> Input::settle() {
  std::expected<std::string_view, ParseError> rest =
      reader_.peek(reader_.available().size() + kMaxSequenceBytes);
  if (!rest) return std::unexpected(std::move(rest.error()));
  return {};
}

// One JSON value as a reader sees it: scalars decoded, containers as raw text.
struct Value {
  enum class Type { Number, String, Other };
  Type type = Type::Other;
  double number = 0.0;
  std::string text;            // a number's or container's JSON text, a string's content
  Mark mark;                   // first byte of the value
  std::string_view kind = "";  // JSON type name: "number", "string", "array", ...
};

// The value as quoted in a message: JSON text, strings escaped, cut at kMaxQuotedChars.
std::string shown(const Value& value) {
  if (value.type != Value::Type::String) return quote_input(value.text);
  return json(quote_input(value.text)).dump(-1, ' ', false, json::error_handler_t::replace);
}

// Metadata keep strings as they are and anything else as its JSON text.
const std::string& metadata_text(const Value& value) { return value.text; }

std::string where(std::size_t index, std::string_view key) {
  return "samples[" + std::to_string(index) + "], key \"" + quote_input(key) + "\"";
}

// A JSON number, or a string holding one (some loggers quote numbers), times
// the column's scale; the result must stay finite.
std::expected<double, ParseError> sample_value(const Value& value, const Input& input, std::size_t index,
                                               std::string_view key, const ColumnBinding& binding) {
  double number = value.number;
  NumberStatus status =
      value.type == Value::Type::Number ? NumberStatus::Ok : NumberStatus::NotANumber;
  if (value.type == Value::Type::String) status = parse_number(value.text, number);
  if (status == NumberStatus::NonFinite) {
    return std::unexpected(
        input.place(make_error(ParseError::Kind::NonFinite,
                               where(index, key) + ": " + shown(value) + " is not a finite number", 0, 0,
                               std::string(key)),
                    value.mark));
  }
  if (status != NumberStatus::Ok) {
    return std::unexpected(input.place(
        make_error(ParseError::Kind::NotANumber, where(index, key) + ": " + shown(value) + " is not a number",
                   0, 0, std::string(key)),
        value.mark));
  }
  const double scaled = number * binding.scale;
  if (!std::isfinite(scaled)) {
    return std::unexpected(
        input.place(make_error(ParseError::Kind::NonFinite,
                               where(index, key) + ": " + shown(value) +
                                   " is outside the range of a double after unit conversion (x " +
                                   format_double(binding.scale) + ")",
                               0, 0, std::string(key)),
                    value.mark));
  }
  return scaled;
}

struct TimeCheck {
  bool started = false;
  double previous = 0.0;
  std::size_t previous_index = 0;
};

// Refuses a time below the previous one; the caller places the error, since
// only it knows where the value stands.
std::expected<void, ParseError> check_time(TimeCheck& check, double t, std::size_t index,
                                           std::string_view key) {
  if (check.started && t < check.previous) {
    return std::unexpected(make_error(ParseError::Kind::TimeBackwards,
                                      where(index, key) + ": time goes backwards from " +
                                          format_double(check.previous) + " (samples[" +
                                          std::to_string(check.previous_index) + "]) to " +
                                          format_double(t),
                                      0, 0, std::string(key)));
  }
  check = TimeCheck{true, t, index};
  return {};
}

// What a reader found: the parts of ParsedLog that depend on the samples' shape.
struct BodyResult {
  std::vector<std::string> source_columns;
  std::string unit;
  std::vector<ParseWarning> warnings;
  SampleTable samples;
  std::map<std::string, std::string> metadata;  // non-column members of a columns object
  std::vector<ColumnBinding> bindings;          // how source_columns were bound
};

// An array of sample objects, read one object at a time: the first object's
// keys define the columns; later objects must hold every bound key.
class RowsReader {
 public:
  RowsReader(const Input& input, const ParseOptions& options) : input_(&input), options_(&options) {}

  void begin_row() { in_row_ = true; }
  void not_an_object(const Value& value) {
    fail(input_->place(make_error(ParseError::Kind::BadJson,
                                  index_ == 0 ? "samples[0] is not an object of channel values"
                                              : "samples[" + std::to_string(index_) + "] is not an object"),
                       value.mark));
  }
  void value(const std::string& key, Value value) {
    if (error_) return;
    if (!bound_) {
      first_row_.emplace_back(key, std::move(value));
      return;
    }
    take(key, value);
  }
  // `row` is the row's opening brace, where a missing key is reported.
  void end_row(const Mark& row) {
    in_row_ = false;
    if (error_) return;
    if (!bound_ && !bind()) return;
    finish_row(row);
    ++index_;
  }
  void end(const Mark& array) {
    if (!error_ && index_ == 0) {
      fail(input_->place(make_error(ParseError::Kind::Empty, "no samples in the JSON array"), array));
    }
  }
  bool in_row() const { return in_row_; }
  const std::optional<ParseError>& error() const { return error_; }
  BodyResult& result() { return result_; }

 private:
  struct Cell {
    double value = 0.0;
    Mark mark;
    bool seen = false;
  };
  static constexpr std::size_t kUnused = static_cast<std::size_t>(-1);

  void fail(ParseError error) {
    if (!error_) error_ = std::move(error);
  }

  // Binds the first object's keys (file order, a repeated key once), then reads its values.
  bool bind() {
    for (const auto& [key, value] : first_row_) {
      if (column_of_.emplace(key, result_.source_columns.size()).second)
        result_.source_columns.push_back(key);
    }
    auto bound = bind_columns(result_.source_columns, *options_, result_.unit, result_.warnings);
    if (!bound) {
      fail(std::move(bound.error()));
      return false;
    }
    bindings_ = std::move(*bound);
    result_.bindings = bindings_;
    cell_of_.assign(bindings_.size(), kUnused);
    for (std::size_t k = 0; k < bindings_.size(); ++k) {
      if (!bindings_[k].channel) continue;
      cell_of_[k] = cells_.size();
      cells_.push_back(Cell{});
      bound_keys_.push_back(k);
    }
    bound_ = true;
    for (const auto& [key, value] : first_row_) take(key, value);
    first_row_.clear();
    first_row_.shrink_to_fit();
    return !error_;
  }

  void take(const std::string& key, const Value& value) {
    if (error_) return;
    const auto found = column_of_.find(key);
    if (found == column_of_.end() || cell_of_[found->second] == kUnused) return;
    const std::size_t k = found->second;
    auto number = sample_value(value, *input_, index_, key, bindings_[k]);
    if (!number) {
      fail(std::move(number.error()));
      return;
    }
    cells_[cell_of_[k]] = Cell{*number, value.mark, true};
  }

  void finish_row(const Mark& row) {
    if (error_) return;
    for (std::size_t k : bound_keys_) {
      Cell& cell = cells_[cell_of_[k]];
      const std::string& key = result_.source_columns[k];
      if (!cell.seen) {
        fail(input_->place(make_error(ParseError::Kind::RaggedRow,
                                      "samples[" + std::to_string(index_) + "]: key \"" + quote_input(key) +
                                          "\" missing (present in samples[0])",
                                      0, 0, key),
                           row));
        return;
      }
      const Channel channel = *bindings_[k].channel;
      if (channel == Channel::t) {
        if (auto ok = check_time(time_, cell.value, index_, key); !ok) {
          fail(input_->place(std::move(ok.error()), cell.mark));
          return;
        }
      }
      result_.samples[channel].push_back(cell.value);
      cell.seen = false;
    }
  }

  const Input* input_;
  const ParseOptions* options_;
  BodyResult result_;
  std::optional<ParseError> error_;
  std::size_t index_ = 0;
  bool in_row_ = false;
  bool bound_ = false;
  std::vector<std::pair<std::string, Value>> first_row_;
  std::unordered_map<std::string, std::size_t> column_of_;  // key -> source column
  std::vector<ColumnBinding> bindings_;
  std::vector<std::size_t> cell_of_;  // source column -> cell, kUnused if not bound
  std::vector<std::size_t> bound_keys_;
  std::vector<Cell> cells_;
  TimeCheck time_;
};

// Columns keep no offset per value: a value's place is marked only when a
// unit conversion or the time check at the end could refuse it, which the
// value itself tells before the column is bound.
//
// Overflow in conversion: a value of at most 2^64 leaves the double range only
// with a scale above 2^959, where the largest scale is about 3283 (degrees per
// radian on a radian alias that also says "rad").
constexpr double kOverflowFloor = 0x1p64;
// Time going backwards: a drop from p to q larger than both bounds stays a
// drop after any time scale down to 2^-170 (the smallest is 1e-18, "time_ns"
// with an "ns" hint): it is 4 units in the last place of either product and
// far above the smallest subnormal, so rounding cannot make the two equal.
constexpr double kFirmDropRelative = 0x1p-50;
constexpr double kFirmDrop = 0x1p-900;

bool firm_drop(double previous, double value) {
  const double drop = previous - value;
  return drop > kFirmDrop && drop > kFirmDropRelative * std::max(std::abs(previous), std::abs(value));
}

// An object of columns: every array member is a column, any other member is
// metadata. Values are kept as doubles until the object is chosen as the samples.
class ColumnsReader {
 public:
  explicit ColumnsReader(Input& input) : input_(&input) {}

  void begin_column(std::string key, const Mark& open) {
    columns_.emplace_back();
    columns_.back().name = std::move(key);
    columns_.back().open = open;
  }
  void value(Value value);
  void metadata(const std::string& key, const Value& value) {
    if (key != "metadata") result_.metadata[key] = metadata_text(value);
  }
  std::expected<BodyResult, ParseError> finish(const ParseOptions& options);

 private:
  // A value that the end may refuse, by its index in the column.
  struct Marked {
    std::size_t index = 0;
    Mark mark;
  };
  struct Column {
    std::string name;
    Mark open;  // '['
    std::vector<double> values;
    std::size_t count = 0;  // elements, also after the first bad one
    std::optional<ParseError> bad;
    std::vector<Marked> marked;  // in index order
    double largest = 0.0;        // magnitude of the largest value marked for overflow
    bool dropped = false;        // a firm drop was marked: later drops come after it
  };
  void keep(Column& column, double number);
  Mark mark_of(const Column& column, std::size_t index) const;
  std::expected<void, ParseError> check_lengths(const std::vector<ColumnBinding>& bindings);
  std::expected<void, ParseError> store(Column& column, const ColumnBinding& binding);

  Input* input_;
  std::vector<Column> columns_;
  BodyResult result_;
};

void ColumnsReader::value(Value value) {
  Column& column = columns_.back();
  const std::size_t index = column.count++;
  if (column.bad) return;
  double number = value.number;
  if (value.type == Value::Type::Number ||
      (value.type == Value::Type::String && parse_number(value.text, number) == NumberStatus::Ok)) {
    keep(column, number);
    return;
  }
  // Checked against the binding at the end: an unused column may hold text.
  auto refused = sample_value(value, *input_, index, column.name, ColumnBinding{});
  if (!refused) column.bad = std::move(refused.error());
}

// Stores the value, marking it when it is the first to pass a magnitude that
// a scale could overflow, or a drop before the first firm one (one of which
// is where time first goes backwards, if this column is the time).
void ColumnsReader::keep(Column& column, double number) {
  const double magnitude = std::abs(number);
  bool mark = false;
  if (magnitude > kOverflowFloor && magnitude > column.largest) {
    column.largest = magnitude;
    mark = true;
  }
  if (!column.dropped && !column.values.empty() && number < column.values.back()) {
    column.dropped = firm_drop(column.values.back(), number);
    mark = true;
  }
  if (mark) column.marked.push_back(Marked{column.values.size(), input_->mark(input_->token_start())});
  column.values.push_back(number);
}

// Where element `index` stands; every value the end refuses was marked (the
// column's '[' otherwise).
Mark ColumnsReader::mark_of(const Column& column, std::size_t index) const {
  const auto found = std::lower_bound(column.marked.begin(), column.marked.end(), index,
                                      [](const Marked& marked, std::size_t i) { return marked.index < i; });
  return found != column.marked.end() && found->index == index ? found->mark : column.open;
}

std::expected<void, ParseError> ColumnsReader::check_lengths(
    const std::vector<ColumnBinding>& bindings) {
  std::optional<std::size_t> reference;
  for (std::size_t k = 0; k < bindings.size(); ++k) {
    if (!bindings[k].channel) continue;
    if (!reference) {
      reference = k;
      continue;
    }
    const Column& column = columns_[k];
    const Column& first = columns_[*reference];
    if (column.count != first.count) {
      return std::unexpected(make_error(ParseError::Kind::RaggedRow,
                                        "column \"" + quote_input(column.name) + "\" has " +
                                            std::to_string(column.count) + " values where \"" +
                                            quote_input(first.name) + "\" has " +
                                            std::to_string(first.count),
                                        0, 0, column.name));
    }
  }
  if (columns_[*reference].count == 0) {
    return std::unexpected(make_error(ParseError::Kind::Empty, "the JSON columns are empty"));
  }
  return {};
}

std::expected<void, ParseError> ColumnsReader::store(Column& column, const ColumnBinding& binding) {
  std::vector<double>& target = result_.samples[*binding.channel];
  target.reserve(column.values.size());
  TimeCheck time;
  for (std::size_t i = 0; i < column.values.size(); ++i) {
    const double value = column.values[i] * binding.scale;
    if (!std::isfinite(value)) {
      return std::unexpected(
          input_->place(make_error(ParseError::Kind::NonFinite,
                                   where(i, column.name) + ": " + format_double(column.values[i]) +
                                       " is outside the range of a double after unit conversion (x " +
                                       format_double(binding.scale) + ")",
                                   0, 0, column.name),
                        mark_of(column, i)));
    }
    if (*binding.channel == Channel::t) {
      if (auto ok = check_time(time, value, i, column.name); !ok) {
        return std::unexpected(input_->place(std::move(ok.error()), mark_of(column, i)));
      }
    }
    target.push_back(value);
  }
  if (column.bad) return std::unexpected(std::move(*column.bad));
  column.values = {};
  return {};
}

std::expected<BodyResult, ParseError> ColumnsReader::finish(const ParseOptions& options) {
  if (columns_.empty()) {
    return std::unexpected(
        make_error(ParseError::Kind::BadJson,
                   "JSON object holds no sample columns (arrays) and no \"samples\" member"));
  }
  for (const Column& column : columns_) result_.source_columns.push_back(column.name);
  auto bound = bind_columns(result_.source_columns, options, result_.unit, result_.warnings);
  if (!bound) return std::unexpected(std::move(bound.error()));
  if (auto lengths = check_lengths(*bound); !lengths)
    return std::unexpected(std::move(lengths.error()));
  for (std::size_t k = 0; k < bound->size(); ++k) {
    if (!(*bound)[k].channel) continue;
    if (auto stored = store(columns_[k], (*bound)[k]); !stored)
      return std::unexpected(std::move(stored.error()));
  }
  result_.bindings = std::move(*bound);
  return std::move(result_);
}

// A candidate for the samples: the document itself, its "samples" or its "data" member.
struct Body {
  std::optional<RowsReader> rows;
  std::optional<ColumnsReader> columns;
  std::string_view found;  // JSON type of a member that is neither array nor object
  Mark found_mark;         // where that member's value starts
  bool present = false;
};

enum class Slot : std::size_t { Document, Samples, Data };

// What an open container is to the reader.
enum class Frame { Document, Metadata, Rows, Row, Columns, Column, Skip };

struct OpenContainer {
  Frame frame;
  Slot slot = Slot::Document;
  std::string key;  // last key read, in an object
  Mark mark;        // of the opening bracket
  bool object = false;
};

// The SAX handler: a stack of open containers (bounded by kMaxJsonDepth), each
// event routed to the reader of the container it belongs to.
class LogHandler {
 public:
  LogHandler(Input& input, const ParseOptions& options) : input_(input), options_(options) {}

  bool null() {
    return ended(scalar(Value{Value::Type::Other, 0.0, "null", mark(literal_start(4)), "null"}));
  }
  bool boolean(bool value) {
    const std::size_t length = value ? 4 : 5;
    return ended(scalar(
        Value{Value::Type::Other, 0.0, value ? "true" : "false", mark(literal_start(length)), "boolean"}));
  }
  bool number_integer(json::number_integer_t value) {
    return integer(std::to_string(value), static_cast<double>(value));
  }
  bool number_unsigned(json::number_unsigned_t value) {
    return integer(std::to_string(value), static_cast<double>(value));
  }
  bool number_float(json::number_float_t value, const json::string_t& text) {
    return ended(scalar(Value{Value::Type::Number, value, text, mark(token_start(text)), "number"}));
  }
  bool string(json::string_t& text) {
    const Mark start = mark(string_start());
    return ended(scalar(Value{Value::Type::String, 0.0, std::move(text), start, "string"}));
  }
  bool binary(json::binary_t& /*unused*/) {
    return fatal(
        input_.error_at(ParseError::Kind::BadJson, input_.here(), "binary values are not JSON text"));
  }
  bool key(json::string_t& text) {
    stack_.back().key = std::move(text);
    return ended(true);
  }
  bool start_object(std::size_t /*unknown*/) { return ended(open(true)); }
  bool start_array(std::size_t /*unknown*/) { return ended(open(false)); }
  bool end_object() { return ended(close()); }
  bool end_array() { return ended(close()); }
  bool parse_error(std::size_t position, const std::string& last_token,
                   const nlohmann::detail::exception& error);

  std::expected<ParsedLog, ParseError> finish();

 private:
  // After each event: the next token starts after it.
  bool ended(bool go) {
    input_.event();
    return go;
  }
  Mark mark(std::size_t offset) { return input_.mark(offset); }
  std::size_t literal_start(std::size_t length) const {
    return input_.here() - input_.origin() >= length ? input_.here() - length : input_.origin();
  }
  // A number's text ends at the last byte read or one before it (the lexer's lookahead).
  std::size_t token_start(std::string_view token) const {
    const std::size_t start = input_.text_start();
    const std::string_view text = input_.read_from(start);
    const std::size_t found =
        text.size() >= token.size() ? text.rfind(token, text.size() - token.size()) : std::string_view::npos;
    return found == std::string_view::npos ? literal_start(1) : start + found;
  }
  // The closing quote is the last byte read; the opening one is the previous unescaped quote.
  std::size_t string_start() const {
    const std::size_t start = input_.text_start();
    const std::string_view text = input_.read_from(start);
    std::size_t pos = literal_start(1) - start;
    while (pos > 0) {
      --pos;
      if (text[pos] != '"') continue;
      std::size_t backslashes = 0;
      while (pos > backslashes && text[pos - backslashes - 1] == '\\') ++backslashes;
      if (backslashes % 2 == 0) return start + pos;
    }
    return start;
  }
  bool integer(std::string text, double value) {
    const Mark start = mark(token_start(text));
    return ended(scalar(Value{Value::Type::Number, value, std::move(text), start, "number"}));
  }

  bool fatal(ParseError error) {
    if (!error_) error_ = std::move(error);
    return false;
  }
  Body& body(Slot slot) { return bodies_[static_cast<std::size_t>(slot)]; }
  // An error in the document array or in "samples" decides the outcome: stop reading.
  bool keep_going(Slot slot) {
    const Body& b = body(slot);
    const bool failed = b.rows && b.rows->error().has_value();
    const bool decisive = slot == Slot::Samples || (slot == Slot::Document && b.rows);
    return !(failed && decisive);
  }

  bool open(bool is_object);
  Frame child_frame(bool is_object);
  void begin(Frame frame, Slot& slot, const Mark& bracket);
  bool close();
  bool close_skipped(const OpenContainer& top);
  bool scalar(Value value);
  bool deliver(Value value);
  bool deliver_to_document(OpenContainer& top, Value value);
  std::expected<BodyResult, ParseError> chosen_result(Slot slot);

  Input& input_;
  const ParseOptions& options_;
  std::vector<OpenContainer> stack_;
  std::array<Body, 3> bodies_;
  std::map<std::string, std::string> metadata_;  // the "metadata" object
  std::optional<ParseError> error_;
};

bool LogHandler::open(bool is_object) {
  const std::size_t offset = literal_start(1);
  if (stack_.size() >= kMaxJsonDepth) {
    return fatal(input_.error_at(ParseError::Kind::BadJson, offset,
                                 "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels"));
  }
  const Frame frame = child_frame(is_object);
  if (error_) return false;
  Slot slot = stack_.empty() ? Slot::Document : stack_.back().slot;
  const Mark bracket = mark(offset);
  begin(frame, slot, bracket);
  stack_.push_back(OpenContainer{frame, slot, {}, bracket, is_object});
  return true;
}

// Sets up the reader of a container that opens as `frame`.
void LogHandler::begin(Frame frame, Slot& slot, const Mark& bracket) {
  if (!stack_.empty() && (frame == Frame::Rows || frame == Frame::Columns)) {
    slot = stack_.back().key == "samples" ? Slot::Samples : Slot::Data;
    body(slot) = Body{};
    body(slot).present = true;
  }
  if (frame == Frame::Rows) body(slot).rows.emplace(input_, options_);
  if (frame == Frame::Columns || frame == Frame::Document) body(slot).columns.emplace(input_);
  if (frame == Frame::Row) body(slot).rows->begin_row();
  if (frame == Frame::Column) body(slot).columns->begin_column(stack_.back().key, bracket);
  if (frame == Frame::Skip && stack_.back().frame != Frame::Skip) {
    // Metadata keep a container's whole text; anywhere else a message only quotes it.
    const Frame parent = stack_.back().frame;
    const bool metadata = parent == Frame::Document || parent == Frame::Metadata || parent == Frame::Columns;
    input_.capture(bracket.offset, metadata ? std::numeric_limits<std::size_t>::max() : kQuotedTextBytes);
  }
}

// The role of a container opening inside the current top container.
Frame LogHandler::child_frame(bool is_object) {
  if (stack_.empty()) return is_object ? Frame::Document : Frame::Rows;
  const OpenContainer& top = stack_.back();
  switch (top.frame) {
    case Frame::Document:
      if (top.key == "metadata") {
        if (!is_object)
          fatal(input_.place(make_error(ParseError::Kind::BadJson, "\"metadata\" must be an object"),
                             mark(literal_start(1))));
        return Frame::Metadata;
      }
      if (top.key == "samples" || top.key == "data")
        return is_object ? Frame::Columns : Frame::Rows;
      return is_object ? Frame::Skip : Frame::Column;
    case Frame::Columns:
      return is_object ? Frame::Skip : Frame::Column;
    case Frame::Rows:
      return is_object && !body(top.slot).rows->error().has_value() ? Frame::Row : Frame::Skip;
    case Frame::Metadata:
    case Frame::Row:
    case Frame::Column:
    case Frame::Skip:
      break;
  }
  return Frame::Skip;
}

bool LogHandler::close() {
  const OpenContainer top = std::move(stack_.back());
  stack_.pop_back();
  switch (top.frame) {
    case Frame::Row:
      body(top.slot).rows->end_row(top.mark);
      return keep_going(top.slot);
    case Frame::Rows:
      body(top.slot).rows->end(top.mark);
      return keep_going(top.slot);
    case Frame::Skip:
      return close_skipped(top);
    case Frame::Document:
    case Frame::Metadata:
    case Frame::Columns:
    case Frame::Column:
      break;
  }
  return true;
}

// A skipped container is one value, its JSON text, for the container around it.
bool LogHandler::close_skipped(const OpenContainer& top) {
  if (!stack_.empty() && stack_.back().frame == Frame::Skip) return true;
  return deliver(
      Value{Value::Type::Other, 0.0, input_.captured(), top.mark, top.object ? "object" : "array"});
}

bool LogHandler::scalar(Value value) {
  if (stack_.empty()) {
    return fatal(input_.place(
        make_error(ParseError::Kind::BadJson,
                   "expected an array of samples or an object of columns, found " + std::string(value.kind)),
        value.mark));
  }
  return deliver(std::move(value));
}

// A complete value (scalar, or a skipped container as text) for the top container.
bool LogHandler::deliver(Value value) {
  OpenContainer& top = stack_.back();
  Body& target = body(top.slot);
  switch (top.frame) {
    case Frame::Document:
      return deliver_to_document(top, std::move(value));
    case Frame::Metadata:
      metadata_[top.key] = metadata_text(value);
      return true;
    case Frame::Rows:
      target.rows->not_an_object(value);
      return keep_going(top.slot);
    case Frame::Row:
      target.rows->value(top.key, std::move(value));
      return keep_going(top.slot);
    case Frame::Columns:
      target.columns->metadata(top.key, value);
      return true;
    case Frame::Column:
      target.columns->value(std::move(value));
      return true;
    case Frame::Skip:
      return true;
  }
  return true;
}

bool LogHandler::deliver_to_document(OpenContainer& top, Value value) {
  if (top.key == "metadata") {
    return fatal(
        input_.place(make_error(ParseError::Kind::BadJson, "\"metadata\" must be an object"), value.mark));
  }
  if (top.key == "samples" || top.key == "data") {
    Body& member = body(top.key == "samples" ? Slot::Samples : Slot::Data);
    member = Body{};
    member.present = true;
    member.found = value.kind;
    member.found_mark = value.mark;
    return true;
  }
  body(Slot::Document).columns->metadata(top.key, value);
  return true;
}

bool LogHandler::parse_error(std::size_t position, const std::string& last_token,
                             const nlohmann::detail::exception& error) {
  if (error.id == kNumberOverflowId) {
    std::string key;
    if (!stack_.empty())
      key = stack_.back().frame == Frame::Column && stack_.size() > 1
                ? stack_[stack_.size() - 2].key
                : stack_.back().key;
    return fatal(input_.error_at(ParseError::Kind::NonFinite, token_start(last_token),
                                 "number " + quote_input(last_token) + " is outside the range of a double" +
                                     (key.empty() ? std::string() : " (key \"" + quote_input(key) + "\")"),
                                 key));
  }
  // nlohmann counts characters read, so the offending one is at position - 1.
  const std::size_t read = input_.here() - input_.origin();
  const std::size_t offset = input_.origin() + (position == 0 ? 0 : std::min(position - 1, read));
  std::string detail = error.what();
  const std::size_t colon = detail.find(": ", detail.find("parse error"));
  if (colon != std::string::npos) detail = detail.substr(colon + 2);
  // The last token read may be a whole megabyte-long string: quote only its start.
  const std::string token = "last read: '" + last_token + "'";
  if (const std::size_t at = detail.find(token); at != std::string::npos) {
    detail.replace(at, token.size(), "last read: '" + quote_input(last_token) + "'");
  }
  return fatal(input_.error_at(ParseError::Kind::BadJson, offset, "invalid JSON: " + detail));
}

std::expected<BodyResult, ParseError> LogHandler::chosen_result(Slot slot) {
  Body& chosen = body(slot);
  if (chosen.rows) {
    if (chosen.rows->error()) return std::unexpected(*chosen.rows->error());
    return std::move(chosen.rows->result());
  }
  if (chosen.columns) return chosen.columns->finish(options_);
  return std::unexpected(input_.place(
      make_error(ParseError::Kind::BadJson,
                 "expected an array of samples or an object of columns, found " + std::string(chosen.found)),
      chosen.found_mark));
}

std::expected<ParsedLog, ParseError> LogHandler::finish() {
  if (error_) return std::unexpected(std::move(*error_));
  const Slot slot = body(Slot::Samples).present ? Slot::Samples
                    : body(Slot::Data).present  ? Slot::Data
                                                : Slot::Document;
  auto result = chosen_result(slot);
  if (!result) return std::unexpected(std::move(result.error()));
  ParsedLog log;
  log.format = LogFormat::Json;
  log.samples = std::move(result->samples);
  log.source_columns = std::move(result->source_columns);
  log.unit = std::move(result->unit);
  log.warnings = std::move(result->warnings);
  log.metadata = std::move(metadata_);
  for (auto& [key, value] : result->metadata) log.metadata[key] = std::move(value);
  guess_clock(log, result->bindings, log.source_columns);
  finish_swing_table(log, result->bindings, log.source_columns);
  return log;
}

void apply_metadata_unit(ParsedLog& log) {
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
}

// The SAX pass over the input; a reader failure, or a bad byte held back at
// the window's edge when the pass stopped early, comes before what it found.
std::expected<ParsedLog, ParseError> read_log(Input& input, const ParseOptions& options) {
  LogHandler handler(input, options);
  std::istream stream(&input);
  const bool complete = json::sax_parse(stream, &handler);
  if (input.failure()) return std::unexpected(*input.failure());
  std::expected<ParsedLog, ParseError> log = handler.finish();
  if (!log || !complete) {
    if (auto settled = input.settle(); !settled) return std::unexpected(std::move(settled.error()));
  }
  if (log && !complete) {
    return std::unexpected(make_error(ParseError::Kind::BadJson, "the JSON reader stopped without a reason"));
  }
  return log;
}

}  // namespace

std::expected<ParsedLog, ParseError> parse_json(ChunkReader& reader, const ParseOptions& options) {
  Input input(reader);
  std::expected<ParsedLog, ParseError> log = read_log(input, options);
  reader.consume(reader.available().size());
  if (!log) return log;
  apply_metadata_unit(*log);
  if (auto counted = check_sample_count(log->samples, options); !counted) {
    return std::unexpected(std::move(counted.error()));
  }
  return log;
}

}  // namespace swinglab::ingest::detail
