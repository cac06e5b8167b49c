// `swinglab reprocess`: re-analyse the matching stored logs with the current
// analysis version, offline, on the same database the server uses.
#include "cli/commands.hpp"

#include <CLI/CLI.hpp>
#include <unistd.h>

#include <cstdint>
#include <cstdio>
#include <iostream>
#include <expected>
#include <memory>
#include <optional>
#include <string>
#include <utility>

#include "cli/cli_support.hpp"
#include "pipeline/batch.hpp"
#include "storage/store.hpp"

namespace swinglab::cli {
namespace {

struct ReprocessOptions {
  std::string db = kDefaultDatabasePath;
  storage::LogFilter filter;
  std::string parameters;  // JSON, as POST /reprocess takes it
};

// Width of the terminal progress bar, in characters: fits an 80-column line
// with the counts beside it.
constexpr int kBarWidth = 40;
// Without a terminal (logs, CI) one line per this many percent keeps the output short.
constexpr std::int64_t kLinePercentStep = 10;

// Draws the progress on stderr: a redrawn bar on a terminal, else a line per 10%.
class ProgressPrinter {
 public:
  ProgressPrinter() : tty_(isatty(STDERR_FILENO) == 1) {}

  void update(const storage::JobProgress& progress) {
    const std::int64_t percent = progress.total > 0 ? progress.done * 100 / progress.total : 100;
    if (tty_) {
      if (percent == last_percent_ && progress.done != progress.total) return;
      last_percent_ = percent;
      const int filled = static_cast<int>(percent * kBarWidth / 100);
      std::string bar(static_cast<std::size_t>(filled), '#');
      bar.append(static_cast<std::size_t>(kBarWidth - filled), '-');
      std::fprintf(stderr, "\r[%s] %3lld%% %lld/%lld logs, %lld failed", bar.c_str(), static_cast<long long>(percent),
                   static_cast<long long>(progress.done), static_cast<long long>(progress.total),
                   static_cast<long long>(progress.failed));
      drawn_ = true;
      return;
    }
    const std::int64_t step = percent / kLinePercentStep * kLinePercentStep;
    if (step <= last_percent_) return;
    last_percent_ = step;
    std::fprintf(stderr, "reprocess: %lld%% (%lld/%lld logs, %lld failed)\n", static_cast<long long>(step),
                 static_cast<long long>(progress.done), static_cast<long long>(progress.total),
                 static_cast<long long>(progress.failed));
  }

  void finish() {
    if (tty_ && drawn_) std::fputc('\n', stderr);
  }

 private:
  bool tty_;
  bool drawn_ = false;
  std::int64_t last_percent_ = -1;
};

void run_reprocess(const ReprocessOptions& options) {
  std::expected<pipeline::ReprocessRequest, pipeline::ParametersError> parsed =
      pipeline::parse_reprocess_request(options.parameters.empty() ? std::string{}
                                                                        : "{\"parameters\":" + options.parameters + "}");
  if (!parsed) throw CommandFailed("--parameters: " + parsed.error().message, 2);
  pipeline::ReprocessRequest request = std::move(*parsed);
  request.filter = options.filter;

  storage::Store store = open_store(options.db);
  ProgressPrinter printer;
  pipeline::BatchCallbacks callbacks;
  callbacks.on_progress = [&printer](const storage::JobProgress& progress) { printer.update(progress); };
  callbacks.analysis_threads = 0;  // every core
  std::expected<pipeline::BatchResult, pipeline::PipelineError> batch =
      pipeline::run_batch(store, request, {}, callbacks);
  printer.finish();
  if (!batch) {
    throw command_failed(batch.error(), "reprocess failed: " + std::string(pipeline::to_string(batch.error().kind)) + ": ");
  }
  const storage::JobProgress& progress = batch->progress;
  std::cout << "reprocessed " << progress.done << " of " << progress.total << " logs with analysis version "
            << analysis::kAnalysisVersion << ": " << (progress.done - progress.failed) << " analysed, "
            << progress.failed << " failed\n";
  for (const pipeline::BatchFailure& failure : batch->failures) {
    std::cout << "  log " << failure.log_id << ": " << failure.message << '\n';
  }
  if (static_cast<std::int64_t>(batch->failures.size()) < progress.failed) {
    std::cout << "  ... and " << (progress.failed - static_cast<std::int64_t>(batch->failures.size()))
              << " more\n";
  }
}

}  // namespace

void add_reprocess_command(CLI::App& app) {
  auto options = std::make_shared<ReprocessOptions>();
  CLI::App* command = app.add_subcommand(
      "reprocess", "Re-analyse the matching stored logs with the current analysis version (offline)");
  command->add_option("--db", options->db, kDatabaseOptionHelp)->envname("SWINGLAB_DB");
  add_log_filter_options(*command, options->filter);
  command->add_option("--parameters", options->parameters,
                      "Analysis parameters as JSON, e.g. {\"reference_mode\":\"uniform_rotation\",\"axes\":\"x,y\"}");
  command->callback([options] { run_reprocess(*options); });
}

}  // namespace swinglab::cli
