// The binary formats (PX4 ULog, ArduPilot DataFlash .bin) and the DataFlash
// text form read through the chunk reader: the same logs and refusals in
// memory and streamed at any read size, and a stream that is refused or read
// message by message without the file ever being in memory. Fixtures are
// written here from the published formats.
#include "ingest/parse.hpp"
#include "test/ingest/chunked_source.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

namespace swinglab::ingest {
namespace {

using Kind = ParseError::Kind;
using testing::ChunkedSource;
using testing::expect_stream_matches;
using testing::GeneratedSource;

// A stream refused in its first messages must stop after this much: a few
// default chunks, not the file.
constexpr std::size_t kFewChunks = 4U * 1024U * 1024U;
// The "reads incrementally" streams: larger than the default size limit, and
// a valid one large enough to need many chunks.
constexpr std::size_t kHugeStream = 200U * 1000U * 1000U;
constexpr std::size_t kLargeStream = 30U * 1000U * 1000U;

std::string read_bytes(const std::filesystem::path& path) {
  std::ifstream in(path, std::ios::binary);
  std::ostringstream buffer;
  buffer << in.rdbuf();
  return buffer.str();
}

ParseError refusal(std::string_view bytes, const ParseOptions& options = {}) {
  auto parsed = parse_log(bytes, options);
  EXPECT_FALSE(parsed) << "accepted";
  return parsed ? ParseError{} : parsed.error();
}

ParseError streamed_refusal(ByteSource& source, const ParseOptions& options = {}) {
  auto parsed = parse_log(source, options);
  EXPECT_FALSE(parsed) << "accepted";
  return parsed ? ParseError{} : parsed.error();
}

template <typename T>
void put(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out.append(bytes, sizeof(T));
}

// A head, then the messages make(0), make(1), ... up to `count`, written as
// they are read: a valid log of many megabytes whose every message differs.
class SequenceSource final : public ByteSource {
 public:
  SequenceSource(std::string head, std::function<std::string(std::size_t)> make, std::size_t count)
      : pending_(std::move(head)), make_(std::move(make)), count_(count) {}
  std::expected<std::size_t, std::string> read(std::span<char> out) override {
    std::size_t n = 0;
    while (n < out.size()) {
      if (at_ == pending_.size()) {
        if (next_ == count_) break;
        pending_ = make_(next_++);
        at_ = 0;
      }
      const std::size_t take = std::min(out.size() - n, pending_.size() - at_);
      std::memcpy(out.data() + n, pending_.data() + at_, take);
      n += take;
      at_ += take;
    }
    given_ += n;
    return n;
  }
  std::size_t given() const { return given_; }

