// A device's calibration over time: each swing's figures, and whether a swing's
// magnetic signature changed against the device's reference swing (its last
// analysed swing, or the one marked as the baseline).
//
// Every change is judged twice: against the combined uncertainty of the two fits
// (a named factor of sigmas), and against a practical floor in degrees of heading,
// so that a change the fits can resolve but no compass user would notice is not an
// alarm. Each figure is turned into degrees of heading by the physics of the seed
// paper (eq. 1-3):
//  * hard iron: a centre shift d against the horizontal field H turns the measured
//    vector by up to atan(d / H), the B and C terms;
//  * soft iron: the anisotropic part of S, q = e (cos 2 phi, sin 2 phi) with
//    e = (rx - ry) / (rx + ry), gives the quadrantal error of amplitude asin(e)
//    (the D and E terms); a uniform scale of both axes changes no heading and is
//    reported as a field-magnitude change only;
//  * A-E: the heading difference of two deviation curves is at most
//    |dA| + hypot(dB, dC) + hypot(dD, dE).
#pragma once

#include <cstddef>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "analysis/comparison.hpp"
#include "analysis/deviation.hpp"
#include "analysis/ellipse.hpp"
#include "analysis/ellipse_fit.hpp"

namespace swinglab::analysis {

// Three sigmas of the combined fit uncertainty: a noise-only history of 100
// swings, with three figures tested per swing, raises no alarm from the fits'
// scatter alone (two-sided 3-sigma: 0.27 % per test), and any real step the floor
// lets through is many sigmas large on a turntable log.
inline constexpr double kHistorySignificanceSigmas = 3.0;
// Half the seed paper's +-1 degree target: a change below it leaves a compensated
// compass within its tolerance.
inline constexpr double kHistoryHeadingFloorDeg = 0.5;
// A uniform change of the field magnitude above this share (1 %) is reported
// beside the result: a different site, unit or a shield, never a heading change.
inline constexpr double kFieldMagnitudeChangeFraction = 0.01;

struct ChangePolicy {
  double sigmas = kHistorySignificanceSigmas;
  double heading_floor_deg = kHistoryHeadingFloorDeg;
};

// One analysed swing of a device, as the history keeps it.
struct SwingFigures {
  Ellipse ellipse;
  EllipseUncertainty sigma;
  bool phi_determined = false;
  // A-E of the raw (before compensation) heading against the reference; absent
  // when the log had no reference heading.
  std::optional<SmithCoefficients> smith;
};

// The figures that decided, current minus reference, each in degrees of heading.
struct CalibrationChange {
  std::size_t reference_index = 0;  // index in the history of the swing compared against
  double center_shift = 0.0;        // |c - c0|, field units
  double center_shift_sigma = 0.0;  // its 1-sigma along the shift, from both fits
  double center_heading_deg = 0.0;  // atan(shift / H)
  double anisotropy_change = 0.0;   // |q - q0|, dimensionless
  double anisotropy_sigma = 0.0;
  double anisotropy_heading_deg = 0.0;  // asin(|q - q0|)
  double field_change_fraction = 0.0;   // mean radius / mean radius0 - 1
  std::optional<double> smith_heading_deg;  // bound of the A-E curves' difference
  std::optional<double> smith_sigma_deg;
  bool center_changed = false;
  bool anisotropy_changed = false;
  bool smith_changed = false;
  bool field_magnitude_changed = false;  // reported, never a calibration change alone
  Disturbance disturbance = Disturbance::Unchanged;
  // e.g. "centre moved 2.00 % of the field (1.15 deg of heading, 41 sigma)"
  std::string reason;

  bool changed() const { return center_changed || anisotropy_changed || smith_changed; }
};

// The current swing against a reference swing.
CalibrationChange compare_swings(const SwingFigures& reference, const SwingFigures& current,
                                 const ChangePolicy& policy = {});

// The history in time order; for every swing after the first, the change
// against its reference: the baseline when one at or before it is marked (the
// latest such), else the swing just before it. The first swing (and the
// baseline itself) has no reference: std::nullopt.
std::vector<std::optional<CalibrationChange>> detect_changes(std::span<const SwingFigures> history,
                                                             std::optional<std::size_t> baseline = std::nullopt,
                                                             const ChangePolicy& policy = {});

}  // namespace swinglab::analysis
