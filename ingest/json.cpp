// JSON logs: an array of sample objects, or columns {"mx": [...], ...},
// either optionally wrapped as {"metadata": {...}, "samples": ...}.
// Read with nlohmann's SAX interface: no DOM is built, nothing recurses per
// nesting level, and memory follows the samples kept, not the file.
#include "ingest/detail.hpp"

#include <nlohmann/json.hpp>

#include <algorithm>
#include <array>
#include <cmath>
#include <iterator>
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

// A char iterator that counts what the parser has read, so that every event
// knows its byte offset without nlohmann exposing one.
class CountingIterator {
 public:
  using iterator_category = std::input_iterator_tag;
  using value_type = char;
  using difference_type = std::ptrdiff_t;
  using pointer = const char*;
  using reference = const char&;

  CountingIterator(const char* position, std::size_t* consumed)
      : position_(position), consumed_(consumed) {}
  reference operator*() const { return *position_; }
  CountingIterator& operator++() {
    ++position_;
    ++*consumed_;
    return *this;
  }
  CountingIterator operator++(int) {
    CountingIterator before = *this;
    ++*this;
    return before;
  }
  bool operator==(const CountingIterator& other) const { return position_ == other.position_; }

 private:
  const char* position_;
  std::size_t* consumed_;
};

// One JSON value as a reader sees it: scalars decoded, containers as raw text.
struct Value {
  enum class Type { Number, String, Other };
  Type type = Type::Other;
  double number = 0.0;
  std::string text;            // a number's or container's JSON text, a string's content
  std::size_t offset = 0;      // first byte of the value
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

// The error at `offset`: its fields and, like every ParseError message, the
// message itself name the line and column.
ParseError placed(ParseError error, std::string_view bytes, std::size_t offset) {
  set_position(error, bytes, offset);
  error.message = position_text(TextPosition{error.line, error.column}) + ": " + error.message;
  return error;
}

// A JSON number, or a string holding one (some loggers quote numbers), times
// the column's scale; the result must stay finite.
std::expected<double, ParseError> sample_value(const Value& value, std::string_view bytes,
                                               std::size_t index, std::string_view key,
                                               const ColumnBinding& binding) {
  double number = value.number;
  NumberStatus status =
      value.type == Value::Type::Number ? NumberStatus::Ok : NumberStatus::NotANumber;
  if (value.type == Value::Type::String) status = parse_number(value.text, number);
  if (status == NumberStatus::NonFinite) {
    return std::unexpected(
        placed(make_error(ParseError::Kind::NonFinite,
                          where(index, key) + ": " + shown(value) + " is not a finite number", 0, 0,
                          std::string(key)),
               bytes, value.offset));
  }
  if (status != NumberStatus::Ok) {
    return std::unexpected(
        placed(make_error(ParseError::Kind::NotANumber,
                          where(index, key) + ": " + shown(value) + " is not a number", 0, 0,
                          std::string(key)),
               bytes, value.offset));
  }
  const double scaled = number * binding.scale;
  if (!std::isfinite(scaled)) {
    return std::unexpected(
        placed(make_error(ParseError::Kind::NonFinite,
                          where(index, key) + ": " + shown(value) +
                              " is outside the range of a double after unit conversion (x " +
                              format_double(binding.scale) + ")",
                          0, 0, std::string(key)),
               bytes, value.offset));
  }
  return scaled;
}

struct TimeCheck {
  bool started = false;
  double previous = 0.0;
  std::size_t previous_index = 0;
};

// Refuses a time below the previous one; the caller places the error, since
// only it knows (or can find) where the value stands.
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
  RowsReader(std::string_view bytes, const ParseOptions& options)
      : bytes_(bytes), options_(&options) {}

