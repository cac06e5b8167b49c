// ArduPilot DataFlash logs: the binary .bin form (each message 0xA3 0x95,
// a type byte, then the fields that the type's FMT message describes) and the
// text .log form (one message per line, "NAME, value, value, ..." with FMT
// lines first). Samples come from MAG (or MAG2/MAG3, or the I field of newer
// logs), attitude from ATT, accelerometer and gyro from IMU.
#include "ingest/detail.hpp"
#include "ingest/reader.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <map>
#include <utility>

namespace swinglab::ingest::detail {
namespace {

constexpr unsigned char kHead1 = 0xA3;
constexpr unsigned char kHead2 = 0x95;
constexpr std::size_t kHeaderSize = 3;
constexpr std::uint8_t kFmtType = 128;
// The type is one byte.
constexpr std::size_t kMessageTypes = 256;
constexpr std::size_t kFmtLength = 89;  // 3 + Type, Length, Name[4], Format[16], Columns[64]
// Length fields and instance ids are one byte: none is above this.
constexpr double kMaxByteValue = 255.0;
// The messages read; everything else is checked against its FMT and skipped.
constexpr std::array<std::string_view, 6> kWanted = {"MAG", "MAG2", "MAG3", "ATT", "IMU", "IMU2"};

// One format character: its size and the factor to the logged quantity.
struct TypeChar {
  std::size_t size;
  double scale;
  bool numeric;
};

std::optional<TypeChar> type_char(char c) {
  switch (c) {
    case 'a': return TypeChar{64, 1.0, false};  // int16[32]
    case 'b': return TypeChar{1, 1.0, true};
    case 'B': return TypeChar{1, 1.0, true};
    case 'h': return TypeChar{2, 1.0, true};
    case 'H': return TypeChar{2, 1.0, true};
    case 'i': return TypeChar{4, 1.0, true};
    case 'I': return TypeChar{4, 1.0, true};
    case 'f': return TypeChar{4, 1.0, true};
    case 'd': return TypeChar{8, 1.0, true};
    case 'n': return TypeChar{4, 1.0, false};
    case 'N': return TypeChar{16, 1.0, false};
    case 'Z': return TypeChar{64, 1.0, false};
    case 'c': return TypeChar{2, 0.01, true};
    case 'C': return TypeChar{2, 0.01, true};
    case 'e': return TypeChar{4, 0.01, true};
    case 'E': return TypeChar{4, 0.01, true};
    case 'L': return TypeChar{4, 1e-7, true};
    case 'M': return TypeChar{1, 1.0, true};
    case 'q': return TypeChar{8, 1.0, true};
    case 'Q': return TypeChar{8, 1.0, true};
    default: return std::nullopt;
  }
}

template <typename T>
double read_as(const char* data) {
  T value;
  std::memcpy(&value, data, sizeof(T));
  return static_cast<double>(value);
}

double read_field(char c, const char* data) {
  switch (c) {
    case 'b': return read_as<std::int8_t>(data);
    case 'B':
    case 'M': return read_as<std::uint8_t>(data);
    case 'h':
    case 'c': return read_as<std::int16_t>(data);
    case 'H':
    case 'C': return read_as<std::uint16_t>(data);
    case 'i':
    case 'e':
    case 'L': return read_as<std::int32_t>(data);
    case 'I':
    case 'E': return read_as<std::uint32_t>(data);
    case 'f': return read_as<float>(data);
    case 'd': return read_as<double>(data);
    case 'q': return read_as<std::int64_t>(data);
    case 'Q': return read_as<std::uint64_t>(data);
    default: return 0.0;
  }
}

// A numeric field of a message: its format character, where it lies in the
// body (binary), the factor to its quantity and its column.
struct NumericField {
  char type;
  std::size_t offset;
  double scale;
  std::size_t column;
};

struct Format {
  std::string name;
  std::string types;
  std::vector<std::string> columns;
  std::size_t length = 0;  // whole message, header included
  bool wanted = false;
  std::vector<NumericField> numeric;  // in column order
};

// Samples of one message name: one vector per column, in the FMT's order.
struct Series {
  std::vector<std::string> columns;
  std::vector<std::vector<double>> values;
  std::vector<std::size_t> where;  // byte offset (binary) or line (text) of each message

