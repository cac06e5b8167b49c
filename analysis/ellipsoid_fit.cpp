// Ellipsoid-specific direct least squares (Li & Griffiths 2004) and the
// sphere / diagonal / full model ladder, all solved from one 10x10 scatter.
#include "analysis/ellipsoid_fit.hpp"
#include "analysis/internal.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <numbers>

namespace swinglab::analysis {
namespace {

using internal::fixed;

// The full quadric has 10 coefficients; fewer samples cannot determine it.
constexpr std::size_t kMinPoints = 10;

// The best sphere misses the samples by more than 30 % of their largest
// spread: they form a blob, not a surface, i.e. the sensor did not rotate and
// the spread is noise. (A blob of isotropic noise leaves about 0.6; a rotated
// sensor leaves its noise, a few % of the spread. A ratio to the field
// magnitude would refuse large hard-iron offsets.)
constexpr double kStaticResidualRatio = 0.3;

// Noise is roughly isotropic (per-axis noise within a factor 2); when the
// samples trace no surface yet spread twice as far along one direction as
// across, the sensor moved, but through too small an arc.
constexpr double kMotionAnisotropyRatio = 0.5;

// Smallest principal spread below 10 % of the largest: the samples lie close to
// a plane (one rotation axis) and the quadric's terms across that plane are set
// by noise, not by the field.
constexpr double kPlanarSpreadRatio = 0.1;

// Fewer than a third of the equal-area cells occupied: the fitted shape is
// extrapolated over most of the sphere and the centre is not determined.
constexpr double kMinOccupiedFraction = 1.0 / 3.0;

// Li & Griffiths' constraint kJ − I² = 1 with k = 4 (their eq. 4) guarantees an
// ellipsoid whose shortest axis is at least half the longest; magnetometer
// ellipsoids are far rounder than that.
constexpr double kLiGriffithsK = 4.0;

using Matrix10d = Eigen::Matrix<double, 10, 10>;
using Vector10d = Eigen::Matrix<double, 10, 1>;

// Design row in normalised coordinates: [x², y², z², 2yz, 2xz, 2xy, 2x, 2y, 2z, 1].
Vector10d design_row(const Eigen::Vector3d& y) {
  Vector10d row;
  row << y.x() * y.x(), y.y() * y.y(), y.z() * y.z(), 2.0 * y.y() * y.z(), 2.0 * y.x() * y.z(),
      2.0 * y.x() * y.y(), 2.0 * y.x(), 2.0 * y.y(), 2.0 * y.z(), 1.0;
  return row;
}

// Centre and scale, so that the scatter is well conditioned even when the
// hard-iron offset is many times the field (Li & Griffiths work on raw data;
// the normalisation is the one domain.md prescribes for the ellipse).
struct Normalisation {
  Eigen::Vector3d mean;
  double scale = 1.0;
};

struct Quadric {
  Eigen::Matrix3d q;  // quadratic part, symmetric
  Eigen::Vector3d u;  // half the linear part
  double d = 0.0;
};

// Turns a quadric in normalised coordinates into a calibration in input
// units, or nullopt when it is not a closed real ellipsoid.
std::optional<EllipsoidCalibration> to_calibration(Quadric quadric, const Normalisation& norm,
                                                   EllipsoidModel model, int parameter_count) {
  if (quadric.q.trace() < 0.0) {
    quadric.q = -quadric.q;
    quadric.u = -quadric.u;
    quadric.d = -quadric.d;
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(quadric.q);
  if (eig.info() != Eigen::Success) return std::nullopt;
  const Eigen::Vector3d lambda = eig.eigenvalues();
  if (!(lambda.minCoeff() > 0.0)) return std::nullopt;
  const Eigen::Matrix3d& v = eig.eigenvectors();
  // Centre solves Q·c = −u (from the decomposition, no explicit inverse).
  const Eigen::Vector3d centre = -(v * (v.transpose() * quadric.u).cwiseQuotient(lambda));
  const double kappa = centre.dot(quadric.q * centre) - quadric.d;
  if (!(kappa > 0.0) || !std::isfinite(kappa)) return std::nullopt;

  // (y − c)ᵀ (Q/κ) (y − c) = 1; semi-axes are 1/√(λ/κ), back in input units.
  const Eigen::Vector3d shape = lambda / kappa;
  Eigen::Vector3d semi = shape.cwiseSqrt().cwiseInverse() * norm.scale;
  const double radius = std::cbrt(semi.prod());
  // A = R · W^{1/2} with W = Q/(κ s²): det(A) = 1 and A maps the ellipsoid onto
  // the sphere of radius R.
  const Eigen::Vector3d root = shape.cwiseSqrt() * (radius / norm.scale);
  EllipsoidCalibration cal;
  cal.model = model;
  cal.parameter_count = parameter_count;
  cal.hard_iron = norm.mean + norm.scale * centre;
  cal.soft_iron = v * root.asDiagonal() * v.transpose();
  cal.soft_iron = 0.5 * (cal.soft_iron + cal.soft_iron.transpose()).eval();
  cal.field_magnitude = radius;
  std::sort(semi.data(), semi.data() + 3, std::greater<>());
  cal.semi_axes = semi;
  return cal;
}

// Sphere |y − c|² = ρ² as linear least squares |y|² = 2c·y + (ρ² − |c|²),
// whose normal equations are blocks of the scatter.
std::optional<EllipsoidCalibration> fit_sphere(const Matrix10d& scatter, const Normalisation& norm) {
  const Eigen::Matrix4d normal = scatter.block<4, 4>(6, 6);
  const Eigen::Vector4d rhs = scatter.block<4, 3>(6, 0).rowwise().sum();
  const Eigen::LDLT<Eigen::Matrix4d> ldlt(normal);
  if (ldlt.info() != Eigen::Success) return std::nullopt;
  const Eigen::Vector4d w = ldlt.solve(rhs);
  Quadric quadric;
  quadric.q = Eigen::Matrix3d::Identity();
  quadric.u = -w.head<3>();
  quadric.d = -w(3);
  return to_calibration(quadric, norm, EllipsoidModel::Sphere, 4);
}

// Li & Griffiths' direct fit on the quadratic terms `quad` (the 6 of the full
// quadric or the 3 axis-aligned ones) plus the 4 linear terms: minimise
// |D v|² subject to vᵀCv = 1 (their eqs. 8–13). The linear terms are
// eliminated (v2 = −S22⁻¹ S21 v1) and C⁻¹M v1 = λ v1 is solved; the
// eigenvector with vᵀCv > 0 of smallest λ is the ellipsoid.
template <int Q>
std::optional<EllipsoidCalibration> fit_li_griffiths(const Matrix10d& scatter, const Normalisation& norm,
                                                     EllipsoidModel model, int parameter_count) {
  using MatrixQ = Eigen::Matrix<double, Q, Q>;
  using VectorQ = Eigen::Matrix<double, Q, 1>;
  const MatrixQ s11 = scatter.template block<Q, Q>(0, 0);
  const Eigen::Matrix<double, Q, 4> s12 = scatter.template block<Q, 4>(0, 6);
  const Eigen::Matrix4d s22 = scatter.block<4, 4>(6, 6);
  const Eigen::LDLT<Eigen::Matrix4d> ldlt(s22);
  if (ldlt.info() != Eigen::Success) return std::nullopt;
  const Eigen::Matrix<double, 4, Q> t = -ldlt.solve(s12.transpose());
  const MatrixQ m = s11 + s12 * t;

  // C = blockdiag(C3, −k I3) with C3 = 𝟙𝟙ᵀ − 2I for k = 4; its inverse is the
  // closed form blockdiag(½(𝟙𝟙ᵀ − I), −I/k).
  MatrixQ c = MatrixQ::Zero();
  MatrixQ c_inv = MatrixQ::Zero();
  const double half_k = kLiGriffithsK / 2.0 - 1.0;
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) {
      c(i, j) = i == j ? -1.0 : half_k;
      c_inv(i, j) = i == j ? 0.0 : 0.5;
    }
  }
  for (int i = 3; i < Q; ++i) {
    c(i, i) = -kLiGriffithsK;
    c_inv(i, i) = -1.0 / kLiGriffithsK;
  }
  const MatrixQ system = c_inv * m;
  const Eigen::EigenSolver<MatrixQ> eig(system);
  if (eig.info() != Eigen::Success) return std::nullopt;

