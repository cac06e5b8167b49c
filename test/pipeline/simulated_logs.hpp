// Simulated logs and helpers shared by the pipeline tests: hand tumbles (three
// heading turns while pitch and roll wobble widely at unrelated rates, so the
// samples cover the sphere and the 3-D chain runs), a table as a loaded log,
// and the heading error against the simulator's truth. Header-only.
#pragma once

#include <cmath>
#include <cstddef>
#include <vector>

#include <Eigen/Core>

#include "core/sample_table.hpp"
#include "pipeline/analyze.hpp"
#include "simulation/simulator.hpp"

namespace swinglab::pipeline::testing {

// A hand tumbling the sensor: 6000 samples at 50 Hz over three turns, pitch
// through +-pitch_deg at 0.37 Hz and roll through +-roll_deg at 0.23 Hz, with
// relative noise of noise_sigma. The field and the iron are the caller's.
inline simulation::SwingSpec hand_tumble(double pitch_deg, double roll_deg, double noise_sigma) {
  simulation::SwingSpec spec;
  spec.sample_count = 6000;
  spec.sample_rate_hz = 50.0;
  spec.rotation.turns = 3.0;
  spec.attitude.pitch_wobble_deg = pitch_deg;
  spec.attitude.pitch_wobble_hz = 0.37;
  spec.attitude.roll_wobble_deg = roll_deg;
  spec.attitude.roll_wobble_hz = 0.23;
  spec.noise.sigma = noise_sigma;
  spec.noise.relative = true;
  return spec;
}

// A hand-held tumble through +-60 deg of pitch and +-80 deg of roll in a
// 500-unit field inclined 65 deg, with hard iron (250, -120, 60), no soft iron
// and 0.5 % noise.
inline simulation::SwingSpec wide_tumble() {
  simulation::SwingSpec spec = hand_tumble(60.0, 80.0, 0.005);
  spec.earth.horizontal = 500.0;
  spec.earth.inclination_deg = 65.0;
  spec.hard_iron = Eigen::Vector3d(250.0, -120.0, 60.0);
  return spec;
}

// A hand tumbling the sensor through +-90 deg of pitch and roll in a 200-unit
// field inclined 60 deg, with hard and soft iron and 0.2 % noise.
inline simulation::SwingSpec full_tumble() {
  simulation::SwingSpec spec = hand_tumble(90.0, 90.0, 0.002);
  spec.earth.horizontal = 200.0;
  spec.earth.inclination_deg = 60.0;
  spec.soft_iron << 1.06, 0.04, -0.02, 0.04, 0.95, 0.03, -0.02, 0.03, 1.01;
  spec.hard_iron = Eigen::Vector3d(120.0, -80.0, 45.0);
  return spec;
}

// The samples as a stored log would give them to analyze_log.
inline LoadedLog loaded(const SampleTable& table) {
  LoadedLog out;
  out.samples = table;
  return out;
}

// RMS of the wrapped difference between two heading series, in degrees.
inline double rms_heading_error(const std::vector<double>& a, const std::vector<double>& b) {
  double sum = 0.0;
  for (std::size_t i = 0; i < a.size(); ++i) {
    const double d = std::remainder(a[i] - b[i], 360.0);
    sum += d * d;
  }
  return std::sqrt(sum / static_cast<double>(a.size()));
}

}  // namespace swinglab::pipeline::testing