  const std::vector<double>* column(std::string_view name) const {
    for (std::size_t i = 0; i < columns.size(); ++i) {
      if (columns[i] == name && !values[i].empty()) return &values[i];
    }
    return nullptr;
  }
};

struct Messages {
  std::map<std::string, Series, std::less<>> series;
  std::map<std::string, std::string> metadata;
  bool text = false;
};

bool is_wanted(std::string_view name) {
  return std::find(kWanted.begin(), kWanted.end(), name) != kWanted.end();
}

// "MagX,MagY" -> names; a FMT's column count must match its type string.
std::vector<std::string> split_columns(std::string_view text) {
  std::vector<std::string> out;
  std::size_t pos = 0;
  while (pos <= text.size()) {
    const std::size_t comma = text.find(',', pos);
    const std::string_view part = trim(text.substr(pos, comma == std::string_view::npos ? std::string_view::npos : comma - pos));
    out.emplace_back(part);
    if (comma == std::string_view::npos) break;
    pos = comma + 1;
  }
  if (out.size() == 1 && out[0].empty()) out.clear();
  return out;
}

std::string_view c_string(std::string_view field) {
  const std::size_t nul = field.find('\0');
  return nul == std::string_view::npos ? field : field.substr(0, nul);
}

ParseError binary_error(std::size_t offset, const std::string& message) {
  ParseError error = make_error(ParseError::Kind::BadDataFlash, "byte " + std::to_string(offset) + ": " + message);
  error.byte_offset = offset;
  return error;
}

ParseError text_error(std::size_t line, std::size_t column, const std::string& message) {
  return make_error(ParseError::Kind::BadDataFlash,
                    "line " + std::to_string(line) + (column > 0 ? ", field " + std::to_string(column) : "") +
                        ": " + message,
                    line, column);
}

std::expected<Format, std::string> make_format(std::string_view name, std::string_view types,
                                               std::string_view columns, std::size_t length, bool text) {
  Format format;
  format.name = std::string(name);
  format.types = std::string(types);
  format.columns = split_columns(columns);
  format.length = length;
  if (format.name.empty() || check_utf8(format.name).has_value() == false) return std::unexpected("FMT without a valid name");
  std::size_t size = kHeaderSize;
  for (std::size_t k = 0; k < format.types.size(); ++k) {
    const char c = format.types[k];
    const std::optional<TypeChar> type = type_char(c);
    if (!type) {
      return std::unexpected("FMT of \"" + quote_input(format.name) + "\": unknown format character \"" +
                             quote_input(std::string_view(&c, 1)) + "\"");
    }
    if (type->numeric) format.numeric.push_back(NumericField{c, size - kHeaderSize, type->scale, k});
    size += type->size;
  }
  if (format.columns.size() != format.types.size()) {
    return std::unexpected("FMT of \"" + quote_input(format.name) + "\" names " +
                           std::to_string(format.columns.size()) + " columns for " +
                           std::to_string(format.types.size()) + " format characters");
  }
  if (!text && size != length) {
    return std::unexpected("FMT of \"" + quote_input(format.name) + "\" says " + std::to_string(length) +
                           " bytes, but its format \"" + quote_input(format.types) + "\" makes " +
                           std::to_string(size));
  }
  format.wanted = is_wanted(format.name);
  return format;
}

// The binary form, message by message: each is read whole into the window
// (at most 255 bytes), its samples decoded into the series, then left.
class BinaryReader {
 public:
  explicit BinaryReader(ChunkReader& reader) : reader_(reader) {
    formats_[kFmtType] = Format{"FMT", "BBnNZ", {"Type", "Length", "Name", "Format", "Columns"}, kFmtLength, false, {}};
  }
  std::expected<Messages, ParseError> run();

