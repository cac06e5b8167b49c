// PX4 ULog (.ulg), per the PX4 ULog file format: a 16-byte header ("ULog",
// 0x01 0x12 0x35, version, start time in µs), then messages of a 3-byte header
// (uint16 size, uint8 type) and size bytes. The definitions (B flag bits, F
// format, I/M info, P/Q parameters) describe the topics; the data section
// subscribes to them (A), carries their samples (D) and log text (L, C), sync
// markers (S), dropouts (O) and unsubscriptions (R). Little-endian throughout.
#include "ingest/detail.hpp"
#include "ingest/reader.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <map>
#include <numbers>
#include <set>
#include <unordered_map>
#include <utility>

namespace swinglab::ingest::detail {
namespace {

constexpr std::string_view kMagic = "ULog\x01\x12\x35";
constexpr std::size_t kHeaderSize = 16;
constexpr std::size_t kMessageHeader = 3;
// PX4's marker for "no sample yet" in a *_timestamp_relative field.
constexpr std::int64_t kRelativeTimestampInvalid = 0x7FFFFFFF;
constexpr double kDegreesPerRadian = 180.0 / std::numbers::pi;
// Nested formats deeper than this are refused: a hostile file could recurse.
constexpr int kMaxNesting = 8;
// Info values longer than this are not kept as metadata.
constexpr std::size_t kMaxInfoValue = 256;

// The topics read; everything else is skipped without decoding.
const std::set<std::string, std::less<>> kWantedTopics = {
    "sensor_mag", "vehicle_magnetometer", "sensor_combined", "vehicle_attitude", "sensor_accel",
    "sensor_gyro"};

enum class Scalar { I8, U8, I16, U16, I32, U32, I64, U64, F32, F64, Bool, Char };

std::optional<std::pair<Scalar, std::size_t>> scalar_type(std::string_view name) {
  static const std::map<std::string_view, std::pair<Scalar, std::size_t>> kTypes = {
      {"int8_t", {Scalar::I8, 1}},     {"uint8_t", {Scalar::U8, 1}},   {"int16_t", {Scalar::I16, 2}},
      {"uint16_t", {Scalar::U16, 2}},  {"int32_t", {Scalar::I32, 4}},  {"uint32_t", {Scalar::U32, 4}},
      {"int64_t", {Scalar::I64, 8}},   {"uint64_t", {Scalar::U64, 8}}, {"float", {Scalar::F32, 4}},
      {"double", {Scalar::F64, 8}},    {"bool", {Scalar::Bool, 1}},    {"char", {Scalar::Char, 1}}};
  const auto found = kTypes.find(name);
  if (found == kTypes.end()) return std::nullopt;
  return found->second;
}

template <typename T>
T read_le(const char* data) {
  T value;
  std::memcpy(&value, data, sizeof(T));
  return value;
}

double read_scalar(Scalar type, const char* data) {
  switch (type) {
    case Scalar::I8: return read_le<std::int8_t>(data);
    case Scalar::U8: return read_le<std::uint8_t>(data);
    case Scalar::Bool: return read_le<std::uint8_t>(data);
    case Scalar::Char: return read_le<std::uint8_t>(data);
    case Scalar::I16: return read_le<std::int16_t>(data);
    case Scalar::U16: return read_le<std::uint16_t>(data);
    case Scalar::I32: return read_le<std::int32_t>(data);
    case Scalar::U32: return read_le<std::uint32_t>(data);
    case Scalar::I64: return static_cast<double>(read_le<std::int64_t>(data));
    case Scalar::U64: return static_cast<double>(read_le<std::uint64_t>(data));
    case Scalar::F32: return read_le<float>(data);
    case Scalar::F64: return read_le<double>(data);
  }
  return 0.0;
}

// One field of a format as written: "float[3] magnetometer_ga".
struct FieldDef {
  std::string type;  // scalar or nested format name
  std::size_t count = 1;
  bool array = false;
  std::string name;
};

struct FormatDef {
  std::vector<FieldDef> fields;
};

// A scalar at a fixed offset of a flattened topic: "magnetometer_ga[0]".
struct FlatField {
  std::string name;
  Scalar type;
  std::size_t offset;
};

struct Layout {
  std::vector<FlatField> fields;
  std::size_t size = 0;            // the whole message
  std::size_t size_unpadded = 0;   // without trailing padding (which writers may leave out)
};

struct Subscription {
  std::string topic;
  std::uint8_t multi_id = 0;
  const Layout* layout = nullptr;
  bool wanted = false;
};

// Decoded samples of one (topic, instance): one vector per flattened field.
struct Series {
  std::vector<std::string> names;
  std::vector<std::vector<double>> columns;
  std::vector<std::size_t> offsets;  // byte offset of each sample's message, for refusals