  std::optional<VectorQ> best;
  double best_lambda = 0.0;
  for (int k = 0; k < Q; ++k) {
    const VectorQ vk = eig.eigenvectors().col(k).real();
    const double constraint = vk.dot(c * vk);
    if (!(constraint > 0.0)) continue;
    const double lambda = vk.dot(m * vk) / constraint;
    if (!best || lambda < best_lambda) {
      best = vk;
      best_lambda = lambda;
    }
  }
  if (!best) return std::nullopt;
  const VectorQ v1 = *best;
  const Eigen::Vector4d v2 = t * v1;

  Quadric quadric;
  quadric.q = Eigen::Matrix3d::Zero();
  quadric.q.diagonal() = v1.template head<3>();
  if constexpr (Q == 6) {
    // Columns 3..5 are 2yz, 2xz, 2xy.
    quadric.q(1, 2) = quadric.q(2, 1) = v1(3);
    quadric.q(0, 2) = quadric.q(2, 0) = v1(4);
    quadric.q(0, 1) = quadric.q(1, 0) = v1(5);
  }
  quadric.u = v2.head<3>();
  quadric.d = v2(3);
  return to_calibration(quadric, norm, model, parameter_count);
}

std::string cell_list(const std::vector<std::string>& names) {
  std::string out;
  for (const std::string& name : names) {
    if (!out.empty()) out += ", ";
    out += name;
  }
  return out;
}

// soft_iron · (m − hard_iron) for one sample.
Eigen::Vector3d calibrated(const EllipsoidCalibration& calibration, const Eigen::Ref<const Eigen::Vector3d>& m) {
  return calibration.soft_iron * (m - calibration.hard_iron);
}

}  // namespace