 private:
  std::expected<std::string_view, ParseError> next_message(std::size_t offset);
  std::expected<void, ParseError> read_fmt(std::size_t offset, std::string_view body);
  std::expected<void, ParseError> read_sample(std::size_t offset, std::uint8_t type, std::string_view body);

  ChunkReader& reader_;
  Messages messages_;
  std::array<std::optional<Format>, kMessageTypes> formats_;
  // The series each type's samples go to, once checked against the type's
  // FMT columns; reset when a FMT redefines the type. Kept only for a series
  // with columns: those do not change once set.
  std::array<Series*, kMessageTypes> checked_{};
};

// The whole message at the reader's position (empty at the end of the input).
std::expected<std::string_view, ParseError> BinaryReader::next_message(std::size_t offset) {
  std::expected<std::string_view, ParseError> head = reader_.peek(kHeaderSize);
  if (!head || head->empty()) return head;
  if (head->size() < kHeaderSize) {
    return std::unexpected(binary_error(offset, "the file ends inside a message header (" +
                                                    std::to_string(head->size()) + " of 3 bytes)"));
  }
  const auto head1 = static_cast<unsigned char>((*head)[0]);
  const auto head2 = static_cast<unsigned char>((*head)[1]);
  if (head1 != kHead1 || head2 != kHead2) {
    char found[8];
    std::snprintf(found, sizeof found, "%02X %02X", head1, head2);
    return std::unexpected(binary_error(offset, std::string("expected a message header A3 95, found ") + found +
                                                    ": the log is corrupt here"));
  }
  const auto type = static_cast<std::uint8_t>((*head)[2]);
  const std::optional<Format>& format = formats_[type];
  if (!format) {
    return std::unexpected(binary_error(offset, "message type " + std::to_string(type) +
                                                    " has no FMT message before it"));
  }
  std::expected<std::string_view, ParseError> message = reader_.peek(format->length);
  if (!message) return message;
  if (message->size() < format->length) {
    return std::unexpected(binary_error(offset, "the file ends inside the " + quote_input(format->name) +
                                                    " message of " + std::to_string(format->length) + " bytes (" +
                                                    std::to_string(message->size()) + " left): the log is truncated"));
  }
  return message->substr(0, format->length);
}

std::expected<void, ParseError> BinaryReader::read_fmt(std::size_t offset, std::string_view body) {
  // Type, Length, Name[4], Format[16], Columns[64].
  constexpr std::size_t kName = 2, kNameSize = 4, kTypes = 6, kTypesSize = 16, kColumns = 22, kColumnsSize = 64;
  const auto new_type = static_cast<std::uint8_t>(body[0]);
  const auto length = static_cast<std::uint8_t>(body[1]);
  std::expected<Format, std::string> made =
      make_format(c_string(body.substr(kName, kNameSize)), c_string(body.substr(kTypes, kTypesSize)),
                  c_string(body.substr(kColumns, kColumnsSize)), length, false);
  if (!made) return std::unexpected(binary_error(offset, made.error()));
  if (new_type == kFmtType && made->length != kFmtLength) {
    return std::unexpected(binary_error(offset, "the FMT message redefines itself"));
  }
  formats_[new_type] = std::move(*made);
  checked_[new_type] = nullptr;
  return {};
}

std::expected<void, ParseError> BinaryReader::read_sample(std::size_t offset, std::uint8_t type,
                                                          std::string_view body) {
  const Format& format = *formats_[type];
  Series* series = checked_[type];
  if (series == nullptr) {
    series = &messages_.series[format.name];
    if (series->columns.empty()) {
      series->columns = format.columns;
      series->values.resize(series->columns.size());
    } else if (series->columns != format.columns) {
      return std::unexpected(binary_error(offset, "two FMT messages define \"" + quote_input(format.name) +
                                                      "\" with different columns"));
    }
    if (!series->columns.empty()) checked_[type] = series;
  }
  for (const NumericField& field : format.numeric) {
    series->values[field.column].push_back(read_field(field.type, body.data() + field.offset) * field.scale);
  }
  series->where.push_back(offset);
  return {};
}

std::expected<Messages, ParseError> BinaryReader::run() {
  for (;;) {
    const std::size_t offset = reader_.offset();
    std::expected<std::string_view, ParseError> message = next_message(offset);
    if (!message) return std::unexpected(std::move(message.error()));
    if (message->empty()) return std::move(messages_);
    const std::size_t length = message->size();
    const auto type = static_cast<std::uint8_t>((*message)[2]);
    const std::string_view body = message->substr(kHeaderSize);
    std::expected<void, ParseError> read;
    if (type == kFmtType) {
      read = read_fmt(offset, body);
    } else if (formats_[type]->wanted) {
      read = read_sample(offset, type, body);
    }
    if (!read) return std::unexpected(std::move(read.error()));
    reader_.consume(length);
  }
}

// The text form's FMT line: "FMT, Type, Length, Name, Format, Columns...".
std::expected<void, ParseError> read_text_fmt(const std::vector<std::string>& fields, std::size_t number,
                                              std::map<std::string, Format, std::less<>>& formats) {
  constexpr std::size_t kLength = 2, kName = 3, kTypes = 4, kColumns = 5;
  if (fields.size() < kColumns) {
    return std::unexpected(text_error(number, 0, "a FMT line needs Type, Length, Name, Format and Columns"));
  }
  std::string columns;
  for (std::size_t i = kColumns; i < fields.size(); ++i) columns += (i > kColumns ? "," : "") + fields[i];
  double length = 0.0;
  if (parse_number(fields[kLength], length) != NumberStatus::Ok || !(length >= 0.0 && length <= kMaxByteValue)) {
    return std::unexpected(text_error(number, kLength + 1, "FMT length \"" + quote_input(fields[kLength]) +
                                                               "\" is not a message length (0 to 255 bytes)"));
  }
  std::expected<Format, std::string> made =
      make_format(fields[kName], fields[kTypes], columns, static_cast<std::size_t>(length), true);
  if (!made) return std::unexpected(text_error(number, 0, made.error()));
  formats[made->name] = std::move(*made);
  return {};
}

// A text message line of a wanted format: its values into the series.
std::expected<void, ParseError> read_text_sample(const std::vector<std::string>& fields, std::size_t number,
                                                 const Format& format, Messages& messages) {
  const std::string& name = fields[0];
  if (fields.size() - 1 != format.types.size()) {
    return std::unexpected(text_error(number, std::min(fields.size(), format.types.size() + 1) + 1,
                                      quote_input(name) + " has " + std::to_string(fields.size() - 1) +
                                          " values where its FMT has " + std::to_string(format.types.size())));
  }
  Series& series = messages.series[name];
  if (series.columns.empty()) {
    series.columns = format.columns;
    series.values.resize(series.columns.size());
  } else if (series.columns != format.columns) {
    return std::unexpected(text_error(number, 1, "two FMT lines define \"" + quote_input(name) +
                                                     "\" with different columns"));
  }
  for (const NumericField& field : format.numeric) {
    const std::size_t k = field.column;
    double value = 0.0;
    const NumberStatus status = parse_number(fields[k + 1], value);
    if (status != NumberStatus::Ok) {
      ParseError error = number_error(status, fields[k + 1], number, k + 2, name + "." + series.columns[k]);
      error.kind = status == NumberStatus::NonFinite ? ParseError::Kind::NonFinite : ParseError::Kind::BadDataFlash;
      return std::unexpected(std::move(error));
    }
    series.values[k].push_back(value);
  }
  series.where.push_back(number);
  return {};
}

// The text form, line by line: nothing of a line is kept but its values.
std::expected<Messages, ParseError> read_text(ChunkReader& reader) {
  Messages messages;
  messages.text = true;
  std::map<std::string, Format, std::less<>> formats;
  std::vector<std::string> fields;
  for (;;) {
    std::expected<std::optional<std::string_view>, ParseError> next = reader.next_line();
    if (!next) return std::unexpected(std::move(next.error()));
    if (!*next) return messages;
    const std::size_t number = reader.line_number();
    const std::string_view line = trim(**next);
    if (line.empty()) continue;
    fields = split_columns(line);
    std::expected<void, ParseError> read;
    if (fields[0] == "FMT") {
      read = read_text_fmt(fields, number, formats);
    } else if (const auto format = formats.find(fields[0]); format == formats.end()) {
      read = std::unexpected(text_error(number, 1, "message \"" + quote_input(fields[0]) +
                                                       "\" has no FMT line before it"));
    } else if (format->second.wanted) {
      read = read_text_sample(fields, number, format->second, messages);
    }
    if (!read) return std::unexpected(std::move(read.error()));
  }
}

// The time column of a series in seconds: TimeUS, or TimeMS in older logs.
std::vector<double> times_of(const Series& series) {
  std::vector<double> t;
  double scale = 1e-6;
  const std::vector<double>* stamp = series.column("TimeUS");
  if (stamp == nullptr) {
    stamp = series.column("TimeMS");
    scale = 1e-3;
  }
  if (stamp == nullptr) return t;
  t.reserve(stamp->size());
  for (double value : *stamp) t.push_back(value * scale);
  return t;
}

// The rows of a series that belong to one instance (the I field of newer logs).
Series select_instance(const Series& series, std::size_t instance) {
  const std::vector<double>* ids = series.column("I");
  if (ids == nullptr) return series;
  Series out;
  out.columns = series.columns;
  out.values.resize(series.columns.size());
  for (std::size_t i = 0; i < ids->size(); ++i) {
    if ((*ids)[i] != static_cast<double>(instance)) continue;
    for (std::size_t k = 0; k < series.columns.size(); ++k) {
      if (!series.values[k].empty()) out.values[k].push_back(series.values[k][i]);
    }
    out.where.push_back(series.where[i]);
  }
  return out;
}

std::vector<std::size_t> instances_of(const Messages& messages) {
  std::vector<std::size_t> found;
  if (const auto mag = messages.series.find("MAG"); mag != messages.series.end()) {
    if (const std::vector<double>* ids = mag->second.column("I")) {
      for (double id : *ids) {
        // Instance ids are one byte; a text log's other values name no instance.
        if (!(id >= 0.0 && id <= kMaxByteValue) || id != std::floor(id)) continue;
        const auto value = static_cast<std::size_t>(id);
        if (std::find(found.begin(), found.end(), value) == found.end()) found.push_back(value);
      }
      std::sort(found.begin(), found.end());
      return found;
    }
    found.push_back(0);
  }
  if (messages.series.contains("MAG2")) found.push_back(1);
  if (messages.series.contains("MAG3")) found.push_back(2);
  return found;
}

// The compass read: its series (the rows of its instance), the message it
// comes from, and the instances of the log.
struct Compass {
  Series mag;
  std::string name;
  bool by_field = false;  // instances by the I field of MAG, not MAG2/MAG3
  std::size_t instance = 0;
  std::vector<std::size_t> instances;
};

std::expected<Compass, ParseError> choose_compass(const Messages& messages, const ParseOptions& options) {
  Compass compass;
  compass.instances = instances_of(messages);
  if (compass.instances.empty()) {
    return std::unexpected(make_error(ParseError::Kind::MissingColumns,
                                      "the DataFlash log holds no MAG messages (compass not logged: "
                                      "set LOG_BITMASK to include the compass)"));
  }
  compass.instance = compass.instances.front();
  if (options.instance) {
    if (std::find(compass.instances.begin(), compass.instances.end(), *options.instance) == compass.instances.end()) {
      std::string list;
      for (std::size_t id : compass.instances) list += (list.empty() ? "" : ", ") + std::to_string(id);
      return std::unexpected(make_error(ParseError::Kind::MissingColumns,
                                        "the log has no compass instance " + std::to_string(*options.instance) +
                                            "; it has instance(s) " + list));
    }
    compass.instance = *options.instance;
  }
  const auto first_mag = messages.series.find("MAG");
  compass.by_field = first_mag != messages.series.end() && first_mag->second.column("I") != nullptr;
  compass.name = compass.by_field || compass.instance == 0 ? "MAG" : "MAG" + std::to_string(compass.instance + 1);
  compass.mag =
      compass.by_field ? select_instance(first_mag->second, compass.instance) : messages.series.at(compass.name);
  return compass;
}

void say_source(const Compass& compass, std::vector<ParseWarning>& warnings) {
  std::string list;
  for (std::size_t id : compass.instances) list += (list.empty() ? "" : ", ") + std::to_string(id);
  add_warning(warnings, "dataflash_source",
              "magnetometer from " + compass.name +
                  (compass.by_field ? " I=" + std::to_string(compass.instance) : std::string()) +
                  " (MagX, MagY, MagZ in mG)" +
                  (compass.instances.size() > 1
                       ? "; the log has compass instances " + list + ": choose another with instance=N"
                       : std::string()));
}

// A refusal of the compass sample at `where`: a byte offset (binary) or a line (text).
ParseError sample_error(ParseError::Kind kind, bool text, std::size_t where, const std::string& message) {
  ParseError error = make_error(kind, std::string(text ? "line " : "byte ") + std::to_string(where) + ": " + message);
  if (text) {
    error.line = where;
  } else {
    error.byte_offset = where;
  }
  return error;
}

// t, mx, my, mz of the compass: finite fields, times that never go back.
std::expected<NamedTable, ParseError> compass_table(const Compass& compass, bool text) {
  const Series& mag = compass.mag;
  const std::vector<double> t = times_of(mag);
  std::array<const std::vector<double>*, 3> axes = {mag.column("MagX"), mag.column("MagY"), mag.column("MagZ")};
  if (t.empty() || !axes[0] || !axes[1] || !axes[2]) {
    std::string names;
    for (const std::string& c : mag.columns) names += (names.empty() ? "" : ", ") + c;
    return std::unexpected(make_error(ParseError::Kind::MissingColumns,
                                      compass.name + " lacks TimeUS (or TimeMS), MagX, MagY or MagZ; its columns are " +
                                          names));
  }
  for (std::size_t i = 0; i < t.size(); ++i) {
    if (!std::isfinite((*axes[0])[i]) || !std::isfinite((*axes[1])[i]) || !std::isfinite((*axes[2])[i])) {
      return std::unexpected(sample_error(ParseError::Kind::NonFinite, text, mag.where[i],
                                          compass.name + " holds a NaN or infinite field value"));
    }
    if (i > 0 && t[i] < t[i - 1]) {
      return std::unexpected(sample_error(ParseError::Kind::TimeBackwards, text, mag.where[i],
                                          compass.name + " time goes backwards from " + format_double(t[i - 1]) +
                                              " s to " + format_double(t[i]) + " s"));
    }
  }
  NamedTable table;
  table.names = {"t", "mx", "my", "mz"};
  table.columns = {t, *axes[0], *axes[1], *axes[2]};
  // The other numeric MAG fields (offsets OfsX.., motor compensation MOX..,
  // health) as extra columns "MAG.OfsX".
  for (std::size_t k = 0; k < mag.columns.size(); ++k) {
    const std::string& name = mag.columns[k];
    if (name == "TimeUS" || name == "TimeMS" || name == "MagX" || name == "MagY" || name == "MagZ" || name == "I" ||
        mag.values[k].size() != t.size()) {
      continue;
    }
    table.names.push_back("MAG." + name);
    table.columns.push_back(mag.values[k]);
  }
  return table;
}

// Pitch, roll and yaw from ATT at the compass's times.
void add_attitude(const Messages& messages, const std::vector<double>& t, NamedTable& table,
                  std::vector<ParseWarning>& warnings) {
  const auto att = messages.series.find("ATT");
  if (att == messages.series.end()) return;
  const std::vector<double> at = times_of(att->second);
  const std::vector<double>* pitch = att->second.column("Pitch");
  const std::vector<double>* roll = att->second.column("Roll");
  const std::vector<double>* yaw = att->second.column("Yaw");
  if (at.empty() || !pitch || !roll) return;
  table.names.insert(table.names.end(), {"pitch", "roll"});
  table.columns.push_back(resample(at, *pitch, t));
  table.columns.push_back(resample(at, *roll, t));
  if (yaw) {
    table.names.emplace_back("yaw");
    table.columns.push_back(resample(at, *yaw, t, true));
  }
  add_warning(warnings, "dataflash_attitude",
              "pitch and roll from ATT; its Yaw is the column \"yaw\", not used as reference unless mapped "
              "(columns=ref:yaw): the EKF fuses this compass");
}

// Accelerometer and gyro from the first IMU at the compass's times.
void add_imu(const Messages& messages, const std::vector<double>& t, NamedTable& table) {
  const auto imu_all = messages.series.find("IMU");
  if (imu_all == messages.series.end()) return;
  const Series imu = select_instance(imu_all->second, 0);
  const std::vector<double> it = times_of(imu);
  if (it.empty()) return;
  // IMU GyrX.. are rad/s; the unit in the name converts them to deg/s (gx, gy, gz).
  const std::array<std::pair<std::string_view, std::string_view>, 6> wanted = {{
      {"AccX", "ax"}, {"AccY", "ay"}, {"AccZ", "az"}, {"GyrX", "gyro_x (rad/s)"}, {"GyrY", "gyro_y (rad/s)"},
      {"GyrZ", "gyro_z (rad/s)"}}};
  for (const auto& [source, name] : wanted) {
    const std::vector<double>* values = imu.column(source);
    if (values == nullptr) continue;
    table.names.emplace_back(name);
    table.columns.push_back(resample(it, *values, t));
  }
}

std::expected<ParsedLog, ParseError> assemble(Messages&& messages, const ParseOptions& options) {
  ParsedLog log;
  log.format = LogFormat::DataFlash;
  log.metadata = std::move(messages.metadata);
  log.time_unit = TimeUnit::Microseconds;
  std::expected<Compass, ParseError> compass = choose_compass(messages, options);
  if (!compass) return std::unexpected(std::move(compass.error()));
  log.instance = compass->instance;
  say_source(*compass, log.warnings);
  std::expected<NamedTable, ParseError> table = compass_table(*compass, messages.text);
  if (!table) return std::unexpected(std::move(table.error()));
  const std::vector<double> t = table->columns[0];  // a copy: table->columns grows below
  add_attitude(messages, t, *table, log.warnings);
  add_imu(messages, t, *table);
  if (auto assembled = assemble_table(std::move(*table), options, log); !assembled) {
    return std::unexpected(std::move(assembled.error()));
  }
  log.unit = "mG";
  if (auto counted = check_sample_count(log.samples, options); !counted) {
    return std::unexpected(std::move(counted.error()));
  }
  return log;
}

}  // namespace

bool looks_like_dataflash(std::string_view bytes) {
  return bytes.size() >= 3 && static_cast<unsigned char>(bytes[0]) == kHead1 &&
         static_cast<unsigned char>(bytes[1]) == kHead2 && static_cast<std::uint8_t>(bytes[2]) == kFmtType;
}

bool looks_like_dataflash_text(std::string_view line) {
  line = trim(line);
  if (!line.starts_with("FMT")) return false;
  line.remove_prefix(3);
  line = trim(line);
  return line.starts_with(',');
}

std::expected<ParsedLog, ParseError> parse_dataflash(ChunkReader& reader, const ParseOptions& options) {
  std::expected<Messages, ParseError> messages = BinaryReader(reader).run();
  if (!messages) return std::unexpected(std::move(messages.error()));
  return assemble(std::move(*messages), options);
}

std::expected<ParsedLog, ParseError> parse_dataflash_text(ChunkReader& reader, const ParseOptions& options) {
  std::expected<Messages, ParseError> messages = read_text(reader);
  if (!messages) return std::unexpected(std::move(messages.error()));
  return assemble(std::move(*messages), options);
}

}  // namespace swinglab::ingest::detail
