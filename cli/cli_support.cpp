// File and database helpers for the subcommands.
#include "cli/cli_support.hpp"

#include <CLI/CLI.hpp>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>

#include <fcntl.h>
#include <unistd.h>

#include "cli/commands.hpp"

namespace swinglab::cli {

std::string read_file_bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  if (!in) throw CommandFailed(path + ": cannot open: " + std::strerror(errno));
  std::ostringstream bytes;
  bytes << in.rdbuf();
  if (in.bad()) throw CommandFailed(path + ": read failed");
  return std::move(bytes).str();
}

FileBytes::FileBytes(const std::string& path) {
  std::expected<io::MappedFile, io::MappedFile::Error> mapped = io::MappedFile::open(path);
  if (mapped) {
    map_ = std::move(*mapped);
  } else if (mapped.error().not_regular) {
    buffer_ = read_file_bytes(path);
  } else {
    throw CommandFailed(path + ": " + mapped.error().message);
  }
}

namespace {

int open_for_reading(const std::string& path) {
  if (path == "-") return STDIN_FILENO;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw CommandFailed(path + ": cannot open: " + std::strerror(errno));
  return fd;
}

}  // namespace

StreamedFile::StreamedFile(const std::string& path)
    : fd_(open_for_reading(path)), owned_(path != "-"), source_(fd_) {}

StreamedFile::~StreamedFile() {
  if (owned_) ::close(fd_);
}

void write_file_bytes(const std::string& path, const std::string& bytes) {
  if (path == "-") {
    std::cout.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
    std::cout.flush();
    if (!std::cout) throw CommandFailed("writing to standard output failed");
    return;
  }
  std::ofstream out(path, std::ios::binary | std::ios::trunc);
  if (!out) throw CommandFailed(path + ": cannot create: " + std::strerror(errno));
  out.write(bytes.data(), static_cast<std::streamsize>(bytes.size()));
  out.close();
  if (!out) throw CommandFailed(path + ": write failed");
}

storage::Store open_store(const std::string& path) {
  storage::Result<storage::Store> store = storage::Store::open(path);
  if (!store) throw CommandFailed(path + ": " + store.error().message);
  return std::move(*store);
}

CommandFailed command_failed(const pipeline::PipelineError& error, const std::string& context) {
  return CommandFailed(context + error.message);
}

void add_log_filter_options(CLI::App& command, storage::LogFilter& filter) {
  command.add_option("--device", filter.device, "Only this device");
  command.add_option("--platform", filter.platform, "Only this platform");
  command.add_option("--case", filter.case_label, "Only this case label");
  command.add_option("--session", filter.session, "Only this session");
  command.add_option("--tag", filter.tag, "Only logs with this tag");
  command.add_option("--from", filter.uploaded_from, "Uploaded at or after (ISO-8601)");
  command.add_option("--to", filter.uploaded_to, "Uploaded before (ISO-8601)");
  command.add_option("--text", filter.text, "Substring of the file name or notes");
}

ingest::ParseOptions parse_options_from(const ReadFlags& flags) {
  ingest::ParseOptions options;
  std::optional<ingest::LogFormat> format = ingest::from_string(flags.format);
  if (!format) {
    throw CommandFailed("unknown --format \"" + flags.format + "\" (auto, csv, json, nmea, ulog, dataflash)", 2);
  }
  options.format = *format;
  if (!flags.map.empty()) {
    std::expected<ingest::ColumnMapping, ingest::ParseError> mapping = ingest::parse_column_mapping(flags.map);
    if (!mapping) throw CommandFailed("--map: " + mapping.error().message, 2);
    options.column_mapping = std::move(*mapping);
  }
  if (!flags.time_unit.empty()) {
    std::optional<ingest::TimeUnit> unit = ingest::time_unit_from_string(flags.time_unit);
    if (!unit) throw CommandFailed("--time-unit \"" + flags.time_unit + "\" is not s, ms, us or ns", 2);
    options.time_unit = *unit;
  }
  if (!flags.unit.empty()) {
    std::expected<std::string, std::string> unit = ingest::normalize_unit(flags.unit);
    if (!unit) throw CommandFailed("--unit: " + unit.error(), 2);
    options.unit = *unit;
  }
  options.instance = flags.instance;
  return options;
}

void add_read_flags(CLI::App& command, ReadFlags& flags, bool with_unit) {
  command.add_option("--map", flags.map,
                     "Column mapping, e.g. mx:mag_x,my:mag_y,ref:heading or by position mx:2,my:3");
  command.add_option("--time-unit", flags.time_unit, "Clock of the time column: s, ms, us or ns");
  command.add_option("--instance", flags.instance, "ULog/DataFlash magnetometer instance (default: the first)");
  if (with_unit) {
    command.add_option("--unit", flags.unit, "Field unit: T, mT, uT, nT, G, mG, counts or counts*SCALE UNIT");
  }
}

}  // namespace swinglab::cli