 private:
  std::string pending_;
  std::size_t at_ = 0;
  std::function<std::string(std::size_t)> make_;
  std::size_t count_;
  std::size_t next_ = 0;
  std::size_t given_ = 0;
};

// ---- PX4 ULog ------------------------------------------------------------------

std::string ulog_message(char type, const std::string& body) {
  std::string out;
  put<std::uint16_t>(out, static_cast<std::uint16_t>(body.size()));
  out += type;
  return out + body;
}

std::string ulog_header() {
  std::string out("ULog\x01\x12\x35\x01", 8);
  put<std::uint64_t>(out, 1000000);
  return out;
}

std::string ulog_info(const std::string& key, const std::string& value) {
  return static_cast<char>(key.size()) + key + value;
}

std::string ulog_subscribe(std::uint8_t multi_id, std::uint16_t msg_id, const std::string& topic) {
  std::string body(1, static_cast<char>(multi_id));
  put<std::uint16_t>(body, msg_id);
  return body + topic;
}

const std::string kSensorMag =
    "sensor_mag:uint64_t timestamp;uint32_t device_id;float x;float y;float z;uint8_t[4] _padding0;";

// A sensor_mag sample (the trailing padding left out, as PX4 writes it).
std::string mag_data(std::uint16_t msg_id, std::uint64_t timestamp_us, float x, float y, float z) {
  std::string body;
  put<std::uint16_t>(body, msg_id);
  put<std::uint64_t>(body, timestamp_us);
  put<std::uint32_t>(body, 0x61000 + msg_id);
  for (float v : {x, y, z}) put<float>(body, v);
  return ulog_message('D', body);
}

std::string attitude_data(std::uint16_t msg_id, std::uint64_t timestamp_us, double yaw_deg) {
  std::string body;
  put<std::uint16_t>(body, msg_id);
  put<std::uint64_t>(body, timestamp_us);
  const double half = yaw_deg * M_PI / 360.0;
  for (float q : {static_cast<float>(std::cos(half)), 0.0F, 0.0F, static_cast<float>(std::sin(half))}) {
    put<float>(body, q);
  }
  return ulog_message('D', body);
}

float circle_x(std::size_t i) { return static_cast<float>(0.05 + 0.3 * std::cos(0.7 * static_cast<double>(i))); }
float circle_y(std::size_t i) { return static_cast<float>(-0.02 + 0.3 * std::sin(0.7 * static_cast<double>(i))); }

// A log and the file offset of each of its messages.
struct Built {
  std::string bytes;
  std::vector<std::size_t> messages;
  void add(const std::string& message) {
    messages.push_back(bytes.size());
    bytes += message;
  }
};

std::string ulog_definitions() {
  return ulog_header() + ulog_message('B', std::string(40, '\0')) + ulog_message('F', kSensorMag) +
         ulog_message('F', "vehicle_attitude:uint64_t timestamp;float[4] q;");
}

// Two sensor_mag instances (1 is ten times 0), attitude, info, log text, sync
// and a dropout among the samples.
Built ulog_fixture(std::size_t samples = 8) {
  Built b;
  b.bytes = ulog_definitions();
  b.add(ulog_message('I', ulog_info("char[6] ver_hw", "FMUV5X")));
  b.add(ulog_message('A', ulog_subscribe(0, 0, "sensor_mag")));
  b.add(ulog_message('A', ulog_subscribe(1, 1, "sensor_mag")));
  b.add(ulog_message('A', ulog_subscribe(0, 2, "vehicle_attitude")));
  for (std::size_t i = 0; i < samples; ++i) {
    const std::uint64_t t = 2000000 + 100000 * i;
    b.add(attitude_data(2, t, 45.0 * static_cast<double>(i)));
    b.add(mag_data(0, t, circle_x(i), circle_y(i), 0.4F));
    b.add(mag_data(1, t + 5, circle_x(i) * 10, circle_y(i) * 10, 4.0F));
    if (i == 3) {
      b.add(ulog_message('L', std::string("\x06\0\0\0\0\0\0\0\0hello", 14)));
      b.add(ulog_message('S', std::string("\x2F\x73\x13\x20\x25\x0C\xBB\x12", 8)));
      std::string dropout;
      put<std::uint16_t>(dropout, 120);
      b.add(ulog_message('O', dropout));
    }
  }
  return b;
}

TEST(StreamingBinary, ULogSplitAcrossEveryReadEdgeParsesAlike) {
  const Built f = ulog_fixture();
  expect_stream_matches(f.bytes, {}, {1, 2, 3, 4, 5, 7, 11, 16, 17, 29, 4093});
  ChunkedSource source(f.bytes, 1);
  const auto log = parse_log(source, {}, 1);
  ASSERT_TRUE(log) << log.error().message;
  ASSERT_EQ(log->samples.size(), 8U);
  EXPECT_EQ(log->instance, 0U);
  EXPECT_EQ(log->metadata.at("ver_hw"), "FMUV5X");
  EXPECT_EQ(log->metadata.at("ulog_start_us"), "1000000");
  EXPECT_DOUBLE_EQ(log->samples[Channel::t][3], 2.3);
  EXPECT_EQ(log->samples[Channel::mx][3], circle_x(3));
  EXPECT_EQ(log->samples[Channel::my][5], circle_y(5));
  EXPECT_EQ(source.given(), f.bytes.size());
}

TEST(StreamingBinary, ULogInstanceIsChosenAlikeStreamed) {
  const Built f = ulog_fixture();
  ParseOptions second;
  second.instance = 1;
  expect_stream_matches(f.bytes, second, {1, 3, 64});
  ChunkedSource source(f.bytes, 7);
  const auto log = parse_log(source, second, 7);
  ASSERT_TRUE(log) << log.error().message;
  EXPECT_EQ(log->instance, 1U);
  EXPECT_EQ(log->samples[Channel::mx][2], circle_x(2) * 10);
  EXPECT_EQ(log->samples[Channel::mz][2], 4.0);
  EXPECT_DOUBLE_EQ(log->samples[Channel::t][2], 2.200005);
  ParseOptions absent;
  absent.instance = 5;
  expect_stream_matches(f.bytes, absent, {1, 64});
  ChunkedSource again(f.bytes, 64);
  const ParseError error = streamed_refusal(again, absent);
  EXPECT_EQ(error.kind, Kind::MissingColumns);
  EXPECT_EQ(error.message, "sensor_mag has no instance 5; the log has instance(s) 0, 1");
}

TEST(StreamingBinary, ULogCutAnywhereIsRefusedAlikeAtTheCut) {
  const Built f = ulog_fixture(6);
  for (std::size_t length = 0; length < f.bytes.size(); ++length) {
    SCOPED_TRACE("cut at " + std::to_string(length));
    expect_stream_matches(std::string_view(f.bytes).substr(0, length), {}, {1, 3, 64});
  }
  // Inside the 16-byte header.
  ParseError error = refusal(std::string_view(f.bytes).substr(0, 10));
  EXPECT_EQ(error.kind, Kind::BadULog);
  EXPECT_EQ(error.message, "byte 10: the file ends inside the 16-byte ULog header");
  EXPECT_EQ(error.byte_offset, 10U);
  // Inside a message header: one of its three bytes there.
  const std::size_t at = f.messages[6];
  ChunkedSource header_cut(std::string_view(f.bytes).substr(0, at + 1), 5);
  error = streamed_refusal(header_cut);
  EXPECT_EQ(error.kind, Kind::BadULog);
  EXPECT_EQ(error.message, "byte " + std::to_string(at) + ": the file ends inside a message header (1 of 3 bytes)");
  EXPECT_EQ(error.byte_offset, at);
  // Inside a body: two of its 26 bytes there.
  ChunkedSource body_cut(std::string_view(f.bytes).substr(0, at + 5), 5);
  error = streamed_refusal(body_cut);
  EXPECT_EQ(error.message, "byte " + std::to_string(at) +
                               ": the file ends inside a data (D) message of 26 bytes (2 left): the log is truncated");
  EXPECT_EQ(error.byte_offset, at);
}

TEST(StreamingBinary, ULogCorruptSizesAreRefusedAlikeWithTheirOffset) {
  Built f = ulog_fixture();
  // A size past the end of the file.
  std::string huge = f.bytes;
  const std::size_t at = f.messages[10];
  huge[at] = '\xFF';
  huge[at + 1] = '\xFF';
  expect_stream_matches(huge, {}, {1, 7, 4093});
  ParseError error = refusal(huge);
  EXPECT_EQ(error.kind, Kind::BadULog);
  EXPECT_EQ(error.byte_offset, at);
  EXPECT_EQ(error.message, "byte " + std::to_string(at) + ": the file ends inside a data (D) message of 65535 bytes (" +
                               std::to_string(huge.size() - at - 3) + " left): the log is truncated");
  // A data message shorter than its format, and one without its msg_id.
  std::string body;
  put<std::uint16_t>(body, 0);
  put<std::uint64_t>(body, 1);
  const std::string head = ulog_definitions() + ulog_message('A', ulog_subscribe(0, 0, "sensor_mag"));
  const std::string short_body = head + ulog_message('D', body);
  expect_stream_matches(short_body, {}, {1, 5});
  error = refusal(short_body);
  EXPECT_EQ(error.byte_offset, head.size());
  EXPECT_NE(error.message.find("holds 8 bytes; its format needs 24"), std::string::npos) << error.message;
  const std::string empty_body = head + ulog_message('D', "");
  expect_stream_matches(empty_body, {}, {1, 5});
  EXPECT_NE(refusal(empty_body).message.find("data message shorter than 2 bytes"), std::string::npos);
  // A size that lands the next header inside a body: whatever follows is refused the same way.
  std::string shrunk = f.bytes;
  shrunk[f.messages[8]] = '\x05';
  expect_stream_matches(shrunk, {}, {1, 3, 64});
}

TEST(StreamingBinary, RealPx4SampleStreamedAtSeveralReadSizes) {
  const std::string bytes = read_bytes(std::string(SWINGLAB_REAL_LOGS_DIR) + "/px4-pyulog-sample/sample.ulg");
  ASSERT_GT(bytes.size(), 1000000U);
  expect_stream_matches(bytes, {}, {13, 4093, 65536});
  ChunkedSource source(bytes, 100000);
  const auto log = parse_log(source);
  ASSERT_TRUE(log) << log.error().message;
  const auto whole = parse_log(bytes);
  ASSERT_TRUE(whole);
  EXPECT_EQ(log->samples.size(), whole->samples.size());
  EXPECT_GT(log->samples.size(), 5997U);
  EXPECT_EQ(log->metadata.at("ver_hw"), "AUAV_X21");
  EXPECT_NE(log->warnings.front().message.find("sensor_combined"), std::string::npos);
  EXPECT_EQ(source.given(), bytes.size());
}

TEST(StreamingBinary, ULogFaultInTheFirstMessagesOfAHugeStreamIsRefusedAfterAFewChunks) {
  std::string head = ulog_definitions() + ulog_message('A', ulog_subscribe(0, 0, "sensor_mag"));
  const std::size_t at = head.size();
  head += mag_data(9, 1, 0.1F, 0.2F, 0.3F);
  const std::string body = mag_data(0, 5, 0.1F, 0.2F, 0.3F);
  GeneratedSource source(head, body, kHugeStream / body.size());
  const ParseError error = streamed_refusal(source);
  EXPECT_EQ(error.kind, Kind::BadULog);
  EXPECT_EQ(error.byte_offset, at);
  EXPECT_NE(error.message.find("msg_id 9, to which no subscription"), std::string::npos) << error.message;
  EXPECT_LT(source.given(), kFewChunks);
  EXPECT_GT(source.total(), kHugeStream - body.size());
}

TEST(StreamingBinary, ULogOfManyMegabytesStreamedGivesEverySample) {
  const std::string head = ulog_definitions() + ulog_message('A', ulog_subscribe(0, 0, "sensor_mag"));
  const std::size_t message = mag_data(0, 0, 0, 0, 0).size();
  const std::size_t count = kLargeStream / message;
  SequenceSource source(
      head,
      [](std::size_t i) { return mag_data(0, 1000000 + 10000 * i, circle_x(i), circle_y(i), 0.4F); },
      count);
  const auto log = parse_log(source);
  ASSERT_TRUE(log) << log.error().message;
  EXPECT_EQ(source.given(), head.size() + count * message);
  ASSERT_EQ(log->samples.size(), count);
  for (const std::size_t i : {std::size_t{0}, count / 3, count - 1}) {
    EXPECT_NEAR(log->samples[Channel::t][i], 1.0 + 0.01 * static_cast<double>(i), 1e-9) << i;
    EXPECT_EQ(log->samples[Channel::mx][i], circle_x(i)) << i;
    EXPECT_EQ(log->samples[Channel::my][i], circle_y(i)) << i;
    EXPECT_EQ(log->samples[Channel::mz][i], 0.4F) << i;
  }
}

// ---- ArduPilot DataFlash ---------------------------------------------------------

std::string df_fmt(std::uint8_t type, std::uint8_t length, std::string name, std::string format, std::string columns) {
  name.resize(4, '\0');
  format.resize(16, '\0');
  columns.resize(64, '\0');
  return std::string("\xA3\x95\x80") + static_cast<char>(type) + static_cast<char>(length) + name + format + columns;
}

const std::string kMagColumns = "TimeUS,I,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,MOX,MOY,MOZ,Health,S";

std::string df_definitions() {
  return df_fmt(128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns") +
         df_fmt(130, 35, "MAG", "QBhhhhhhhhhBI", kMagColumns) +
         df_fmt(131, 27, "ATT", "QccccCCCC", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw");
}

std::int16_t milligauss(float gauss) { return static_cast<std::int16_t>(std::lround(gauss * 1000.0F)); }

// A MAG message (type 130, 35 bytes) of compass `instance`.
std::string df_mag(std::uint64_t time_us, std::uint8_t instance, std::int16_t x, std::int16_t y, std::int16_t z) {
  std::string b = "\xA3\x95\x82";
  put<std::uint64_t>(b, time_us);
  b += static_cast<char>(instance);
  for (std::int16_t v : {x, y, z, std::int16_t{12}, std::int16_t{-7}, std::int16_t{30}, std::int16_t{0},
                         std::int16_t{0}, std::int16_t{0}}) {
    put<std::int16_t>(b, v);
  }
  b += '\1';
  put<std::uint32_t>(b, static_cast<std::uint32_t>(time_us / 1000));
  return b;
}

std::string df_att(std::uint64_t time_us, std::uint16_t yaw_cdeg) {
  std::string b = "\xA3\x95\x83";
  put<std::uint64_t>(b, time_us);
  for (int v : {0, 150, 0, -200}) put<std::int16_t>(b, static_cast<std::int16_t>(v));
  for (std::uint16_t v : {std::uint16_t{0}, yaw_cdeg, std::uint16_t{0}, std::uint16_t{0}}) put<std::uint16_t>(b, v);
  return b;
}

// Two compasses (1 is twice 0) and attitude.
Built dataflash_fixture(std::size_t samples = 8) {
  Built b;
  b.bytes = df_definitions();
  for (std::size_t i = 0; i < samples; ++i) {
    const std::uint64_t t = 60000000 + 100000 * i;
    b.add(df_att(t, static_cast<std::uint16_t>(4500 * i)));
    for (const std::uint8_t compass : {std::uint8_t{0}, std::uint8_t{1}}) {
      const float scale = compass == 0 ? 1.0F : 2.0F;
      b.add(df_mag(t + compass, compass, milligauss(circle_x(i) * scale), milligauss(circle_y(i) * scale), 430));
    }
  }
  return b;
}

TEST(StreamingBinary, DataFlashSplitAcrossEveryReadEdgeParsesAlike) {
  const Built f = dataflash_fixture();
  expect_stream_matches(f.bytes, {}, {1, 2, 3, 4, 5, 7, 11, 27, 35, 89, 4093});
  ChunkedSource source(f.bytes, 1);
  const auto log = parse_log(source, {}, 1);
  ASSERT_TRUE(log) << log.error().message;
  ASSERT_EQ(log->samples.size(), 8U);
  EXPECT_EQ(log->instance, 0U);
  EXPECT_DOUBLE_EQ(log->samples[Channel::t][2], 60.2);
  EXPECT_EQ(log->samples[Channel::mx][2], milligauss(circle_x(2)));
  EXPECT_EQ(log->samples[Channel::mz][2], 430);
  EXPECT_DOUBLE_EQ(log->samples[Channel::roll][2], 1.5);
  EXPECT_EQ(source.given(), f.bytes.size());
}

TEST(StreamingBinary, DataFlashInstanceIsChosenAlikeStreamed) {
  const Built f = dataflash_fixture();
  ParseOptions second;
  second.instance = 1;
  expect_stream_matches(f.bytes, second, {1, 3, 64});
  ChunkedSource source(f.bytes, 3);
  const auto log = parse_log(source, second, 3);
  ASSERT_TRUE(log) << log.error().message;
  EXPECT_EQ(log->instance, 1U);
  EXPECT_EQ(log->samples[Channel::mx][2], milligauss(circle_x(2) * 2.0F));
  EXPECT_DOUBLE_EQ(log->samples[Channel::t][2], 60.200001);
  ParseOptions absent;
  absent.instance = 3;
  expect_stream_matches(f.bytes, absent, {1, 64});
  ChunkedSource again(f.bytes, 64);
  const ParseError error = streamed_refusal(again, absent);
  EXPECT_EQ(error.kind, Kind::MissingColumns);
  EXPECT_EQ(error.message, "the log has no compass instance 3; it has instance(s) 0, 1");
}

TEST(StreamingBinary, DataFlashCutAnywhereIsRefusedAlikeAtTheCut) {
  const Built f = dataflash_fixture(6);
  for (std::size_t length = 0; length < f.bytes.size(); ++length) {
    SCOPED_TRACE("cut at " + std::to_string(length));
    expect_stream_matches(std::string_view(f.bytes).substr(0, length), {}, {1, 3, 64});
  }
  const std::size_t at = f.messages[4];  // a MAG message
  ChunkedSource header_cut(std::string_view(f.bytes).substr(0, at + 2), 5);
  ParseError error = streamed_refusal(header_cut);
  EXPECT_EQ(error.kind, Kind::BadDataFlash);
  EXPECT_EQ(error.message, "byte " + std::to_string(at) + ": the file ends inside a message header (2 of 3 bytes)");
  EXPECT_EQ(error.byte_offset, at);
  ChunkedSource body_cut(std::string_view(f.bytes).substr(0, at + 20), 5);
  error = streamed_refusal(body_cut);
  EXPECT_EQ(error.message, "byte " + std::to_string(at) +
                               ": the file ends inside the MAG message of 35 bytes (20 left): the log is truncated");
  EXPECT_EQ(error.byte_offset, at);
}

TEST(StreamingBinary, DataFlashCorruptHeadersAndFormatsAreRefusedAlike) {
  const Built f = dataflash_fixture();
  std::string corrupt = f.bytes;
  corrupt[f.messages[5] + 1] = 'x';
  expect_stream_matches(corrupt, {}, {1, 5, 4093});
  EXPECT_EQ(refusal(corrupt).message, "byte " + std::to_string(f.messages[5]) +
                                          ": expected a message header A3 95, found A3 78: the log is corrupt here");
  // A FMT whose length disagrees with its format characters.
  const std::string bad_length = df_fmt(128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns") +
                                 df_fmt(130, 40, "MAG", "QBhhhhhhhhhBI", kMagColumns);
  expect_stream_matches(bad_length, {}, {1, 5});
  const ParseError error = refusal(bad_length);
  EXPECT_EQ(error.byte_offset, 89U);
  EXPECT_NE(error.message.find("says 40 bytes, but its format \"QBhhhhhhhhhBI\" makes 35"), std::string::npos)
      << error.message;
}

TEST(StreamingBinary, DataFlashFmtAfterUseIsRefusedAlike) {
  // A MAG message before the FMT that defines it.
  const std::string fmt_fmt = df_fmt(128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
  const std::string before = fmt_fmt + df_mag(1, 0, 1, 2, 3) + df_fmt(130, 35, "MAG", "QBhhhhhhhhhBI", kMagColumns);
  expect_stream_matches(before, {}, {1, 7});
  ChunkedSource source(before, 7);
  ParseError error = streamed_refusal(source, {});
  EXPECT_EQ(error.message, "byte 89: message type 130 has no FMT message before it");
  EXPECT_EQ(error.byte_offset, 89U);
  // MAG redefined after its samples with other columns: refused at the next MAG.
  Built f = dataflash_fixture(6);
  f.add(df_fmt(130, 17, "MAG", "Qhhh", "TimeUS,MagX,MagY,MagZ"));
  std::string narrow = "\xA3\x95\x82";
  put<std::uint64_t>(narrow, 70000000);
  for (std::int16_t v : {std::int16_t{1}, std::int16_t{2}, std::int16_t{3}}) put<std::int16_t>(narrow, v);
  f.add(narrow);
  expect_stream_matches(f.bytes, {}, {1, 3, 64});
  error = refusal(f.bytes);
  EXPECT_EQ(error.byte_offset, f.messages.back());
  EXPECT_NE(error.message.find("two FMT messages define \"MAG\" with different columns"), std::string::npos)
      << error.message;
  // Redefined the same: its samples go on into the same series.
  Built same = dataflash_fixture(6);
  same.add(df_fmt(130, 35, "MAG", "QBhhhhhhhhhBI", kMagColumns));
  same.add(df_mag(70000000, 0, 111, 222, 333));
  expect_stream_matches(same.bytes, {}, {1, 3, 64});
  ChunkedSource more(same.bytes, 3);
  const auto log = parse_log(more, {}, 3);
  ASSERT_TRUE(log) << log.error().message;
  ASSERT_EQ(log->samples.size(), 7U);
  EXPECT_EQ(log->samples[Channel::mx][6], 111);
  EXPECT_DOUBLE_EQ(log->samples[Channel::t][6], 70.0);
}

TEST(StreamingBinary, DataFlashFaultInTheFirstMessagesOfAHugeStreamIsRefusedAfterAFewChunks) {
  std::string head = df_definitions() + df_mag(1, 0, 1, 2, 3);
  const std::size_t at = head.size();
  head += "\xA3\x95\x99";
  head += std::string(32, '\0');
  const std::string body = df_mag(2, 0, 1, 2, 3);
  GeneratedSource source(head, body, kHugeStream / body.size());
  const ParseError error = streamed_refusal(source);
  EXPECT_EQ(error.kind, Kind::BadDataFlash);
  EXPECT_EQ(error.byte_offset, at);
  EXPECT_EQ(error.message, "byte " + std::to_string(at) + ": message type 153 has no FMT message before it");
  EXPECT_LT(source.given(), kFewChunks);
}

TEST(StreamingBinary, DataFlashOfManyMegabytesStreamedGivesEverySample) {
  const std::string head = df_definitions();
  const std::size_t message = df_mag(0, 0, 0, 0, 0).size();
  const std::size_t count = kLargeStream / message;
  const auto x = [](std::size_t i) { return static_cast<std::int16_t>(i % 600) - 300; };
  SequenceSource source(
      head,
      [&](std::size_t i) {
        return df_mag(1000000 + 10000 * i, 0, static_cast<std::int16_t>(x(i)), 250, 430);
      },
      count);
  const auto log = parse_log(source);
  ASSERT_TRUE(log) << log.error().message;
  EXPECT_EQ(source.given(), head.size() + count * message);
  ASSERT_EQ(log->samples.size(), count);
  for (const std::size_t i : {std::size_t{0}, count / 3, count - 1}) {
    EXPECT_NEAR(log->samples[Channel::t][i], 1.0 + 0.01 * static_cast<double>(i), 1e-9) << i;
    EXPECT_EQ(log->samples[Channel::mx][i], x(i)) << i;
    EXPECT_EQ(log->samples[Channel::my][i], 250) << i;
  }
}

// ---- DataFlash text ------------------------------------------------------------------

std::string text_fixture() {
  return read_bytes(std::string(SWINGLAB_SOURCE_DIR) + "/test/ingest/fixtures/ardupilot.log");
}

TEST(StreamingBinary, DataFlashTextWithABadLineIsRefusedAlikeStreamed) {
  const std::string text = text_fixture();
  expect_stream_matches(text, {}, {1, 2, 3, 7, 64, 4093});
  std::string bad = text;
  bad.replace(bad.find("262, 192"), 8, "262, 1x2");
  expect_stream_matches(bad, {}, {1, 2, 3, 7, 64, 4093});
  ChunkedSource source(bad, 2);
  ParseError error = streamed_refusal(source);
  EXPECT_EQ(error.kind, Kind::BadDataFlash);
  EXPECT_EQ(error.line, 9U);
  EXPECT_EQ(error.column, 5U);
  EXPECT_EQ(error.column_name, "MAG.MagY");
  // The same behind a byte order mark and with CRLF line ends.
  std::string crlf = "\xEF\xBB\xBF";
  for (char c : bad) crlf += c == '\n' ? std::string("\r\n") : std::string(1, c);
  expect_stream_matches(crlf, {}, {1, 3, 64});
  ChunkedSource marked(crlf, 3);
  error = streamed_refusal(marked);
  EXPECT_EQ(error.line, 9U);
  EXPECT_EQ(error.column, 5U);
  // A message whose FMT line comes after it.
  const std::string late = "FMT, 128, 89, FMT, BBnNZ, Type,Length,Name,Format,Columns\nATT, 1, 2\n";
  expect_stream_matches(late, {}, {1, 5});
  error = refusal(late);
  EXPECT_EQ(error.message, "line 2, field 1: message \"ATT\" has no FMT line before it");
  ChunkedSource whole(text, 5);
  const auto log = parse_log(whole, {}, 5);
  ASSERT_TRUE(log) << log.error().message;
  EXPECT_EQ(log->samples[Channel::mx], (std::vector<double>{350, 262, 50, -162, -250, -162}));
}

TEST(StreamingBinary, DataFlashTextFaultEarlyInAHugeStreamIsRefusedAfterAFewChunks) {
  const std::string head =
      "FMT, 128, 89, FMT, BBnNZ, Type,Length,Name,Format,Columns\n"
      "FMT, 130, 35, MAG, QBhhhhhhhhhBI, " + kMagColumns + "\n"
      "MAG, 60000000, 0, 3.5.0, -20, 430, 12, -7, 30, 0, 0, 0, 1, 60000000\n";
  const std::string body = "MAG, 60000000, 0, 350, -20, 430, 12, -7, 30, 0, 0, 0, 1, 60000000\n";
  GeneratedSource source(head, body, kHugeStream / body.size());
  const ParseError error = streamed_refusal(source);
  EXPECT_EQ(error.kind, Kind::BadDataFlash);
  EXPECT_EQ(error.line, 3U);
  EXPECT_EQ(error.column, 4U);
  EXPECT_EQ(error.column_name, "MAG.MagX");
  EXPECT_LT(source.given(), kFewChunks);
}

// ---- Both ways on many inputs -------------------------------------------------------

TEST(StreamingBinary, EveryFuzzSeedOfTheBinaryFormatsParsesAlike) {
  std::size_t files = 0;
  for (const auto& [folder, format] :
       {std::pair{"ulog", LogFormat::ULog}, std::pair{"dataflash", LogFormat::DataFlash}}) {
    for (const auto& entry :
         std::filesystem::directory_iterator(std::string(SWINGLAB_SOURCE_DIR) + "/fuzz/corpus/" + folder)) {
      SCOPED_TRACE(entry.path().string());
      const std::string bytes = read_bytes(entry.path());
      ParseOptions forced;
      forced.format = format;
      expect_stream_matches(bytes, forced, {1, 3, 64});
      forced.instance = 1;
      expect_stream_matches(bytes, forced, {1, 64});
      ++files;
    }
  }
  EXPECT_GT(files, 4U);
}

// Flipped bytes and cuts at random places (a fixed seed): whatever the
// in-memory parse says, the streamed one says too. The binary logs keep their
// first bytes (the format stays binary) and the text one gets printable ASCII
// only: a text fault after a line that is refused first is found in memory
// (the whole text is checked before it is parsed) but not in a stream.
TEST(StreamingBinary, RandomlyDamagedLogsParseAlike) {
  constexpr int kMutants = 150;
  constexpr std::size_t kKeptHead = 8;  // the ULog magic, A3 95 80 of DataFlash
  std::mt19937 random(20261218);
  struct Damage {
    std::string log;
    std::size_t from;
    int low, high;  // the bytes written
  };
  const Damage damages[] = {{ulog_fixture().bytes, kKeptHead, 0, 255},
                            {dataflash_fixture().bytes, kKeptHead, 0, 255},
                            {text_fixture(), 0, ' ', '~'}};
  std::size_t refused = 0;
  for (const Damage& damage : damages) {
    std::uniform_int_distribution<std::size_t> place(damage.from, damage.log.size() - 1);
    std::uniform_int_distribution<int> byte(damage.low, damage.high);
    for (int i = 0; i < kMutants; ++i) {
      std::string mutant = damage.log;
      for (int flips = 1 + i % 3; flips > 0; --flips) mutant[place(random)] = static_cast<char>(byte(random));
      if (i % 4 == 0) mutant.resize(place(random));
      SCOPED_TRACE("mutant " + std::to_string(i));
      expect_stream_matches(mutant, {}, {1, 7, 64});
      refused += parse_log(mutant) ? 0 : 1;
    }
  }
  // Most damage is refused, some lands in values: both kinds were compared.
  EXPECT_GT(refused, 100U);
  EXPECT_LT(refused, 3U * kMutants);
}

}  // namespace
}  // namespace swinglab::ingest