  const std::vector<double>* column(std::string_view name) const {
    for (std::size_t i = 0; i < names.size(); ++i) {
      if (names[i] == name) return &columns[i];
    }
    return nullptr;
  }
};

ParseError ulog_error(std::size_t offset, const std::string& message) {
  ParseError error = make_error(ParseError::Kind::BadULog,
                                "byte " + std::to_string(offset) + ": " + message);
  error.byte_offset = offset;
  return error;
}

std::string_view message_name(char type) {
  switch (type) {
    case 'B': return "flag bits (B)";
    case 'F': return "format (F)";
    case 'I': return "info (I)";
    case 'M': return "multi info (M)";
    case 'P': return "parameter (P)";
    case 'Q': return "default parameter (Q)";
    case 'A': return "subscription (A)";
    case 'R': return "unsubscription (R)";
    case 'D': return "data (D)";
    case 'L': return "logging (L)";
    case 'C': return "tagged logging (C)";
    case 'S': return "sync (S)";
    case 'O': return "dropout (O)";
    default: return "message";
  }
}

// A topic that carries the magnetometer: its x, y, z fields and the field
// that its time is relative to "timestamp" by (empty: none).
struct MagSource {
  std::string topic;
  std::array<std::string, 3> fields;
  std::string relative;
};

// The magnetometer topic read, its instances in the log and the one chosen.
struct MagChoice {
  const MagSource* source = nullptr;
  std::vector<std::uint8_t> instances;
  std::uint8_t instance = 0;
};

class ULogReader {
 public:
  ULogReader(ChunkReader& reader, const ParseOptions& options) : reader_(reader), options_(options) {}

  std::expected<ParsedLog, ParseError> run();

 private:
  std::expected<void, ParseError> read_header();
  std::expected<void, ParseError> read_messages();
  std::expected<void, ParseError> read_message(std::size_t offset, char type, std::string_view body);
  std::expected<void, ParseError> read_format(std::size_t offset, std::string_view body);
  std::expected<void, ParseError> read_info(std::size_t offset, std::string_view body, bool multi);
  std::expected<void, ParseError> read_subscription(std::size_t offset, std::string_view body);
  std::expected<void, ParseError> read_data(std::size_t offset, std::string_view body);
  std::expected<const Layout*, ParseError> layout_of(const std::string& format, std::size_t offset,
                                                      int depth);
  std::expected<ParsedLog, ParseError> assemble();
  std::expected<MagChoice, ParseError> choose_magnetometer() const;
  std::expected<NamedTable, ParseError> magnetometer_table(const MagChoice& choice, const Series& mag,
                                                           std::vector<ParseWarning>& warnings) const;
  void add_attitude(NamedTable& table, const std::vector<double>& t, std::vector<ParseWarning>& warnings) const;
  void add_motion(NamedTable& table, const std::vector<double>& t, std::uint8_t instance) const;

