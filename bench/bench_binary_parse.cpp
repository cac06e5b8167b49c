// Parsing speed of the binary formats: a PX4 ULog and an ArduPilot DataFlash
// .bin of about 100 MB each, generated in memory (a swing with attitude and an
// IMU, as the loggers write them), parsed whole and streamed from a source a
// chunk at a time, and the real PX4 sample log of the shared recordings when
// it is there. See bench/README.md for the figures.
#include "ingest/parse.hpp"
#include "ingest/source.hpp"

#include <benchmark/benchmark.h>

#include "bench/bench_main.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <expected>
#include <fstream>
#include <numbers>
#include <span>
#include <sstream>
#include <string>
#include <string_view>

namespace {

constexpr std::size_t kTargetBytes = 100U * 1000U * 1000U;

template <typename T>
void put(std::string& out, T value) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &value, sizeof(T));
  out.append(bytes, sizeof(T));
}

void ulog_message(std::string& out, char type, const std::string& body) {
  put<std::uint16_t>(out, static_cast<std::uint16_t>(body.size()));
  out += type;
  out += body;
}

std::string subscription(std::uint16_t id, const std::string& topic) {
  std::string body(1, '\0');
  put<std::uint16_t>(body, id);
  return body + topic;
}

// sensor_mag at 100 Hz, vehicle_attitude at 50 Hz and sensor_accel at 200 Hz,
// plus an unread topic (as a real log has many) at 100 Hz.
const std::string& ulog_log() {
  static const std::string bytes = [] {
    std::string b("ULog\x01\x12\x35\x01", 8);
    put<std::uint64_t>(b, 0);
    ulog_message(b, 'F', "sensor_mag:uint64_t timestamp;uint32_t device_id;float x;float y;float z;float temperature;");
    ulog_message(b, 'F', "vehicle_attitude:uint64_t timestamp;float[4] q;");
    ulog_message(b, 'F', "sensor_accel:uint64_t timestamp;uint32_t device_id;float x;float y;float z;");
    ulog_message(b, 'F', "battery_status:uint64_t timestamp;float voltage_v;float current_a;float[8] cells;");
    ulog_message(b, 'A', subscription(0, "sensor_mag"));
    ulog_message(b, 'A', subscription(1, "vehicle_attitude"));
    ulog_message(b, 'A', subscription(2, "sensor_accel"));
    ulog_message(b, 'A', subscription(3, "battery_status"));
    for (std::uint64_t i = 0; b.size() < kTargetBytes; ++i) {
      const std::uint64_t t = 1000000 + 2500 * i;  // 400 Hz tick
      const double heading = std::fmod(static_cast<double>(i) * 0.01, 360.0) * std::numbers::pi / 180.0;
      std::string d;
      if (i % 2 == 0) {
        d.clear();
        put<std::uint16_t>(d, 2);
        put<std::uint64_t>(d, t);
        put<std::uint32_t>(d, 1);
        for (float v : {0.1F, -0.2F, -9.81F}) put<float>(d, v);
        ulog_message(b, 'D', d);
      }
      if (i % 4 == 0) {
        d.clear();
        put<std::uint16_t>(d, 0);
        put<std::uint64_t>(d, t);
        put<std::uint32_t>(d, 7);
        for (float v : {static_cast<float>(0.2 + 0.25 * std::cos(heading)),
                        static_cast<float>(-0.1 - 0.24 * std::sin(heading)), 0.4F, 31.0F}) {
          put<float>(d, v);
        }
        ulog_message(b, 'D', d);
        d.clear();
        put<std::uint16_t>(d, 3);
        put<std::uint64_t>(d, t);
        for (int k = 0; k < 10; ++k) put<float>(d, 3.9F);
        ulog_message(b, 'D', d);
      }
      if (i % 8 == 0) {
        d.clear();
        put<std::uint16_t>(d, 1);
        put<std::uint64_t>(d, t);
        for (float v : {static_cast<float>(std::cos(heading / 2)), 0.0F, 0.0F, static_cast<float>(std::sin(heading / 2))}) {
          put<float>(d, v);
        }
        ulog_message(b, 'D', d);
      }
    }
    return b;
  }();
  return bytes;
}

void df_fmt(std::string& out, std::uint8_t type, std::uint8_t length, std::string name, std::string format,
            std::string columns) {
  out += "\xA3\x95\x80";
  out += static_cast<char>(type);
  out += static_cast<char>(length);
  name.resize(4, '\0');
  format.resize(16, '\0');
  columns.resize(64, '\0');
  out += name + format + columns;
}

