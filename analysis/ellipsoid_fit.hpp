// Three-axis magnetometer calibration: ellipsoid-specific direct least squares
// (Li & Griffiths 2004) with a magcal-like model ladder (sphere, axis-aligned,
// full symmetric), field-magnitude residuals and coverage of the sphere.
#pragma once

#include <array>
#include <cstddef>
#include <expected>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include <Eigen/Core>

namespace swinglab::analysis {

enum class EllipsoidErrorKind {
  TooFewPoints,      // fewer samples than the full quadric has coefficients
  NonFinite,         // a NaN or infinite coordinate
  DegenerateSpread,  // no surface in the samples: a static sensor, spread by noise only
  Planar,            // rotation about one axis only: no 3-D information
  ThinCoverage,      // too few directions of the sphere sampled (says which are missing)
};

struct EllipsoidError {
  EllipsoidErrorKind kind;
  std::string message;  // fixed wording per kind plus the figures that decided it
};

// The ladder of calibration models, from fewest to most parameters.
enum class EllipsoidModel {
  Sphere,    // hard iron only: A = I (4 parameters: b, field magnitude)
  Diagonal,  // hard iron and per-axis gain: A diagonal (6 parameters)
  Full,      // hard iron and symmetric soft iron (9 parameters)
};

// |A·(m − b)| − field_magnitude over the samples, in the input unit.
struct MagnitudeResidual {
  double mean = 0.0;     // mean of |corrected| − field_magnitude (bias)
  double std = 0.0;      // standard deviation of |corrected|
  double rms = 0.0;      // RMS of |corrected| − field_magnitude
  double max_abs = 0.0;  // largest |(|corrected| − field_magnitude)|
  double pct = 0.0;      // rms as % of field_magnitude
};

// One fitted model: corrected = soft_iron · (m − hard_iron) lies on the sphere of
// radius field_magnitude. soft_iron is symmetric positive definite with
// det = 1, so it reshapes the ellipsoid without changing its volume and
// field_magnitude is the geometric mean of the ellipsoid's semi-axes.
struct EllipsoidCalibration {
  EllipsoidModel model = EllipsoidModel::Full;
  Eigen::Vector3d hard_iron = Eigen::Vector3d::Zero();
  Eigen::Matrix3d soft_iron = Eigen::Matrix3d::Identity();
  double field_magnitude = 0.0;
  Eigen::Vector3d semi_axes = Eigen::Vector3d::Zero();  // descending, input unit
  int parameter_count = 0;
  MagnitudeResidual residual;
};

// Occupancy of an equal-area partition of the unit sphere: kBands latitude
// bands of equal height in z (so equal area, Archimedes) times kSectors equal
// longitude sectors, seen from the fitted centre after correction.
struct SphereCoverage {
  static constexpr int kBands = 8;
  static constexpr int kSectors = 8;
  static constexpr int kCellCount = kBands * kSectors;
  std::array<std::size_t, kCellCount> samples_per_cell{};  // cell = band * kSectors + sector
  int occupied_cells = 0;
  double occupied_fraction = 0.0;
  // Sensor-frame axis directions ("+x", "-z", ...) with no sample within
  // kAxisCapHalfAngleDeg of them: the orientations the user still has to visit.
  std::vector<std::string> missing_directions;
};

struct EllipsoidFit {
  EllipsoidModel chosen = EllipsoidModel::Full;
  std::string choice_reason;  // which criterion picked the chosen model
  EllipsoidCalibration sphere;
  std::optional<EllipsoidCalibration> diagonal;  // absent when that fit is not an ellipsoid
  std::optional<EllipsoidCalibration> full;
  SphereCoverage coverage;  // of the chosen calibration
  Eigen::Vector3d principal_spread = Eigen::Vector3d::Zero();  // std along principal axes, descending
  std::size_t point_count = 0;

  const EllipsoidCalibration& calibration() const;  // the chosen model
};

// A richer model of the ladder is chosen only when its RMS magnitude residual
// is below this fraction of the simpler chosen model's: extra parameters fitted
// to one session extrapolate worse to orientations it did not visit, so they
// must buy a clear (> 10 %) improvement rather than noise-level gains.
inline constexpr double kLadderRequiredRmsRatio = 0.9;

// No sample within this angle of a sensor axis direction means that direction
// is missing; 50 deg caps around the six axes overlap and cover the sphere.
inline constexpr double kAxisCapHalfAngleDeg = 50.0;

// Fits the ladder to the samples (columns of a 3xN matrix mx; my; mz), picks a
// model (criterion: kLadderRequiredRmsRatio) and reports coverage. Returns an
// EllipsoidError when the samples are too few, non-finite, static, planar, or
// cover too little of the sphere (the message says what motion is missing).
std::expected<EllipsoidFit, EllipsoidError> fit_ellipsoid(Eigen::Ref<const Eigen::Matrix3Xd> points);

// Applies a calibration: returns soft_iron · (m − hard_iron) per column.
Eigen::Matrix3Xd apply_calibration(const EllipsoidCalibration& calibration,
                                   Eigen::Ref<const Eigen::Matrix3Xd> points);
// The same, overwriting the samples: no second 3xN matrix for a long log.
void calibrate_in_place(const EllipsoidCalibration& calibration, Eigen::Ref<Eigen::Matrix3Xd> points);

// Residual of |calibration(m)| against its field magnitude.
MagnitudeResidual magnitude_residual(const EllipsoidCalibration& calibration,
                                     Eigen::Ref<const Eigen::Matrix3Xd> points);

// Coverage of the equal-area partition by the directions of
// calibration(m) (never fails; zero vectors are skipped).
SphereCoverage sphere_coverage(const EllipsoidCalibration& calibration,
                               Eigen::Ref<const Eigen::Matrix3Xd> points);

// Fixed display names, e.g. for reports: "sphere", "diagonal", "full".
std::string_view model_name(EllipsoidModel model);

}  // namespace swinglab::analysis
