// `swinglab simulate`: writes a simulated rotation log with known truth as the
// canonical CSV that `analyze` and `import` read.
#include "cli/commands.hpp"

#include <CLI/CLI.hpp>

#include <cstdint>
#include <iostream>
#include <memory>
#include <optional>
#include <sstream>
#include <string>
#include <vector>

#include "cli/cli_support.hpp"
#include "core/sample_table.hpp"
#include "ingest/parse.hpp"
#include "simulation/presets.hpp"
#include "simulation/simulator.hpp"

namespace swinglab::cli {
namespace {

struct SimulateOptions {
  std::string case_name = "original";
  std::uint64_t seed = 1;
  std::string output = "-";
  std::optional<std::size_t> samples;
  std::optional<double> noise_fraction;
  std::optional<double> turns;
  std::optional<double> start_heading_deg;
  bool counter_clockwise = false;
  std::optional<double> rate_modulation;
  std::optional<double> outlier_fraction;
  std::optional<double> reference_offset_deg;
  std::optional<double> reference_noise_deg;
  std::optional<double> pitch_deg;
  std::optional<double> roll_deg;
  std::vector<std::string> channels;
  std::string unit;
};

std::string preset_list() {
  std::string names;
  for (std::string_view name : simulation::preset_names()) {
    if (!names.empty()) names += ", ";
    names += name;
  }
  return names;
}

// Keeps only the requested channels, so examples can be the level 2-D log the
// paper recorded (t, mx, my, heading_ref) rather than every simulated column.
SampleTable select_channels(SampleTable table, const std::vector<std::string>& names) {
  if (names.empty()) return table;
  SampleTable selected;
  for (const std::string& name : names) {
    std::optional<Channel> channel = channel_from_name(name);
    if (!channel) throw CommandFailed("unknown channel \"" + name + "\" in --channels", 2);
    selected[*channel] = std::move(table[*channel]);
  }
  if (!selected.has(Channel::mx) || !selected.has(Channel::my)) {
    throw CommandFailed("--channels must include mx and my", 2);
  }
  return selected;
}

void run_simulate(const SimulateOptions& options) {
  std::expected<simulation::SwingSpec, simulation::SimulationError> spec = simulation::preset(options.case_name);
  if (!spec) throw CommandFailed("unknown --case \"" + options.case_name + "\" (" + preset_list() + ")", 2);
  if (options.samples) spec->sample_count = *options.samples;
  if (options.noise_fraction) {
    spec->noise.sigma = *options.noise_fraction;
    spec->noise.relative = true;
  }
  if (options.turns) spec->rotation.turns = *options.turns;
  if (options.start_heading_deg) spec->rotation.start_heading_deg = *options.start_heading_deg;
  if (options.counter_clockwise) spec->rotation.clockwise = false;
  if (options.rate_modulation) spec->rotation.rate_modulation = *options.rate_modulation;
  if (options.outlier_fraction) {
    spec->noise.outlier_fraction = *options.outlier_fraction;
    if (spec->noise.outlier_size == 0.0) spec->noise.outlier_size = 0.3;  // 30% of the radius: clearly off the ellipse
  }
  if (options.pitch_deg) spec->attitude.pitch_deg = *options.pitch_deg;
  if (options.roll_deg) spec->attitude.roll_deg = *options.roll_deg;
  if (options.reference_offset_deg) spec->reference.offset_deg = *options.reference_offset_deg;
  if (options.reference_noise_deg) spec->reference.noise_deg = *options.reference_noise_deg;

  std::expected<simulation::SimulatedLog, simulation::SimulationError> log = simulation::simulate(*spec, options.seed);
  if (!log) throw CommandFailed(log.error().message, 2);
  SampleTable table = select_channels(std::move(log->table), options.channels);
  std::ostringstream header;
  const analysis::Ellipse& truth = log->truth.horizontal_ellipse;
  header << "# swinglab simulate --case " << options.case_name << " --seed " << options.seed << "\n"
         << "# truth ellipse (rx >= ry, phi in rad): cx=" << truth.center.x() << " cy=" << truth.center.y()
         << " rx=" << truth.rx << " ry=" << truth.ry << " phi=" << truth.phi << "\n";
  write_file_bytes(options.output, header.str() + ingest::write_csv(table, options.unit));
}

}  // namespace

void add_simulate_command(CLI::App& app) {
  auto options = std::make_shared<SimulateOptions>();
  CLI::App* command = app.add_subcommand("simulate", "Write a simulated rotation log with known truth (CSV)");
  command->add_option("--case", options->case_name, "Preset: " + preset_list())->capture_default_str();
  command->add_option("--seed", options->seed, "Random seed (same seed, same file)")->capture_default_str();
  command->add_option("-o,--output", options->output, "Output file (default: standard output)");
  command->add_option("--samples", options->samples, "Number of samples")->check(CLI::PositiveNumber);
  command->add_option("--noise", options->noise_fraction, "Noise sigma as a fraction of the radius")->check(CLI::NonNegativeNumber);
  command->add_option("--turns", options->turns, "Turns (fraction = partial arc)")->check(CLI::PositiveNumber);
  command->add_option("--start-heading", options->start_heading_deg, "True heading of the first sample, degrees");
  command->add_flag("--ccw", options->counter_clockwise, "Rotate counter-clockwise");
  command->add_option("--rate-modulation", options->rate_modulation, "Non-uniform speed: relative rate modulation in [0, 1)");
  command->add_option("--outliers", options->outlier_fraction, "Share of samples replaced by outliers")->check(CLI::Range(0.0, 1.0));
  command->add_option("--reference-offset", options->reference_offset_deg, "Constant offset of the reference column, degrees");
  command->add_option("--reference-noise", options->reference_noise_deg, "Noise of the reference column, degrees");
  command->add_option("--pitch", options->pitch_deg, "Constant pitch of the sensor, degrees (nose up positive)");
  command->add_option("--roll", options->roll_deg, "Constant roll of the sensor, degrees (right side down positive)");
  command->add_option("--channels", options->channels, "Channels to write (default all), e.g. t,mx,my,heading_ref")->delimiter(',');
  command->add_option("--unit", options->unit, "Field unit written into the header");
  command->callback([options] { run_simulate(*options); });
}

}  // namespace swinglab::cli
