// Named simulation presets: the six cases of the seed paper's Table 1 and a
// strong lab-fixed dipole that no ellipse map can undo.
#pragma once

#include <array>
#include <expected>
#include <span>
#include <string_view>

#include "analysis/ellipse.hpp"
#include "simulation/simulator.hpp"

namespace swinglab::simulation {

// One row of Table 1 as printed (the paper's raw sensor scale; phi in rad). Rx is
// the axis along phi, which is not always the longer one (see "combined").
struct Table1Row {
  std::string_view name;
  double cx;
  double cy;
  double rx;
  double ry;
  double phi;
};

inline constexpr std::array<Table1Row, 6> kTable1 = {{
    {"original", -287.8, -310.8, 6497.2, 6427.7, 0.7},
    {"hard1", 480.8, 5734.0, 6491.1, 6436.9, -0.2},
    {"hard2", 4665.3, -1940.8, 6494.4, 6434.3, 0.6},
    {"soft1", -261.7, -72.1, 7140.4, 7083.2, 0.9},
    {"soft2", -104.0, 558.5, 6550.9, 6218.3, 0.3},
    {"combined", -627.8, 5847.4, 7196.0, 7246.8, 0.8},
}};

// Relative noise of every preset: 0.5% of the mean radius (issue 2's test setting).
inline constexpr double kPresetNoiseFraction = 0.005;
inline constexpr std::size_t kPresetSampleCount = 3600;

// All preset names: the six Table 1 cases, then "dipole".
std::span<const std::string_view> preset_names();

// The spec of a preset: 3600 samples at 10 Hz, one uniform clockwise turn from
// north, level, noise 0.5% of the radius, a heading_ref column (turntable angle).
// Table 1 cases use S = R(phi) diag(Rx, Ry) R(-phi) / H on the horizontal axes and
// h = (Cx, Cy, 0), so the noise-free (mx, my) lie exactly on the row's ellipse.
// "dipole" is the original case plus a strong lab-fixed dipole off the sensor's
// path, leaving a heading-dependent error of more than 10 deg after ellipse
// compensation. Returns InvalidSpec for an unknown name.
std::expected<SwingSpec, SimulationError> preset(std::string_view name);

// The row's ellipse in the canonical form of analysis::Ellipse (rx >= ry,
// phi in (-pi/2, pi/2]): what a fit of the preset should recover.
analysis::Ellipse canonical(const Table1Row& row);

}  // namespace swinglab::simulation