  // Bodies are views into the reader's window, valid only while their
  // message is read: everything kept is copied out of them.
  ChunkReader& reader_;
  const ParseOptions& options_;
  std::map<std::string, FormatDef, std::less<>> formats_;
  std::map<std::string, Layout, std::less<>> layouts_;
  std::unordered_map<std::uint16_t, Subscription> subscriptions_;
  std::map<std::pair<std::string, std::uint8_t>, Series> series_;
  std::map<std::string, std::string> metadata_;
  std::vector<ParseWarning> warnings_;
  std::size_t dropouts_ = 0;
  double dropout_ms_ = 0.0;
};

std::expected<void, ParseError> ULogReader::read_format(std::size_t offset, std::string_view body) {
  const std::size_t colon = body.find(':');
  if (colon == std::string_view::npos || colon == 0) {
    return std::unexpected(ulog_error(offset, "format message without \"name:\""));
  }
  const std::string name(body.substr(0, colon));
  FormatDef format;
  std::string_view rest = body.substr(colon + 1);
  while (!rest.empty()) {
    const std::size_t semicolon = rest.find(';');
    const std::string_view field = trim(rest.substr(0, semicolon));
    rest = semicolon == std::string_view::npos ? std::string_view() : rest.substr(semicolon + 1);
    if (field.empty()) continue;
    const std::size_t space = field.rfind(' ');
    if (space == std::string_view::npos || space == 0) {
      return std::unexpected(ulog_error(
          offset, "format \"" + quote_input(name) + "\": field \"" + quote_input(field) + "\" has no type"));
    }
    FieldDef def;
    def.name = std::string(field.substr(space + 1));
    std::string_view type = trim(field.substr(0, space));
    if (const std::size_t bracket = type.find('['); bracket != std::string_view::npos) {
      const std::size_t close = type.find(']', bracket);
      std::size_t count = 0;
      const std::string_view digits =
          close == std::string_view::npos ? std::string_view() : type.substr(bracket + 1, close - bracket - 1);
      for (char c : digits) {
        if (c < '0' || c > '9' || count > 100000) {
          count = 0;
          break;
        }
        count = count * 10 + static_cast<std::size_t>(c - '0');
      }
      if (count == 0 || digits.empty()) {
        return std::unexpected(ulog_error(offset, "format \"" + quote_input(name) + "\": bad array size in \"" +
                                                      quote_input(field) + "\""));
      }
      def.count = count;
      def.array = true;
      type = type.substr(0, bracket);
    }
    def.type = std::string(type);
    format.fields.push_back(std::move(def));
  }
  // Subscriptions point at the layouts: a format is defined once.
  if (!formats_.emplace(name, std::move(format)).second) {
    return std::unexpected(ulog_error(offset, "format \"" + quote_input(name) + "\" is defined twice"));
  }
  return {};
}

std::expected<const Layout*, ParseError> ULogReader::layout_of(const std::string& format_name,
                                                               std::size_t offset, int depth) {
  if (const auto found = layouts_.find(format_name); found != layouts_.end()) return &found->second;
  if (depth > kMaxNesting) {
    return std::unexpected(ulog_error(offset, "format \"" + quote_input(format_name) +
                                                  "\" nests more than " + std::to_string(kMaxNesting) +
                                                  " levels (or refers to itself)"));
  }
  const auto format = formats_.find(format_name);
  if (format == formats_.end()) {
    return std::unexpected(ulog_error(offset, "no format definition for \"" + quote_input(format_name) + "\""));
  }
  Layout layout;
  std::size_t position = 0;
  std::size_t unpadded = 0;
  for (const FieldDef& field : format->second.fields) {
    const bool padding = field.name.starts_with("_padding");
    if (const auto scalar = scalar_type(field.type)) {
      if (!padding && field.type != "char") {
        for (std::size_t i = 0; i < field.count; ++i) {
          std::string name = field.name;
          if (field.array) name += "[" + std::to_string(i) + "]";
          layout.fields.push_back(FlatField{std::move(name), scalar->first, position + i * scalar->second});
        }
      }
      position += scalar->second * field.count;
    } else {
      std::expected<const Layout*, ParseError> nested = layout_of(field.type, offset, depth + 1);
      if (!nested) return std::unexpected(std::move(nested.error()));
      const Layout inner = **nested;  // copied: layouts_ may rehash below
      for (std::size_t i = 0; i < field.count; ++i) {
        const std::string prefix = field.name + (field.array ? "[" + std::to_string(i) + "]" : "") + ".";
        for (const FlatField& flat : inner.fields) {
          layout.fields.push_back(FlatField{prefix + flat.name, flat.type, position + i * inner.size + flat.offset});
        }
      }
      position += inner.size * field.count;
    }
    if (position > (1U << 20)) {
      return std::unexpected(ulog_error(offset, "format \"" + quote_input(format_name) + "\" is larger than 1 MiB"));
    }
    if (!padding) unpadded = position;
  }
  layout.size = position;
  layout.size_unpadded = unpadded;
  return &layouts_.emplace(format_name, std::move(layout)).first->second;
}

std::expected<void, ParseError> ULogReader::read_info(std::size_t offset, std::string_view body, bool multi) {
  if (multi) {
    if (body.empty()) return std::unexpected(ulog_error(offset, "multi info message is empty"));
    body.remove_prefix(1);  // is_continued
  }
  if (body.empty()) return std::unexpected(ulog_error(offset, "info message is empty"));
  const auto key_size = static_cast<std::uint8_t>(body[0]);
  if (1U + key_size > body.size()) {
    return std::unexpected(ulog_error(offset, "info key of " + std::to_string(key_size) +
                                                  " bytes runs past its message"));
  }
  const std::string_view key = body.substr(1, key_size);
  const std::string_view value = body.substr(1U + key_size);
  const std::size_t space = key.find(' ');
  if (space == std::string_view::npos) return {};
  const std::string_view type = key.substr(0, space);
  const std::string name(key.substr(space + 1));
  if (type.starts_with("char[") && value.size() <= kMaxInfoValue && check_utf8(value) &&
      value.find('\0') == std::string_view::npos && !name.empty() && check_utf8(name)) {
    metadata_[name] = std::string(value);
  }
  return {};
}

std::expected<void, ParseError> ULogReader::read_subscription(std::size_t offset, std::string_view body) {
  if (body.size() < 4) return std::unexpected(ulog_error(offset, "subscription message shorter than 4 bytes"));
  Subscription subscription;
  subscription.multi_id = static_cast<std::uint8_t>(body[0]);
  const auto id = read_le<std::uint16_t>(body.data() + 1);
  subscription.topic = std::string(body.substr(3));
  if (!formats_.contains(subscription.topic)) {
    return std::unexpected(ulog_error(offset, "subscription to \"" + quote_input(subscription.topic) +
                                                  "\", which no format message defines"));
  }
  subscription.wanted = kWantedTopics.contains(subscription.topic);
  if (subscription.wanted) {
    std::expected<const Layout*, ParseError> layout = layout_of(subscription.topic, offset, 0);
    if (!layout) return std::unexpected(std::move(layout.error()));
    subscription.layout = *layout;
    Series& series = series_[{subscription.topic, subscription.multi_id}];
    if (series.names.empty()) {
      for (const FlatField& field : subscription.layout->fields) series.names.push_back(field.name);
      series.columns.resize(series.names.size());
    }
    if (series.names.size() != subscription.layout->fields.size()) {
      return std::unexpected(ulog_error(offset, "a second subscription to \"" + quote_input(subscription.topic) +
                                                    "\" instance " + std::to_string(subscription.multi_id) +
                                                    " with another layout"));
    }
  }
  subscriptions_[id] = std::move(subscription);
  return {};
}

std::expected<void, ParseError> ULogReader::read_data(std::size_t offset, std::string_view body) {
  if (body.size() < 2) return std::unexpected(ulog_error(offset, "data message shorter than 2 bytes"));
  const auto id = read_le<std::uint16_t>(body.data());
  const auto found = subscriptions_.find(id);
  if (found == subscriptions_.end()) {
    return std::unexpected(ulog_error(offset, "data message for msg_id " + std::to_string(id) +
                                                  ", to which no subscription (A) refers"));
  }
  const Subscription& subscription = found->second;
  if (!subscription.wanted) return {};
  const std::string_view payload = body.substr(2);
  const Layout& layout = *subscription.layout;
  if (payload.size() < layout.size_unpadded) {
    return std::unexpected(ulog_error(
        offset, "data message of \"" + quote_input(subscription.topic) + "\" holds " +
                    std::to_string(payload.size()) + " bytes; its format needs " +
                    std::to_string(layout.size_unpadded)));
  }
  Series& series = series_[{subscription.topic, subscription.multi_id}];
  for (std::size_t i = 0; i < layout.fields.size(); ++i) {
    const FlatField& field = layout.fields[i];
    double value = 0.0;
    if (field.offset < payload.size()) value = read_scalar(field.type, payload.data() + field.offset);
    series.columns[i].push_back(value);
  }
  series.offsets.push_back(offset);
  return {};
}

std::expected<void, ParseError> ULogReader::read_header() {
  // After the magic: the version byte, then the start time (uint64, µs).
  constexpr std::size_t kVersionAt = 7;
  constexpr std::size_t kStartTimeAt = 8;
  std::expected<std::string_view, ParseError> head = reader_.peek(kHeaderSize);
  if (!head) return std::unexpected(std::move(head.error()));
  const std::string_view bytes = head->substr(0, kHeaderSize);
  if (!bytes.starts_with(kMagic.substr(0, std::min(bytes.size(), kMagic.size())))) {
    return std::unexpected(ulog_error(0, "not a ULog file: it does not start with \"ULog\" 01 12 35"));
  }
  if (bytes.size() < kHeaderSize) {
    return std::unexpected(ulog_error(reader_.offset() + bytes.size(), "the file ends inside the 16-byte ULog header"));
  }
  metadata_["ulog_version"] = std::to_string(static_cast<unsigned>(static_cast<unsigned char>(bytes[kVersionAt])));
  metadata_["ulog_start_us"] = std::to_string(read_le<std::uint64_t>(bytes.data() + kStartTimeAt));
  reader_.consume(kHeaderSize);
  return {};
}

// Each message is read whole into the window (at most 3 + 65535 bytes), handled, then left.
std::expected<void, ParseError> ULogReader::read_messages() {
  for (;;) {
    std::expected<std::string_view, ParseError> head = reader_.peek(kMessageHeader);
    if (!head) return std::unexpected(std::move(head.error()));
    if (head->empty()) return {};
    const std::size_t offset = reader_.offset();
    if (head->size() < kMessageHeader) {
      return std::unexpected(ulog_error(offset, "the file ends inside a message header (" +
                                                    std::to_string(head->size()) + " of 3 bytes)"));
    }
    const std::size_t size = read_le<std::uint16_t>(head->data());
    const char type = (*head)[2];
    std::expected<std::string_view, ParseError> message = reader_.peek(kMessageHeader + size);
    if (!message) return std::unexpected(std::move(message.error()));
    if (message->size() < kMessageHeader + size) {
      return std::unexpected(ulog_error(
          offset, "the file ends inside a " + std::string(message_name(type)) + " message of " +
                      std::to_string(size) + " bytes (" + std::to_string(message->size() - kMessageHeader) +
                      " left): the log is truncated"));
    }
    if (auto read = read_message(offset, type, message->substr(kMessageHeader, size)); !read) return read;
    reader_.consume(kMessageHeader + size);
  }
}

// The flag bits (B): 8 compat bytes, then 8 incompat bytes of which only bit 0
// (appended data) is known; a reader must refuse any other.
std::expected<void, ParseError> check_flag_bits(std::size_t offset, std::string_view body) {
  constexpr std::size_t kIncompatAt = 8;
  constexpr std::size_t kFlagsSize = 16;
  if (body.size() < kFlagsSize) return std::unexpected(ulog_error(offset, "flag bits message shorter than 16 bytes"));
  if ((static_cast<unsigned char>(body[kIncompatAt]) & ~1U) != 0 ||
      std::any_of(body.begin() + kIncompatAt + 1, body.begin() + kFlagsSize, [](char c) { return c != 0; })) {
    return std::unexpected(ulog_error(offset, "the log sets incompatible flag bits this reader does not know"));
  }
  return {};
}

std::expected<void, ParseError> ULogReader::read_message(std::size_t offset, char type, std::string_view body) {
  // R and O start with a uint16 (msg_id, dropout duration in ms).
  constexpr std::size_t kUint16 = 2;
  switch (type) {
    case 'B': return check_flag_bits(offset, body);
    case 'F': return read_format(offset, body);
    case 'I': return read_info(offset, body, false);
    case 'M': return read_info(offset, body, true);
    case 'A': return read_subscription(offset, body);
    case 'R':
      if (body.size() >= kUint16) subscriptions_.erase(read_le<std::uint16_t>(body.data()));
      return {};
    case 'D': return read_data(offset, body);
    case 'O':
      ++dropouts_;
      if (body.size() >= kUint16) dropout_ms_ += read_le<std::uint16_t>(body.data());
      return {};
    default: return {};  // parameters (P, Q), log text (L, C), sync (S), unknown types: skipped, as the spec asks
  }
}

std::expected<ParsedLog, ParseError> ULogReader::run() {
  if (auto header = read_header(); !header) return std::unexpected(std::move(header.error()));
  if (auto messages = read_messages(); !messages) return std::unexpected(std::move(messages.error()));
  return assemble();
}

// Sample times in seconds of a series, from "timestamp" plus a relative field.
std::vector<double> times_of(const Series& series, std::string_view relative) {
  std::vector<double> t;
  const std::vector<double>* stamp = series.column("timestamp");
  if (stamp == nullptr) return t;
  const std::vector<double>* rel = relative.empty() ? nullptr : series.column(relative);
  t.reserve(stamp->size());
  for (std::size_t i = 0; i < stamp->size(); ++i) {
    double us = (*stamp)[i];
    if (rel != nullptr && (*rel)[i] != static_cast<double>(kRelativeTimestampInvalid)) us += (*rel)[i];
    t.push_back(us * 1e-6);
  }
  return t;
}

std::string instance_list(const std::vector<std::uint8_t>& instances) {
  std::string list;
  for (std::uint8_t id : instances) list += (list.empty() ? "" : ", ") + std::to_string(id);
  return list;
}

// The magnetometer: raw sensor_mag first (what a calibration wants), then
// the calibrated vehicle_magnetometer, then sensor_combined; the first
// instance unless options.instance names another.
std::expected<MagChoice, ParseError> ULogReader::choose_magnetometer() const {
  static const std::array<MagSource, 3> kSources = {{
      {"sensor_mag", {"x", "y", "z"}, ""},
      {"vehicle_magnetometer", {"magnetometer_ga[0]", "magnetometer_ga[1]", "magnetometer_ga[2]"}, ""},
      {"sensor_combined", {"magnetometer_ga[0]", "magnetometer_ga[1]", "magnetometer_ga[2]"},
       "magnetometer_timestamp_relative"},
  }};
  MagChoice choice;
  for (const MagSource& source : kSources) {
    choice.instances.clear();
    for (const auto& [key, series] : series_) {
      if (key.first == source.topic && series.column(source.fields[0]) != nullptr &&
          series.column(source.fields[1]) != nullptr && series.column(source.fields[2]) != nullptr &&
          series.column("timestamp") != nullptr && !series.offsets.empty()) {
        choice.instances.push_back(key.second);
      }
    }
    if (!choice.instances.empty()) {
      choice.source = &source;
      break;
    }
  }
  if (choice.source == nullptr) {
    return std::unexpected(make_error(
        ParseError::Kind::MissingColumns,
        "the ULog holds no magnetometer samples: none of sensor_mag, vehicle_magnetometer or "
        "sensor_combined (magnetometer_ga) was logged"));
  }
  choice.instance = choice.instances.front();
  if (options_.instance) {
    const auto wanted = std::find(choice.instances.begin(), choice.instances.end(), *options_.instance);
    if (wanted == choice.instances.end()) {
      return std::unexpected(make_error(ParseError::Kind::MissingColumns,
                                        choice.source->topic + " has no instance " +
                                            std::to_string(*options_.instance) + "; the log has instance(s) " +
                                            instance_list(choice.instances)));
    }
    choice.instance = *wanted;
  }
  return choice;
}

void say_source(const MagChoice& choice, const Series& mag, std::vector<ParseWarning>& warnings) {
  const std::string& topic = choice.source->topic;
  std::string said = "magnetometer from " + topic + " instance " + std::to_string(choice.instance);
  if (const std::vector<double>* device = mag.column("device_id"); device && !device->empty()) {
    said += " (device_id " + format_double((*device)[0]) + ")";
  }
  if (choice.instances.size() > 1) {
    said += "; the log has instances " + instance_list(choice.instances) + ": choose another with instance=N";
  }
  if (topic != "sensor_mag") said += "; PX4 has already applied its own calibration (CAL_MAG*) to these values";
  add_warning(warnings, "ulog_source", said);
}

ParseError sample_error(ParseError::Kind kind, std::size_t offset, const std::string& message) {
  ParseError error = make_error(kind, "byte " + std::to_string(offset) + ": " + message);
  error.byte_offset = offset;
  return error;
}

// t, mx, my, mz: strictly increasing times; a repeated time is the same
// sample again (sensor_combined repeats the last magnetometer value).
std::expected<NamedTable, ParseError> ULogReader::magnetometer_table(const MagChoice& choice, const Series& mag,
                                                                     std::vector<ParseWarning>& warnings) const {
  const std::string& topic = choice.source->topic;
  const std::vector<double> mag_t = times_of(mag, choice.source->relative);
  std::array<const std::vector<double>*, 3> axes{};
  for (std::size_t k = 0; k < 3; ++k) axes[k] = mag.column(choice.source->fields[k]);
  NamedTable table;
  table.names = {"t", "mx", "my", "mz"};
  table.columns.resize(4);
  std::size_t repeated = 0;
  for (std::size_t i = 0; i < mag_t.size(); ++i) {
    if (!table.columns[0].empty()) {
      const double last = table.columns[0].back();
      if (mag_t[i] == last) {
        ++repeated;
        continue;
      }
      if (mag_t[i] < last) {
        return std::unexpected(sample_error(ParseError::Kind::TimeBackwards, mag.offsets[i],
                                            topic + " time goes backwards from " + format_double(last) +
                                                " s to " + format_double(mag_t[i]) + " s"));
      }
    }
    bool finite = std::isfinite(mag_t[i]);
    for (std::size_t k = 0; k < 3; ++k) finite = finite && std::isfinite((*axes[k])[i]);
    if (!finite) {
      return std::unexpected(sample_error(ParseError::Kind::NonFinite, mag.offsets[i],
                                          topic + " sample holds a NaN or infinite value"));
    }
    table.columns[0].push_back(mag_t[i]);
    for (std::size_t k = 0; k < 3; ++k) table.columns[k + 1].push_back((*axes[k])[i]);
  }
  if (repeated > 0) {
    add_warning(warnings, "repeated_samples",
                std::to_string(repeated) + " " + topic +
                    " messages repeat the previous magnetometer sample (same time) and were left out");
  }
  return table;
}

// Attitude from the EKF quaternion (w, x, y, z), at the magnetometer's times.
void ULogReader::add_attitude(NamedTable& table, const std::vector<double>& t,
                              std::vector<ParseWarning>& warnings) const {
  const auto att = series_.find({"vehicle_attitude", 0});
  if (att == series_.end() || att->second.offsets.empty()) return;
  const Series& series = att->second;
  std::array<const std::vector<double>*, 4> q{};
  for (std::size_t k = 0; k < 4; ++k) q[k] = series.column("q[" + std::to_string(k) + "]");
  if (!q[0] || !q[1] || !q[2] || !q[3]) return;
  const std::vector<double> at = times_of(series, "");
  std::vector<double> roll, pitch, yaw;
  for (std::size_t i = 0; i < at.size(); ++i) {
    const double w = (*q[0])[i], x = (*q[1])[i], y = (*q[2])[i], z = (*q[3])[i];
    roll.push_back(std::atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y)) * kDegreesPerRadian);
    pitch.push_back(std::asin(std::clamp(2.0 * (w * y - z * x), -1.0, 1.0)) * kDegreesPerRadian);
    double heading = std::atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z)) * kDegreesPerRadian;
    if (heading < 0.0) heading += 360.0;
    yaw.push_back(heading);
  }
  table.names.insert(table.names.end(), {"pitch", "roll", "yaw"});
  table.columns.push_back(resample(at, pitch, t));
  table.columns.push_back(resample(at, roll, t));
  table.columns.push_back(resample(at, yaw, t, true));
  add_warning(warnings, "ulog_attitude",
              "pitch and roll from vehicle_attitude (EKF quaternion); its yaw is the column \"yaw\", "
              "not used as reference unless mapped (columns=ref:yaw): the EKF fuses this magnetometer");
}