const EllipsoidCalibration& EllipsoidFit::calibration() const {
  if (chosen == EllipsoidModel::Full && full) return *full;
  if (chosen == EllipsoidModel::Diagonal && diagonal) return *diagonal;
  return sphere;
}

std::string_view model_name(EllipsoidModel model) {
  switch (model) {
    case EllipsoidModel::Sphere:
      return "sphere";
    case EllipsoidModel::Diagonal:
      return "diagonal";
    case EllipsoidModel::Full:
      return "full";
  }
  return "unknown";
}

Eigen::Matrix3Xd apply_calibration(const EllipsoidCalibration& calibration,
                                   Eigen::Ref<const Eigen::Matrix3Xd> points) {
  return calibration.soft_iron * (points.colwise() - calibration.hard_iron);
}

void calibrate_in_place(const EllipsoidCalibration& calibration, Eigen::Ref<Eigen::Matrix3Xd> points) {
  for (Eigen::Index i = 0; i < points.cols(); ++i) points.col(i) = calibrated(calibration, points.col(i));
}

MagnitudeResidual magnitude_residual(const EllipsoidCalibration& calibration,
                                     Eigen::Ref<const Eigen::Matrix3Xd> points) {
  MagnitudeResidual out;
  const Eigen::Index n = points.cols();
  if (n == 0) return out;
  // Two passes over the samples, each magnitude computed on the fly: no 3xN
  // copy of the calibrated field (it is the largest allocation of a long log).
  const double count = static_cast<double>(n);
  double magnitude_sum = 0.0;
  double error_square_sum = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double magnitude = calibrated(calibration, points.col(i)).norm();
    const double error = magnitude - calibration.field_magnitude;
    magnitude_sum += magnitude;
    error_square_sum += error * error;
    out.max_abs = std::max(out.max_abs, std::abs(error));
  }
  const double magnitude_mean = magnitude_sum / count;
  double spread_sum = 0.0;
  for (Eigen::Index i = 0; i < n; ++i) {
    const double deviation = calibrated(calibration, points.col(i)).norm() - magnitude_mean;
    spread_sum += deviation * deviation;
  }
  out.mean = magnitude_mean - calibration.field_magnitude;
  out.std = std::sqrt(spread_sum / count);
  out.rms = std::sqrt(error_square_sum / count);
  out.pct = calibration.field_magnitude > 0.0 ? 100.0 * out.rms / calibration.field_magnitude : 0.0;
  return out;
}

