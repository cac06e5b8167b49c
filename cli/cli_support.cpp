// File and database helpers for the subcommands.
#include "cli/cli_support.hpp"

#include <CLI/CLI.hpp>

#include <cerrno>
#include <cstring>
#include <fstream>
#include <iostream>
#include <iterator>
#include <sstream>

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

}  // namespace swinglab::cli
