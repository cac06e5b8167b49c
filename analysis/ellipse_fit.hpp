// Ellipse fit of the horizontal field: the ellipse-specific direct fit
// (Fitzgibbon, Pilu & Fisher 1999, in the stable form of Halir & Flusser 1998),
// refined geometrically with a robust loss, with parameter uncertainties, the
// heading error they predict, outliers, fit quality and angular coverage.
#pragma once

#include <array>
#include <cstddef>
#include <expected>
#include <span>
#include <string>
#include <vector>

#include <Eigen/Core>

#include "analysis/ellipse.hpp"

namespace swinglab::analysis {

enum class FitErrorKind {
  TooFewPoints,          // fewer than 5 usable samples
  NonFinite,             // a NaN or infinite coordinate, or moments that overflow (a 1e308 outlier)
  DegenerateSpread,      // the points barely move: a static sensor
  Collinear,             // the points lie on a line or the scatter is singular
  NotAnEllipse,          // the best conic is a hyperbola or parabola
  InsufficientCoverage,  // the samples cover too little of the turn: the predicted heading error is too large
};

struct FitError {
  FitErrorKind kind;
  std::string message;  // fixed wording per kind plus the figures that decided it
};

// One standard deviation of each geometric parameter, in input units (phi in rad).
struct EllipseUncertainty {
  double cx = 0.0;
  double cy = 0.0;
  double rx = 0.0;
  double ry = 0.0;
  double phi = 0.0;
};

// How much of the turn the samples cover, seen from the fitted centre.
struct Coverage {
  static constexpr int kSectorCount = 36;  // 10-degree sectors
  std::array<std::size_t, kSectorCount> samples_per_sector{};  // sector k spans [10k, 10k+10) deg
  int occupied_sectors = 0;
  double largest_gap_deg = 0.0;  // widest empty arc between consecutive samples
  bool full_turn = false;        // every sector occupied
};

struct EllipseFit {
  Ellipse ellipse;
  // Conic a x^2 + b xy + c y^2 + d x + e y + f = 0 in input coordinates,
  // scaled so that 4ac - b^2 = 1 (the Fitzgibbon constraint).
  std::array<double, 6> conic{};
  // Linearised 1-sigma of the refined fit: sigma^2 (J'WJ)^-1 with J the Sampson
  // residual's Jacobian in (cx, cy, rx, ry, phi), W the robust weights and
  // sigma^2 = sum w r^2 / (sum w - 5), never below (0.1% of the mean radius)^2,
  // the model's own limit. sigma.phi is capped at pi/sqrt(12) (phi uniform over
  // its range: a circle).
  EllipseUncertainty sigma;
  // Worst 1-sigma heading error over a full turn (deg) that sigma's covariance
  // predicts for the compensated heading, its constant part removed.
  double predicted_heading_error_deg = 0.0;
  // Samples the robust loss gave zero weight (residual beyond 4.685 robust
  // sigma), ascending indices into the input; they are left out of the fit.
  std::vector<std::size_t> outliers;
  double rms_residual = 0.0;      // RMS geometric (Sampson) distance of the inliers, input units
  double rms_residual_pct = 0.0;  // the same as % of the mean radius (rx + ry) / 2
  double axis_ratio = 1.0;        // rx / ry >= 1
  // false when phi's uncertainty makes it meaningless: sigma.phi > 2 deg, or
  // axis_ratio - 1 < 2% (below that the orientation is set by effects the model
  // does not contain -- sensor cross-axis and nonlinearity, turntable tilt --
  // which is why the seed paper's phi jumps between repeated runs, Table 1
  // rows 1-3), or exactly 5 points.
  bool phi_determined = false;
  std::size_t point_count = 0;
  Coverage coverage;
};

struct FitOptions {
  // false: the direct fit alone, its covariance from the plain Sampson residuals
  // (no outliers); for comparison and benchmarks.
  bool refine = true;
  // Threads the passes over the samples may run on: 0 one per hardware thread,
  // N at most N. Fewer where the samples are few (analysis/parts.hpp: one per
  // 65,536 samples, so a 3,600-sample log starts none) and at most 32. The
  // result does not depend on it: the samples are summed in parts of a fixed
  // size, and the parts' sums added in order.
  std::size_t threads = 0;
};

// Fits the ellipse to the points (columns of a 2xN matrix, e.g. mx; my): the
// direct fit, then Levenberg-Marquardt on the Sampson distances with Tukey
// weights (ellipse_refine.hpp). Returns the canonical ellipse with
// uncertainties, outliers, quality and coverage, or a FitError naming why no
// ellipse is determined (never NaN, never a fallback). Refusals beyond the
// obvious, on the direct fit: DegenerateSpread when the RMS Sampson residual
// exceeds 25% of the points' RMS spread (a static sensor's noise blob);
// NotAnEllipse when a hyperbola/parabola fits with under half that residual;
// InsufficientCoverage when the residual exceeds 25% of the minor semi-axis (a
// thin ellipse hugging a noisy short arc); and on the refined fit:
// InsufficientCoverage when the predicted heading error exceeds 1 deg, quoting
// it (a short arc). Memory: independent of N (histograms for the robust
// scale and coverage bins, per thread) but for the outliers' indices and the
// parts' sums (a few hundred bytes per 16,384 samples).
std::expected<EllipseFit, FitError> fit_ellipse(Eigen::Ref<const Eigen::Matrix2Xd> points, FitOptions options = {});

// Coverage of the points around a given centre (used by fit_ellipse). Never fails;
// no points give largest_gap_deg = 360. The gap is exact above 0.1 deg (fixed bins),
// to within 1e-9 deg. threads as in FitOptions.
Coverage angular_coverage(Eigen::Ref<const Eigen::Matrix2Xd> points, const Eigen::Vector2d& center,
                          std::size_t threads = 0);

}  // namespace swinglab::analysis