SphereCoverage sphere_coverage(const EllipsoidCalibration& calibration,
                               Eigen::Ref<const Eigen::Matrix3Xd> points) {
  SphereCoverage out;
  const double cap_cos = std::cos(kAxisCapHalfAngleDeg * std::numbers::pi / 180.0);
  std::array<bool, 6> axis_seen{};  // +x, -x, +y, -y, +z, -z
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Eigen::Vector3d corrected = calibrated(calibration, points.col(i));
    const double norm = corrected.norm();
    if (!(norm > 0.0) || !std::isfinite(norm)) continue;
    const Eigen::Vector3d u = corrected / norm;
    // Equal heights in z are equal areas on the sphere (Archimedes' hat-box theorem).
    const int band = std::clamp(static_cast<int>((u.z() + 1.0) / 2.0 * SphereCoverage::kBands), 0,
                                SphereCoverage::kBands - 1);
    const double longitude = std::atan2(u.y(), u.x()) + std::numbers::pi;  // [0, 2π]
    const int sector =
        std::clamp(static_cast<int>(longitude / (2.0 * std::numbers::pi) * SphereCoverage::kSectors), 0,
                   SphereCoverage::kSectors - 1);
    ++out.samples_per_cell[static_cast<std::size_t>(band * SphereCoverage::kSectors + sector)];
    for (int axis = 0; axis < 3; ++axis) {
      if (u(axis) >= cap_cos) axis_seen[static_cast<std::size_t>(2 * axis)] = true;
      if (-u(axis) >= cap_cos) axis_seen[static_cast<std::size_t>(2 * axis + 1)] = true;
    }
  }
  out.occupied_cells = static_cast<int>(
      std::count_if(out.samples_per_cell.begin(), out.samples_per_cell.end(), [](std::size_t c) { return c > 0; }));
  out.occupied_fraction = static_cast<double>(out.occupied_cells) / SphereCoverage::kCellCount;
  static constexpr std::array<const char*, 6> kAxisNames = {"+x", "-x", "+y", "-y", "+z", "-z"};
  for (std::size_t k = 0; k < axis_seen.size(); ++k) {
    if (!axis_seen[k]) out.missing_directions.emplace_back(kAxisNames[k]);
  }
  return out;
}