// MAG at 100 Hz, ATT at 50 Hz, IMU at 400 Hz and an unread BAT at 10 Hz.
const std::string& dataflash_log() {
  static const std::string bytes = [] {
    std::string b;
    df_fmt(b, 128, 89, "FMT", "BBnNZ", "Type,Length,Name,Format,Columns");
    df_fmt(b, 130, 35, "MAG", "QBhhhhhhhhhBI", "TimeUS,I,MagX,MagY,MagZ,OfsX,OfsY,OfsZ,MOX,MOY,MOZ,Health,S");
    df_fmt(b, 131, 27, "ATT", "QccccCCCC", "TimeUS,DesRoll,Roll,DesPitch,Pitch,DesYaw,Yaw,ErrRP,ErrYaw");
    df_fmt(b, 132, 36, "IMU", "QBffffff", "TimeUS,I,GyrX,GyrY,GyrZ,AccX,AccY,AccZ");
    df_fmt(b, 133, 27, "BAT", "Qffff", "TimeUS,Volt,VoltR,Curr,CurrTot");
    for (std::uint64_t i = 0; b.size() < kTargetBytes; ++i) {
      const std::uint64_t t = 1000000 + 2500 * i;
      const double heading = std::fmod(static_cast<double>(i) * 0.01, 360.0);
      const double angle = heading * std::numbers::pi / 180.0;
      b += "\xA3\x95\x84";
      put<std::uint64_t>(b, t);
      b += '\0';
      for (float v : {0.01F, 0.02F, 0.5F, 0.1F, -0.2F, -9.81F}) put<float>(b, v);
      if (i % 4 == 0) {
        b += "\xA3\x95\x82";
        put<std::uint64_t>(b, t);
        b += '\0';
        put<std::int16_t>(b, static_cast<std::int16_t>(std::lround(200 + 250 * std::cos(angle))));
        put<std::int16_t>(b, static_cast<std::int16_t>(std::lround(-100 - 240 * std::sin(angle))));
        for (std::int16_t v : {std::int16_t{400}, std::int16_t{12}, std::int16_t{-7}, std::int16_t{30},
                               std::int16_t{0}, std::int16_t{0}, std::int16_t{0}}) {
          put<std::int16_t>(b, v);
        }
        b += '\1';
        put<std::uint32_t>(b, static_cast<std::uint32_t>(t / 1000));
      }
      if (i % 8 == 0) {
        b += "\xA3\x95\x83";
        put<std::uint64_t>(b, t);
        for (std::int16_t v : {std::int16_t{0}, std::int16_t{150}, std::int16_t{0}, std::int16_t{-200}}) {
          put<std::int16_t>(b, v);
        }
        for (std::uint16_t v : {std::uint16_t{0}, static_cast<std::uint16_t>(heading * 100), std::uint16_t{0},
                                std::uint16_t{0}}) {
          put<std::uint16_t>(b, v);
        }
      }
      if (i % 40 == 0) {
        b += "\xA3\x95\x85";
        put<std::uint64_t>(b, t);
        for (float v : {15.9F, 16.0F, 12.5F, 100.0F}) put<float>(b, v);
      }
    }
    return b;
  }();
  return bytes;
}

enum class Mode { Whole, Streamed };

void run(benchmark::State& state, const std::string& bytes, Mode mode = Mode::Whole) {
  swinglab::ingest::ParseOptions options;
  options.max_bytes = bytes.size() + 1;
  std::size_t samples = 0;
  for (auto _ : state) {
    swinglab::ingest::MemorySource source(bytes);
    auto parsed = mode == Mode::Whole ? swinglab::ingest::parse_log(bytes, options)
                                      : swinglab::ingest::parse_log(source, options);
    if (!parsed) {
      state.SkipWithError(parsed.error().message.c_str());
      return;
    }
    samples = parsed->samples.size();
    benchmark::DoNotOptimize(parsed->samples);
  }
  state.SetBytesProcessed(static_cast<std::int64_t>(state.iterations() * bytes.size()));
  state.counters["samples"] = static_cast<double>(samples);
  state.counters["MB"] = static_cast<double>(bytes.size()) / 1e6;
  state.counters["MB/s"] =
      benchmark::Counter(static_cast<double>(bytes.size()) / 1e6, benchmark::Counter::kIsIterationInvariantRate);
}

void BM_ParseULog(benchmark::State& state) { run(state, ulog_log()); }
void BM_ParseULogStreamed(benchmark::State& state) { run(state, ulog_log(), Mode::Streamed); }
void BM_ParseDataFlash(benchmark::State& state) { run(state, dataflash_log()); }
void BM_ParseDataFlashStreamed(benchmark::State& state) { run(state, dataflash_log(), Mode::Streamed); }

void BM_ParseRealPx4Sample(benchmark::State& state) {
  static const std::string bytes = [] {
    std::ifstream in(std::string(SWINGLAB_REAL_LOGS_DIR) + "/px4-pyulog-sample/sample.ulg", std::ios::binary);
    std::ostringstream buffer;
    buffer << in.rdbuf();
    return buffer.str();
  }();
  if (bytes.empty()) {
    state.SkipWithError("../shared/real-logs/px4-pyulog-sample/sample.ulg not found");
    return;
  }
  run(state, bytes);
}

}  // namespace

BENCHMARK(BM_ParseULog)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_ParseULogStreamed)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_ParseDataFlash)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_ParseDataFlashStreamed)->Unit(benchmark::kMillisecond)->MinTime(2.0);
BENCHMARK(BM_ParseRealPx4Sample)->Unit(benchmark::kMillisecond);

SWINGLAB_BENCHMARK_MAIN()
