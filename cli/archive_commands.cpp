// `swinglab import`, `swinglab logs` and `swinglab export`: the archive from the shell.
#include "cli/commands.hpp"

#include <CLI/CLI.hpp>

#include <cstdint>
#include <filesystem>
#include <iomanip>
#include <iostream>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "cli/cli_support.hpp"
#include "ingest/parse.hpp"
#include "storage/store.hpp"

namespace swinglab::cli {
namespace {

struct ImportOptions {
  std::vector<std::string> files;
  std::string db = kDefaultDatabasePath;
  std::string format = "auto";
  std::string case_label, device_id, platform, session_id, notes, unit;
  std::vector<std::string> tags;
  ReadFlags read;
  std::size_t max_bytes = ingest::kDefaultMaxBytes;
};

// A metadata field from the command line wins; otherwise the file's own
// metadata (JSON logs carry device, case, ...) fills it.
std::string pick(const std::string& flag, const ingest::ParsedLog& parsed, const char* key) {
  if (!flag.empty()) return flag;
  auto found = parsed.metadata.find(key);
  return found == parsed.metadata.end() ? std::string{} : found->second;
}

void run_import(const ImportOptions& options) {
  ReadFlags flags = options.read;
  flags.format = options.format;
  flags.unit = options.unit;
  ingest::ParseOptions read_options = parse_options_from(flags);
  read_options.max_bytes = options.max_bytes;
  storage::Store store = open_store(options.db);
  int refused = 0;
  for (const std::string& path : options.files) {
    const FileBytes bytes(path);
    std::expected<ingest::ParsedLog, ingest::ParseError> parsed = ingest::parse_log(bytes.view(), read_options);
    if (!parsed) {
      std::cerr << path << ": refused: " << parsed.error().message << '\n';
      ++refused;
      continue;
    }
    for (const ingest::ParseWarning& warning : parsed->warnings) {
      std::cerr << path << ": warning: " << warning.message << '\n';
    }
    storage::NewLog log;
    log.bytes = storage::LogBytes::borrowed(bytes.view());  // kept byte for byte, from the map
    log.samples = std::move(parsed->samples);
    log.metadata.file_name = std::filesystem::path(path).filename().string();
    log.metadata.source_format = std::string(ingest::to_string(parsed->format));
    log.metadata.unit = parsed->unit;  // --unit, canonical, else the file's
    log.metadata.column_mapping = ingest::format_column_mapping(read_options.column_mapping);
    if (read_options.time_unit) log.metadata.time_unit = std::string(ingest::to_string(*read_options.time_unit));
    if (read_options.instance) log.metadata.instance = static_cast<std::int64_t>(*read_options.instance);
    log.metadata.case_label = pick(options.case_label, *parsed, "case");
    log.metadata.device_id = pick(options.device_id, *parsed, "device");
    log.metadata.platform = pick(options.platform, *parsed, "platform");
    log.metadata.session_id = pick(options.session_id, *parsed, "session");
    log.metadata.notes = pick(options.notes, *parsed, "notes");
    log.metadata.tags = options.tags;
    // Queued here, analysed by the server's workers or `swinglab reprocess`.
    log.enqueue_analysis = true;
    storage::Result<storage::InsertOutcome> outcome = store.insert_log(log);
    if (!outcome) {
      std::cerr << path << ": not stored: " << outcome.error().message << '\n';
      ++refused;
      continue;
    }
    if (outcome->duplicate) {
      std::cout << path << ": already stored as log " << outcome->log.id << '\n';
      for (const std::string& difference : outcome->metadata_differences) {
        std::cout << "  metadata differs (kept the stored value): " << difference << '\n';
      }
      continue;
    }
    std::cout << path << ": stored as log " << outcome->log.id << " (" << outcome->log.sample_count
              << " samples, " << log.metadata.source_format << ")\n";
  }
  if (refused > 0) throw CommandFailed(std::to_string(refused) + " of " + std::to_string(options.files.size()) + " files refused");
}

struct ListOptions {
  std::string db = kDefaultDatabasePath;
  storage::LogFilter filter;
  std::string sort = "uploaded_at";
  bool ascending = false;
  std::int64_t limit = 50;
  std::int64_t offset = 0;
};

void run_list(const ListOptions& options) {
  std::optional<storage::SortField> sort_field = storage::sort_field_from_string(options.sort);
  if (!sort_field) throw CommandFailed("unknown --sort \"" + options.sort + "\"", 2);
  storage::Store store = open_store(options.db);
  storage::Result<storage::LogPage> page =
      store.find_logs(options.filter, storage::Sort{*sort_field, !options.ascending},
                      storage::Page{options.limit, options.offset});
  if (!page) throw CommandFailed(page.error().message);
  std::cout << std::left << std::setw(6) << "id" << std::setw(26) << "uploaded_at" << std::setw(12) << "case"
            << std::setw(14) << "device" << std::setw(14) << "session" << std::setw(9) << "samples"
            << "file\n";
  for (const storage::LogRecord& log : page->rows) {
    std::cout << std::left << std::setw(6) << log.id << std::setw(26) << log.uploaded_at << std::setw(12)
              << log.metadata.case_label << std::setw(14) << log.metadata.device_id << std::setw(14)
              << log.metadata.session_id << std::setw(9) << log.sample_count << log.metadata.file_name << '\n';
  }
  std::cout << page->rows.size() << " of " << page->total << " logs\n";
}

}  // namespace

void add_import_command(CLI::App& app) {
  auto options = std::make_shared<ImportOptions>();
  CLI::App* command = app.add_subcommand("import", "Store rotation log files in the archive");
  command->add_option("files", options->files, "Log files (CSV/TSV, JSON, HMR3000 NMEA, PX4 ULog, ArduPilot DataFlash)")->required()->check(CLI::ExistingFile);
  command->add_option("--db", options->db, kDatabaseOptionHelp)->envname("SWINGLAB_DB");
  command->add_option("--format", options->format, "auto, csv, json, nmea, ulog or dataflash");
  add_read_flags(*command, options->read, false);
  command->add_option("--max-bytes", options->max_bytes,
                      "Largest file to import (the archive keeps at most " + std::to_string(storage::kMaxStoredBytes) +
                          " bytes a file)")
      ->check(CLI::Range(std::size_t{1}, storage::kMaxStoredBytes))
      ->capture_default_str();
  command->add_option("--case", options->case_label, "Case label: original, hard_iron, soft_iron, combined or free text");
  command->add_option("--device", options->device_id, "Device id");
  command->add_option("--platform", options->platform, "Platform or vehicle");
  command->add_option("--session", options->session_id, "Session (swing campaign) id");
  command->add_option("--tag", options->tags, "Tag (repeatable)");
  command->add_option("--notes", options->notes, "Free-text notes");
  command->add_option("--unit", options->unit,
                      "Field unit (T, mT, uT, nT, G, mG, counts or counts*SCALE UNIT); replaces the file's");
  command->callback([options] { run_import(*options); });
}

void add_logs_command(CLI::App& app) {
  auto options = std::make_shared<ListOptions>();
  CLI::App* command = app.add_subcommand("logs", "List stored logs");
  command->add_option("--db", options->db, kDatabaseOptionHelp)->envname("SWINGLAB_DB");
  add_log_filter_options(*command, options->filter);
  command->add_option("--sort", options->sort, "uploaded_at, id, file_name, device_id, case_label, sample_count");
  command->add_flag("--asc", options->ascending, "Ascending order (default: descending)");
  command->add_option("--limit", options->limit, "Rows per page")->check(CLI::Range(std::int64_t{1}, storage::kMaxPageLimit));
  command->add_option("--offset", options->offset, "Rows to skip")->check(CLI::NonNegativeNumber);
  command->callback([options] { run_list(*options); });
}

void add_export_command(CLI::App& app) {
  struct ExportOptions {
    std::int64_t id = 0;
    std::string db = kDefaultDatabasePath;
    std::string output = "-";
  };
  auto options = std::make_shared<ExportOptions>();
  CLI::App* command = app.add_subcommand("export", "Write a stored log's original bytes back out, byte for byte");
  command->add_option("id", options->id, "Log id")->required();
  command->add_option("--db", options->db, kDatabaseOptionHelp)->envname("SWINGLAB_DB");
  command->add_option("-o,--output", options->output, "Output file (default: standard output)");
  command->callback([options] {
    storage::Store store = open_store(options->db);
    storage::Result<std::string> bytes = store.load_original(options->id);
    if (!bytes) throw CommandFailed(bytes.error().message);
    write_file_bytes(options->output, *bytes);
  });
}

}  // namespace swinglab::cli
