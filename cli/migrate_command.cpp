// `swinglab migrate-archive`: a whole archive copied from one database to
// another (a SQLite file into PostgreSQL, or any pair of the two).
#include "cli/commands.hpp"

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdint>
#include <iostream>
#include <memory>
#include <string>
#include <string_view>

#include "cli/cli_support.hpp"
#include "storage/store.hpp"

namespace swinglab::cli {
namespace {

// Logs between two progress lines on standard error.
constexpr std::int64_t kDefaultProgressEvery = 100;

struct MigrateOptions {
  std::string from;
  std::string to;
  bool resume = false;
  std::int64_t progress_every = kDefaultProgressEvery;
};

constexpr const char* kMigrateFooter =
    "Copies every log with its id, content hash, original bytes, samples, metadata, tags, upload time and\n"
    "stored analyses. Jobs are not copied: queued work is re-submitted (swinglab reprocess) on the new\n"
    "archive. The target must hold no logs. Each log is copied in its own transaction, so a copy that\n"
    "fails part-way leaves the logs before the failed one in the target: run it again with --resume.";

// The archive's name as printed: a password in a URL's user part or in its
// password= parameter is masked, since the lines end up in terminals and logs.
std::string printable(std::string name) {
  const std::size_t scheme = name.find("://");
  if (scheme == std::string::npos) return name;
  const std::size_t at = name.find('@', scheme);
  const std::size_t colon = name.find(':', scheme + 3);
  if (at != std::string::npos && colon != std::string::npos && colon < at) name.replace(colon + 1, at - colon - 1, "***");
  for (std::size_t key = name.find("password="); key != std::string::npos; key = name.find("password=", key + 1)) {
    const std::size_t value = key + std::string_view("password=").size();
    const std::size_t end = std::min(name.find('&', value), name.size());
    name.replace(value, end - value, "***");
  }
  return name;
}

void print_progress(const storage::ArchiveCopyProgress& progress) {
  std::cerr << "migrate-archive: " << progress.done << " of " << progress.total << " logs (" << progress.copied
            << " copied, " << progress.skipped << " already there)\n";
}

storage::Store open_source(const std::string& name) {
  storage::OpenOptions options;
  options.create_missing = false;  // a mistyped --from must not become an empty archive
  storage::Result<storage::Store> store = storage::Store::open(name, options);
  if (!store) throw CommandFailed("--from " + printable(name) + ": " + store.error().message);
  return std::move(*store);
}

void run_migrate(const MigrateOptions& options) {
  if (storage::same_database(options.from, options.to)) {
    throw CommandFailed("--from and --to name the same archive (" + printable(options.from) + ")", 2);
  }
  storage::Store source = open_source(options.from);
  storage::Store target = open_store(options.to);
  storage::ArchiveCopyOptions copy;
  copy.resume = options.resume;
  copy.progress_every = options.progress_every;
  copy.on_progress = print_progress;
  storage::Result<storage::ArchiveCopyProgress> copied = storage::copy_archive(source, target, copy);
  if (!copied) {
    // Without --resume a Conflict is the refusal of a non-empty target, before any write.
    const bool refused_target = copied.error().kind == storage::StorageError::Kind::Conflict && !options.resume;
    throw CommandFailed(copied.error().message +
                        (refused_target ? " (--resume goes on with an interrupted copy into it)"
                                        : "; the logs copied before it stay in " + printable(options.to) +
                                              ": run again with --resume to go on"));
  }
  std::cout << "migrated " << copied->copied << " logs, " << copied->analyses << " analyses from "
            << printable(options.from) << " to " << printable(options.to);
  if (copied->skipped > 0) std::cout << " (" << copied->skipped << " logs were already there)";
  std::cout << '\n';
}

}  // namespace

void add_migrate_archive_command(CLI::App& app) {
  auto options = std::make_shared<MigrateOptions>();
  CLI::App* command = app.add_subcommand("migrate-archive", "Copy a whole archive into another database");
  command->add_option("--from", options->from, std::string("Source archive: ") + kDatabaseOptionHelp)->required();
  command->add_option("--to", options->to, std::string("Target archive, empty: ") + kDatabaseOptionHelp)->required();
  command->add_flag("--resume", options->resume,
                    "Go on with an interrupted copy: skip logs already in the target with the same content hash");
  command->add_option("--progress-every", options->progress_every, "Logs between progress lines on standard error")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  command->footer(kMigrateFooter);
  command->callback([options] { run_migrate(*options); });
}

}  // namespace swinglab::cli