// Accelerometer and gyro: sensor_combined, else sensor_accel / sensor_gyro of
// the magnetometer's instance.
void ULogReader::add_motion(NamedTable& table, const std::vector<double>& t, std::uint8_t instance) const {
  auto add_triplet = [&](const Series& series, const std::string& prefix, std::string_view relative,
                         const std::array<std::string_view, 3>& names) {
    std::array<const std::vector<double>*, 3> columns{};
    for (std::size_t k = 0; k < 3; ++k) {
      columns[k] = series.column(prefix.empty() ? std::string(1, "xyz"[k]) : prefix + "[" + std::to_string(k) + "]");
      if (columns[k] == nullptr) return false;
    }
    const std::vector<double> at = times_of(series, relative);
    for (std::size_t k = 0; k < 3; ++k) {
      table.names.emplace_back(names[k]);
      table.columns.push_back(resample(at, *columns[k], t));
    }
    return true;
  };
  auto logged = [&](const std::string& topic, std::uint8_t id) -> const Series* {
    const auto found = series_.find({topic, id});
    return found != series_.end() && !found->second.offsets.empty() ? &found->second : nullptr;
  };
  const Series* combined = logged("sensor_combined", 0);
  const bool accel = combined && add_triplet(*combined, "accelerometer_m_s2", "accelerometer_timestamp_relative",
                                             {"ax", "ay", "az"});
  if (const Series* series = logged("sensor_accel", instance); !accel && series) {
    add_triplet(*series, "", "", {"ax", "ay", "az"});
  }
  // PX4 logs the body rate in rad/s; the unit in the name converts it to deg/s (gx, gy, gz).
  const std::array<std::string_view, 3> gyro_names = {"gyro_x (rad/s)", "gyro_y (rad/s)", "gyro_z (rad/s)"};
  const bool gyro = combined && add_triplet(*combined, "gyro_rad", "", gyro_names);
  if (const Series* series = logged("sensor_gyro", instance); !gyro && series) add_triplet(*series, "", "", gyro_names);
}