std::expected<EllipsoidFit, EllipsoidError> fit_ellipsoid(Eigen::Ref<const Eigen::Matrix3Xd> points) {
  const auto n = static_cast<std::size_t>(points.cols());
  if (n < kMinPoints) {
    return std::unexpected(EllipsoidError{EllipsoidErrorKind::TooFewPoints,
                                          "too few samples for an ellipsoid fit: " + std::to_string(n) +
                                              " given, at least " + std::to_string(kMinPoints) + " needed"});
  }
  if (!points.allFinite()) {
    return std::unexpected(
        EllipsoidError{EllipsoidErrorKind::NonFinite, "a field sample is NaN or infinite"});
  }

  Normalisation norm;
  norm.mean = points.rowwise().mean();
  const double count = static_cast<double>(n);
  // Centred on the fly, column by column: no 3xN centred copy of the field.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Eigen::Vector3d centred = points.col(i) - norm.mean;
    covariance.noalias() += centred * centred.transpose();
  }
  covariance /= count;
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> pca(covariance);
  Eigen::Vector3d spread = pca.eigenvalues().cwiseMax(0.0).cwiseSqrt().reverse();  // descending
  norm.scale = std::sqrt(covariance.trace());  // RMS distance from the mean
  if (!(norm.scale > 0.0)) {
    return std::unexpected(EllipsoidError{EllipsoidErrorKind::DegenerateSpread,
                                          "all samples are identical: the sensor was not rotated"});
  }
  Matrix10d scatter = Matrix10d::Zero();
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Vector10d row = design_row((points.col(i) - norm.mean) / norm.scale);
    scatter.selfadjointView<Eigen::Lower>().rankUpdate(row);
  }
  scatter = scatter.selfadjointView<Eigen::Lower>();

  std::optional<EllipsoidCalibration> sphere = fit_sphere(scatter, norm);
  if (sphere) sphere->residual = magnitude_residual(*sphere, points);
  if (sphere && !(sphere->residual.rms < kStaticResidualRatio * spread(0)) &&
      spread(2) < kMotionAnisotropyRatio * spread(0)) {
    return std::unexpected(EllipsoidError{
        EllipsoidErrorKind::ThinCoverage,
        "too thin coverage of the sphere: the samples trace no surface (best sphere misses by " +
            fixed(100.0 * sphere->residual.rms / spread(0), 0) + " % of their spread, which is " +
            fixed(100.0 * spread(0) / norm.mean.norm(), 1) +
            " % of the field): the sensor turned through a small arc only; rotate it through full turns and "
            "tilt it over"});
  }
  if (sphere && !(sphere->residual.rms < kStaticResidualRatio * spread(0))) {
    return std::unexpected(EllipsoidError{
        EllipsoidErrorKind::DegenerateSpread,
        "the field does not move over a surface (best sphere misses by " +
            fixed(100.0 * sphere->residual.rms / spread(0), 0) +
            " % of the spread): the sensor was not rotated, the spread is noise"});
  }
  if (spread(2) < kPlanarSpreadRatio * spread(0)) {
    return std::unexpected(EllipsoidError{
        EllipsoidErrorKind::Planar,
        "rotation about one axis only: tilt/roll the sensor through other orientations (smallest spread " +
            fixed(100.0 * spread(2) / spread(0), 1) + " % of the largest)"});
  }
  if (!sphere) {
    return std::unexpected(EllipsoidError{EllipsoidErrorKind::DegenerateSpread,
                                          "no sphere fits the samples (singular scatter): the sensor was not rotated"});
  }
  EllipsoidFit fit;
  fit.point_count = n;
  fit.principal_spread = spread;
  fit.sphere = *sphere;
  fit.diagonal = fit_li_griffiths<3>(scatter, norm, EllipsoidModel::Diagonal, 6);
  if (fit.diagonal) fit.diagonal->residual = magnitude_residual(*fit.diagonal, points);
  fit.full = fit_li_griffiths<6>(scatter, norm, EllipsoidModel::Full, 9);
  if (fit.full) fit.full->residual = magnitude_residual(*fit.full, points);

  // Climb the ladder only while each step earns its parameters.
  fit.chosen = EllipsoidModel::Sphere;
  fit.choice_reason = "sphere (offset only): richer models do not lower the RMS residual by more than " +
                      fixed(100.0 * (1.0 - kLadderRequiredRmsRatio), 0) + " %";
  double chosen_rms = fit.sphere.residual.rms;
  for (const std::optional<EllipsoidCalibration>* candidate : {&fit.diagonal, &fit.full}) {
    if (!*candidate) continue;
    const double rms = (*candidate)->residual.rms;
    if (rms < kLadderRequiredRmsRatio * chosen_rms) {
      fit.choice_reason = std::string(model_name((*candidate)->model)) + ": RMS residual " + fixed(rms, 6) +
                          " is below " + fixed(100.0 * kLadderRequiredRmsRatio, 0) + " % of the simpler model's " +
                          fixed(chosen_rms, 6);
      fit.chosen = (*candidate)->model;
      chosen_rms = rms;
    }
  }

  fit.coverage = sphere_coverage(fit.calibration(), points);
  if (fit.coverage.occupied_fraction < kMinOccupiedFraction) {
    std::string message = "too thin coverage of the sphere: " + std::to_string(fit.coverage.occupied_cells) +
                          " of " + std::to_string(SphereCoverage::kCellCount) + " equal-area cells sampled, at least " +
                          fixed(100.0 * kMinOccupiedFraction, 0) + " % needed";
    if (!fit.coverage.missing_directions.empty()) {
      message += "; no samples with the field near " + cell_list(fit.coverage.missing_directions) +
                 " (sensor frame): turn the sensor so the field points there";
    }
    return std::unexpected(EllipsoidError{EllipsoidErrorKind::ThinCoverage, std::move(message)});
  }
  return fit;
}

}  // namespace swinglab::analysis
