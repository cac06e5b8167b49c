// Small helpers shared by the subcommands: files in and out, opening the store.
#pragma once

#include <optional>
#include <string>
#include <string_view>

#include "cli/commands.hpp"
#include "ingest/parse.hpp"
#include "ingest/source.hpp"
#include "io/mapped_file.hpp"
#include "pipeline/error.hpp"
#include "storage/store.hpp"

namespace CLI {
class App;
}

namespace swinglab::cli {

// The database used when --db is not given (and SWINGLAB_DB is unset).
inline constexpr const char* kDefaultDatabasePath = "swinglab.db";
// The help of every --db: the archive is a SQLite file or a PostgreSQL database.
inline constexpr const char* kDatabaseOptionHelp =
    "SQLite database file, or a PostgreSQL URL (postgresql://user@host/db)";

// How to read log files, from --format, --map, --time-unit, --unit and
// --instance (docs/log-formats.md); throws CommandFailed (exit 2) naming the
// flag and the position of a mistake.
struct ReadFlags {
  std::string format = "auto";
  std::string map;        // "mx:mag_x,my:mag_y" or positions "mx:2,my:3"
  std::string time_unit;  // s, ms, us, ns
  std::string unit;       // a field unit of the closed set
  std::optional<std::size_t> instance;
};
ingest::ParseOptions parse_options_from(const ReadFlags& flags);
// Adds --map, --time-unit and --instance (and --unit when with_unit) to a command.
void add_read_flags(CLI::App& command, ReadFlags& flags, bool with_unit);

// The whole file as bytes; throws CommandFailed naming the file when it cannot be read.
std::string read_file_bytes(const std::string& path);

// A log file's bytes for the parsers without a copy: a regular file is
// memory-mapped read-only (its pages are read as the parser reaches them and
// can be dropped by the kernel again, so a file adds at most its own size to
// the peak memory), anything else (a pipe, a device) is read into memory.
// Throws CommandFailed naming the file when it cannot be opened or read.
class FileBytes {
 public:
  explicit FileBytes(const std::string& path);

  std::string_view view() const { return buffer_.empty() ? map_.view() : std::string_view(buffer_); }

 private:
  io::MappedFile map_;
  std::string buffer_;
};

// A log file read a chunk at a time as the parser moves on ("-" is standard
// input): memory is the parser's window, not the file, and a pipe works as
// well as a file. Throws CommandFailed naming the file when it cannot be opened.
class StreamedFile {
 public:
  explicit StreamedFile(const std::string& path);
  ~StreamedFile();
  StreamedFile(const StreamedFile&) = delete;
  StreamedFile& operator=(const StreamedFile&) = delete;

  ingest::ByteSource& source() { return source_; }

 private:
  int fd_;
  bool owned_;
  ingest::DescriptorSource source_;
};

// Writes bytes to path ("-" = standard output); throws CommandFailed on failure.
void write_file_bytes(const std::string& path, const std::string& bytes);

// Opens (and migrates) the database; throws CommandFailed with the storage message.
storage::Store open_store(const std::string& path);

// The one mapping of a pipeline failure to the CLI: the message after the
// context (e.g. the file name), exit code 1.
CommandFailed command_failed(const pipeline::PipelineError& error, const std::string& context = {});

// Registers the log filter flags (--device, --platform, --case, --session, --tag,
// --from, --to, --text) on a command; each given flag sets its field of filter.
void add_log_filter_options(CLI::App& command, storage::LogFilter& filter);

}  // namespace swinglab::cli