  void begin_row() { in_row_ = true; }
  void not_an_object(const Value& value) {
    fail(
        placed(make_error(ParseError::Kind::BadJson,
                          index_ == 0 ? "samples[0] is not an object of channel values"
                                      : "samples[" + std::to_string(index_) + "] is not an object"),
               bytes_, value.offset));
  }
  void value(const std::string& key, Value value) {
    if (error_) return;
    if (!bound_) {
      first_row_.emplace_back(key, std::move(value));
      return;
    }
    take(key, value);
  }
  // `offset` is the row's opening brace, where a missing key is reported.
  void end_row(std::size_t offset) {
    in_row_ = false;
    if (error_) return;
    if (!bound_ && !bind()) return;
    finish_row(offset);
    ++index_;
  }
  void end(std::size_t offset) {
    if (!error_ && index_ == 0) {
      fail(placed(make_error(ParseError::Kind::Empty, "no samples in the JSON array"), bytes_,
                  offset));
    }
  }
  bool in_row() const { return in_row_; }
  const std::optional<ParseError>& error() const { return error_; }
  BodyResult& result() { return result_; }

 private:
  struct Cell {
    double value = 0.0;
    std::size_t offset = 0;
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
    auto number = sample_value(value, bytes_, index_, key, bindings_[k]);
    if (!number) {
      fail(std::move(number.error()));
      return;
    }
    cells_[cell_of_[k]] = Cell{*number, value.offset, true};
  }

  void finish_row(std::size_t row_offset) {
    if (error_) return;
    for (std::size_t k : bound_keys_) {
      Cell& cell = cells_[cell_of_[k]];
      const std::string& key = result_.source_columns[k];
      if (!cell.seen) {
        fail(placed(make_error(ParseError::Kind::RaggedRow,
                               "samples[" + std::to_string(index_) + "]: key \"" + quote_input(key) +
                                   "\" missing (present in samples[0])",
                               0, 0, key),
                    bytes_, row_offset));
        return;
      }
      const Channel channel = *bindings_[k].channel;
      if (channel == Channel::t) {
        if (auto ok = check_time(time_, cell.value, index_, key); !ok) {
          fail(placed(std::move(ok.error()), bytes_, cell.offset));
          return;
        }
      }
      result_.samples[channel].push_back(cell.value);
      cell.seen = false;
    }
  }

  std::string_view bytes_;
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

// Byte offset of element `index` of the JSON array opening at bytes[open]:
// found again only when an error needs it, so columns keep no offsets.
std::size_t element_offset(std::string_view bytes, std::size_t open, std::size_t index) {
  std::size_t depth = 0;
  std::size_t commas = 0;
  bool in_string = false;
  for (std::size_t pos = open + 1; pos < bytes.size(); ++pos) {
    const char c = bytes[pos];
    if (in_string) {
      if (c == '\\') ++pos;
      if (c == '"') in_string = false;
      continue;
    }
    if (commas == index && c != ' ' && c != '\t' && c != '\r' && c != '\n') return pos;
    if (c == '"') in_string = true;
    if (c == '[' || c == '{') ++depth;
    if ((c == ']' || c == '}') && depth-- == 0) break;
    if (c == ',' && depth == 0) ++commas;
  }
  return open;
}

// An object of columns: every array member is a column, any other member is
// metadata. Values are kept as doubles until the object is chosen as the samples.
class ColumnsReader {
 public:
  void begin_column(std::string key, std::size_t offset) {
    columns_.push_back(Column{std::move(key), offset, {}, 0, std::nullopt});
  }
  void value(std::string_view bytes, Value value) {
    Column& column = columns_.back();
    const std::size_t index = column.count++;
    if (column.bad) return;
    if (value.type == Value::Type::Number) {
      column.values.push_back(value.number);
      return;
    }
    double number = 0.0;
    if (value.type == Value::Type::String && parse_number(value.text, number) == NumberStatus::Ok) {
      column.values.push_back(number);
      return;
    }
    // Checked against the binding at the end: an unused column may hold text.
    auto refused = sample_value(value, bytes, index, column.name, ColumnBinding{});
    if (!refused) column.bad = std::move(refused.error());
  }
  void metadata(const std::string& key, const Value& value) {
    if (key != "metadata") result_.metadata[key] = metadata_text(value);
  }
  std::expected<BodyResult, ParseError> finish(std::string_view bytes, const ParseOptions& options);