std::expected<ParsedLog, ParseError> ULogReader::assemble() {
  ParsedLog log;
  log.format = LogFormat::ULog;
  log.metadata = std::move(metadata_);
  log.warnings = std::move(warnings_);
  log.time_unit = TimeUnit::Microseconds;
  std::expected<MagChoice, ParseError> choice = choose_magnetometer();
  if (!choice) return std::unexpected(std::move(choice.error()));
  log.instance = choice->instance;
  const Series& mag = series_.at({choice->source->topic, choice->instance});
  say_source(*choice, mag, log.warnings);
  std::expected<NamedTable, ParseError> table = magnetometer_table(*choice, mag, log.warnings);
  if (!table) return std::unexpected(std::move(table.error()));
  const std::vector<double> t = table->columns[0];  // a copy: table->columns grows below
  add_attitude(*table, t, log.warnings);
  add_motion(*table, t, choice->instance);
  if (dropouts_ > 0) {
    add_warning(log.warnings, "ulog_dropouts",
                std::to_string(dropouts_) + " dropout(s) in the log, " + format_double(dropout_ms_) +
                    " ms of data lost in all");
  }
  if (auto assembled = assemble_table(std::move(*table), options_, log); !assembled) {
    return std::unexpected(std::move(assembled.error()));
  }
  log.unit = "G";
  if (auto counted = check_sample_count(log.samples, options_); !counted) {
    return std::unexpected(std::move(counted.error()));
  }
  return log;
}

}  // namespace

bool looks_like_ulog(std::string_view bytes) { return bytes.starts_with(kMagic); }

std::expected<ParsedLog, ParseError> parse_ulog(ChunkReader& reader, const ParseOptions& options) {
  ULogReader ulog(reader, options);
  return ulog.run();
}

}  // namespace swinglab::ingest::detail
