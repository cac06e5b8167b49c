// Case comparison against a baseline run (the seed paper's Table 1 and its
// reading): ellipse changes, zero offset and relative error against the
// baseline's zero, and a hard/soft-iron classification with the deciding figures.
#pragma once

#include <string>
#include <string_view>
#include <vector>

#include "analysis/deviation.hpp"
#include "analysis/ellipse.hpp"
#include "analysis/ellipse_fit.hpp"
#include "analysis/swing_analysis.hpp"

namespace swinglab::analysis {

// Thresholds, with Table 1 as their basis (baseline radius ~6460 raw units):
//  * a semi-axis change counts when it exceeds max(3 sigma, 0.5% of the baseline
//    mean radius): with 3600 samples a radius' sigma is < 1 unit, while the hard-
//    iron rows move the radii by at most 9.2 units (0.15%) and the iron-block rows
//    by 54 to 650 units (0.8% to 10%);
//  * the axis ratio change counts above max(3 sigma, 0.005) for the same reason;
//  * a centre move counts as hard iron when it exceeds max(3 sigma, 25% of the
//    baseline mean radius): the iron block moves the centre by 3.7% and 13.7% of
//    the radius (rows 4-5), the magnets by 81% to 95% (rows 2, 3, 6).
inline constexpr double kRadiusChangeFraction = 0.005;
inline constexpr double kAxisRatioChange = 0.005;
inline constexpr double kCenterMoveFraction = 0.25;
inline constexpr double kSignificanceSigmas = 3.0;

enum class Disturbance {
  Unchanged,  // like the baseline: neither centre nor radii changed
  HardIron,   // centre moved, radii unchanged
  SoftIron,   // radii or axis ratio changed, centre moved less than a magnet would
  Combined,   // both
};

inline constexpr Disturbance kDisturbances[] = {Disturbance::Unchanged, Disturbance::HardIron, Disturbance::SoftIron,
                                                Disturbance::Combined};

// One Table-1 row: the fitted ellipse with its sigmas.
struct CaseRow {
  std::string name;
  Ellipse ellipse;
  EllipseUncertainty sigma;
  double axis_ratio = 1.0;
  bool phi_determined = false;
};

// The figures that decided the classification, case minus baseline.
struct CaseChange {
  double center_shift = 0.0;        // |c - c0|, input units
  double center_shift_sigma = 0.0;  // its 1-sigma from both fits
  double center_shift_pct = 0.0;    // of the baseline mean radius
  double center_threshold = 0.0;    // what center_shift had to exceed
  double drx = 0.0;                 // rx - rx0
  double dry = 0.0;
  double drx_sigma = 0.0;
  double dry_sigma = 0.0;
  double radius_threshold_rx = 0.0;  // what |drx| had to exceed
  double radius_threshold_ry = 0.0;
  double daxis_ratio = 0.0;          // ratio - ratio0
  double axis_ratio_threshold = 0.0;
  double dphi = 0.0;                 // phi - phi0 wrapped to (-pi/2, pi/2]; meaningful only if both determined
  bool center_moved = false;
  bool radii_changed = false;        // a semi-axis or the axis ratio changed
};

struct CaseComparison {
  CaseRow row;
  CaseChange change;
  // The case's compensated deviation with the reference zero set by the baseline
  // (the paper's zero offset and relative error of each run).
  DeviationStats against_baseline;
  Disturbance disturbance = Disturbance::Unchanged;
  std::string reason;  // e.g. "centre moved 94.2% of the radius (> 25%); radii changed 0.14% (<= 0.5%)"
};

struct ComparisonTable {
  CaseRow baseline;
  double baseline_zero_deg = 0.0;    // baseline_zero_deg() of the baseline analysis
  DeviationStats baseline_deviation;  // the baseline against its own zero (mean 0)
  std::vector<CaseComparison> cases;  // in the order given
};

// A named analysis to compare; the pointer must outlive the call.
struct NamedAnalysis {
  std::string_view name;
  const SwingAnalysis* analysis = nullptr;
};

// Compares every case with the baseline. Never fails for valid analyses; a null
// analysis pointer is a programming error (std::invalid_argument).
ComparisonTable compare_cases(const NamedAnalysis& baseline, const std::vector<NamedAnalysis>& cases);

std::string_view to_string(Disturbance disturbance);

}  // namespace swinglab::analysis