 private:
  struct Column {
    std::string name;
    std::size_t open = 0;  // offset of '['
    std::vector<double> values;
    std::size_t count = 0;  // elements, also after the first bad one
    std::optional<ParseError> bad;
  };
  std::expected<void, ParseError> check_lengths(const std::vector<ColumnBinding>& bindings);
  std::expected<void, ParseError> store(std::string_view bytes, Column& column,
                                        const ColumnBinding& binding);

  std::vector<Column> columns_;
  BodyResult result_;
};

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

std::expected<void, ParseError> ColumnsReader::store(std::string_view bytes, Column& column,
                                                     const ColumnBinding& binding) {
  std::vector<double>& target = result_.samples[*binding.channel];
  target.reserve(column.values.size());
  TimeCheck time;
  for (std::size_t i = 0; i < column.values.size(); ++i) {
    const double value = column.values[i] * binding.scale;
    if (!std::isfinite(value)) {
      return std::unexpected(
          placed(make_error(ParseError::Kind::NonFinite,
                            where(i, column.name) + ": " + format_double(column.values[i]) +
                                " is outside the range of a double after unit conversion (x " +
                                format_double(binding.scale) + ")",
                            0, 0, column.name),
                 bytes, element_offset(bytes, column.open, i)));
    }
    if (*binding.channel == Channel::t) {
      if (auto ok = check_time(time, value, i, column.name); !ok) {
        return std::unexpected(
            placed(std::move(ok.error()), bytes, element_offset(bytes, column.open, i)));
      }
    }
    target.push_back(value);
  }
  if (column.bad) return std::unexpected(std::move(*column.bad));
  column.values = {};
  return {};
}

std::expected<BodyResult, ParseError> ColumnsReader::finish(std::string_view bytes,
                                                            const ParseOptions& options) {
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
    if (auto stored = store(bytes, columns_[k], (*bound)[k]); !stored)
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
  std::size_t found_offset = 0;  // where that member's value starts
  bool present = false;
};

enum class Slot : std::size_t { Document, Samples, Data };

// What an open container is to the reader.
enum class Frame { Document, Metadata, Rows, Row, Columns, Column, Skip };

struct OpenContainer {
  Frame frame;
  Slot slot = Slot::Document;
  std::string key;         // last key read, in an object
  std::size_t offset = 0;  // of the opening bracket
};

// The SAX handler: a stack of open containers (bounded by kMaxJsonDepth), each
// event routed to the reader of the container it belongs to.
class LogHandler {
 public:
  LogHandler(std::string_view bytes, const ParseOptions& options, const std::size_t& consumed)
      : bytes_(bytes), options_(options), consumed_(consumed) {}

  bool null() { return scalar(Value{Value::Type::Other, 0.0, "null", literal_start(4), "null"}); }
  bool boolean(bool value) {
    const std::size_t length = value ? 4 : 5;
    return scalar(
        Value{Value::Type::Other, 0.0, value ? "true" : "false", literal_start(length), "boolean"});
  }
  bool number_integer(json::number_integer_t value) {
    return integer(std::to_string(value), static_cast<double>(value));
  }
  bool number_unsigned(json::number_unsigned_t value) {
    return integer(std::to_string(value), static_cast<double>(value));
  }
  bool number_float(json::number_float_t value, const json::string_t& text) {
    return scalar(Value{Value::Type::Number, value, text, token_start(text), "number"});
  }
  bool string(json::string_t& text) {
    const std::size_t start = string_start();
    return scalar(Value{Value::Type::String, 0.0, std::move(text), start, "string"});
  }
  bool binary(json::binary_t& /*unused*/) {
    return fatal(
        error_at(ParseError::Kind::BadJson, bytes_, here(), "binary values are not JSON text"));
  }
  bool key(json::string_t& text) {
    stack_.back().key = std::move(text);
    return true;
  }
  bool start_object(std::size_t /*unknown*/) { return open(true); }
  bool start_array(std::size_t /*unknown*/) { return open(false); }
  bool end_object() { return close(); }
  bool end_array() { return close(); }
  bool parse_error(std::size_t position, const std::string& last_token,
                   const nlohmann::detail::exception& error);

  std::expected<ParsedLog, ParseError> finish();

 private:
  std::size_t here() const { return std::min(consumed_, bytes_.size()); }
  std::size_t literal_start(std::size_t length) const {
    return here() >= length ? here() - length : 0;
  }
  // A number's text ends at the last byte read or one before it (the lexer's lookahead).
  std::size_t token_start(std::string_view token) const {
    const std::size_t end = here();
    const std::size_t found =
        end >= token.size() ? bytes_.rfind(token, end - token.size()) : std::string_view::npos;
    return found == std::string_view::npos ? literal_start(1) : found;
  }
  // The closing quote is the last byte read; the opening one is the previous unescaped quote.
  std::size_t string_start() const {
    std::size_t pos = literal_start(1);
    while (pos > 0) {
      --pos;
      if (bytes_[pos] != '"') continue;
      std::size_t backslashes = 0;
      while (pos > backslashes && bytes_[pos - backslashes - 1] == '\\') ++backslashes;
      if (backslashes % 2 == 0) return pos;
    }
    return 0;
  }
  bool integer(std::string text, double value) {
    const std::size_t start = token_start(text);
    return scalar(Value{Value::Type::Number, value, std::move(text), start, "number"});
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
  bool close();
  bool scalar(Value value);
  bool deliver(Value value);
  bool deliver_to_document(OpenContainer& top, Value value);
  std::expected<BodyResult, ParseError> chosen_result(Slot slot);

  std::string_view bytes_;
  const ParseOptions& options_;
  const std::size_t& consumed_;
  std::vector<OpenContainer> stack_;
  std::array<Body, 3> bodies_;
  std::map<std::string, std::string> metadata_;  // the "metadata" object
  std::optional<ParseError> error_;
};

bool LogHandler::open(bool is_object) {
  const std::size_t offset = literal_start(1);
  if (stack_.size() >= kMaxJsonDepth) {
    return fatal(error_at(ParseError::Kind::BadJson, bytes_, offset,
                          "JSON nested deeper than " + std::to_string(kMaxJsonDepth) + " levels"));
  }
  const Frame frame = child_frame(is_object);
  if (error_) return false;
  Slot slot = stack_.empty() ? Slot::Document : stack_.back().slot;
  if (!stack_.empty() && (frame == Frame::Rows || frame == Frame::Columns)) {
    const std::string& key = stack_.back().key;
    slot = key == "samples" ? Slot::Samples : Slot::Data;
    body(slot) = Body{};
    body(slot).present = true;
  }
  if (frame == Frame::Rows) body(slot).rows.emplace(bytes_, options_);
  if (frame == Frame::Columns || frame == Frame::Document) body(slot).columns.emplace();
  if (frame == Frame::Row) body(slot).rows->begin_row();
  if (frame == Frame::Column) body(slot).columns->begin_column(stack_.back().key, offset);
  stack_.push_back(OpenContainer{frame, slot, {}, offset});
  return true;
}

// The role of a container opening inside the current top container.
Frame LogHandler::child_frame(bool is_object) {
  if (stack_.empty()) return is_object ? Frame::Document : Frame::Rows;
  const OpenContainer& top = stack_.back();
  switch (top.frame) {
    case Frame::Document:
      if (top.key == "metadata") {
        if (!is_object)
          fatal(placed(make_error(ParseError::Kind::BadJson, "\"metadata\" must be an object"), bytes_,
                       here() == 0 ? 0 : here() - 1));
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
      body(top.slot).rows->end_row(top.offset);
      return keep_going(top.slot);
    case Frame::Rows:
      body(top.slot).rows->end(top.offset);
      return keep_going(top.slot);
    case Frame::Skip: {
      if (!stack_.empty() && stack_.back().frame == Frame::Skip) return true;
      const bool object = bytes_[top.offset] == '{';
      std::string text(bytes_.substr(top.offset, here() - top.offset));
      return deliver(
          Value{Value::Type::Other, 0.0, std::move(text), top.offset, object ? "object" : "array"});
    }
    case Frame::Document:
    case Frame::Metadata:
    case Frame::Columns:
    case Frame::Column:
      break;
  }
  return true;
}

bool LogHandler::scalar(Value value) {
  if (stack_.empty()) {
    return fatal(placed(
        make_error(ParseError::Kind::BadJson,
                   "expected an array of samples or an object of columns, found " + std::string(value.kind)),
        bytes_, value.offset));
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
      target.columns->value(bytes_, std::move(value));
      return true;
    case Frame::Skip:
      return true;
  }
  return true;
}

bool LogHandler::deliver_to_document(OpenContainer& top, Value value) {
  if (top.key == "metadata") {
    return fatal(
        placed(make_error(ParseError::Kind::BadJson, "\"metadata\" must be an object"), bytes_, value.offset));
  }
  if (top.key == "samples" || top.key == "data") {
    Body& member = body(top.key == "samples" ? Slot::Samples : Slot::Data);
    member = Body{};
    member.present = true;
    member.found = value.kind;
    member.found_offset = value.offset;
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
    return fatal(error_at(ParseError::Kind::NonFinite, bytes_, token_start(last_token),
                          "number " + quote_input(last_token) +
                              " is outside the range of a double" +
                              (key.empty() ? std::string() : " (key \"" + quote_input(key) + "\")"),
                          key));
  }
  // nlohmann counts characters read, so the offending one is at position - 1.
  const std::size_t offset = position == 0 ? 0 : std::min(position - 1, bytes_.size());
  std::string detail = error.what();
  const std::size_t colon = detail.find(": ", detail.find("parse error"));
  if (colon != std::string::npos) detail = detail.substr(colon + 2);
  // The last token read may be a whole megabyte-long string: quote only its start.
  const std::string token = "last read: '" + last_token + "'";
  if (const std::size_t at = detail.find(token); at != std::string::npos) {
    detail.replace(at, token.size(), "last read: '" + quote_input(last_token) + "'");
  }
  return fatal(error_at(ParseError::Kind::BadJson, bytes_, offset, "invalid JSON: " + detail));
}

std::expected<BodyResult, ParseError> LogHandler::chosen_result(Slot slot) {
  Body& chosen = body(slot);
  if (chosen.rows) {
    if (chosen.rows->error()) return std::unexpected(*chosen.rows->error());
    return std::move(chosen.rows->result());
  }
  if (chosen.columns) return chosen.columns->finish(bytes_, options_);
  return std::unexpected(placed(
      make_error(ParseError::Kind::BadJson,
                 "expected an array of samples or an object of columns, found " + std::string(chosen.found)),
      bytes_, chosen.found_offset));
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

}  // namespace

std::expected<ParsedLog, ParseError> parse_json(std::string_view bytes,
                                                const ParseOptions& options) {
  std::size_t consumed = 0;
  LogHandler handler(bytes, options, consumed);
  const CountingIterator first(bytes.data(), &consumed);
  const CountingIterator last(bytes.data() + bytes.size(), &consumed);
  const bool complete = json::sax_parse(first, last, &handler);
  std::expected<ParsedLog, ParseError> log = handler.finish();
  if (!log) return log;
  if (!complete) {
    return std::unexpected(
        make_error(ParseError::Kind::BadJson, "the JSON reader stopped without a reason"));
  }
  apply_metadata_unit(*log);
  if (auto counted = check_sample_count(log->samples, options); !counted) {
    return std::unexpected(std::move(counted.error()));
  }
  return log;
}

}  // namespace swinglab::ingest::detail
