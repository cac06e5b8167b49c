// Vertical hard iron of a level turn by variable projection (see the header).
#include "analysis/vertical_hard_iron.hpp"

#include <cmath>
#include <cstddef>
#include <numbers>

#include <Eigen/Cholesky>

namespace swinglab::analysis {
namespace {

constexpr double kDegPerRad = 180.0 / std::numbers::pi;

// hz is applied when it stands out from its own uncertainty by this much: a
// 3-sigma estimate is a real offset, not a fluctuation of the residuals.
constexpr double kSignificanceSigmas = 3.0;

// Steps stop when they move hz by less than this share of the ellipse's mean
// radius: 1e-6 of the radius is a heading change of 1e-6 rad, far below noise.
constexpr double kStepTolerance = 1e-6;

// The ellipse is refitted after each step; the residual is linear in hz to
// first order, so two or three steps converge and more mean no convergence.
constexpr int kMaxIterations = 8;

// d(levelled point)/d(mz) for sample k: the leak of an mz offset (eqs. 2-3).
Eigen::Vector2d leak(double pitch_deg, double roll_deg) {
  const double theta = pitch_deg / kDegPerRad;
  const double gamma = roll_deg / kDegPerRad;
  return {std::cos(gamma) * std::sin(theta), -std::sin(gamma)};
}

// The Gauss-Newton normal equations of one step in (hz, cx, cy), summed over
// the samples: r_i the Sampson residual of the point on the ellipse. The centre
// is solved with hz because a mean tilt leaks hz into a shift of the ellipse:
// without it, the step in hz would be taken as if the centre could not move.
struct Normal {
  Eigen::Matrix3d jtj = Eigen::Matrix3d::Zero();
  Eigen::Vector3d jtr = Eigen::Vector3d::Zero();
  double rr = 0.0;
};

Normal normal_equations(const Eigen::Matrix2Xd& points, const Ellipse& e, std::span<const double> pitch_deg,
                        std::span<const double> roll_deg) {
  const double c = std::cos(e.phi);
  const double s = std::sin(e.phi);
  Normal sums;
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const Eigen::Vector2d p = points.col(i) - e.center;
    const double u = c * p(0) + s * p(1);
    const double v = -s * p(0) + c * p(1);
    const double g = u * u / (e.rx * e.rx) + v * v / (e.ry * e.ry) - 1.0;
    const double gu = 2.0 * u / (e.rx * e.rx);
    const double gv = 2.0 * v / (e.ry * e.ry);
    const Eigen::Vector2d grad(c * gu - s * gv, s * gu + c * gv);
    const double norm = grad.norm();
    if (!(norm > 0.0)) continue;
    const Eigen::Vector2d normal = grad / norm;
    const auto k = static_cast<std::size_t>(i);
    // The point moves by -dhz * leak when hz grows by dhz, the centre by dc:
    // r changes by -normal . (dhz leak + dc).
    const Eigen::Vector3d j(-normal.dot(leak(pitch_deg[k], roll_deg[k])), -normal(0), -normal(1));
    const double r = g / norm;
    sums.jtj.noalias() += j * j.transpose();
    sums.jtr += j * r;
    sums.rr += r * r;
  }
  return sums;
}

void remove_offset(Eigen::Matrix2Xd& points, double step, std::span<const double> pitch_deg,
                   std::span<const double> roll_deg) {
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const auto k = static_cast<std::size_t>(i);
    points.col(i) -= step * leak(pitch_deg[k], roll_deg[k]);
  }
}

}  // namespace

std::expected<VerticalHardIron, FitError> estimate_vertical_hard_iron(Eigen::Ref<const Eigen::Matrix2Xd> levelled,
                                                                     std::span<const double> pitch_deg,
                                                                     std::span<const double> roll_deg) {
  VerticalHardIron out;
  Eigen::Matrix2Xd points = levelled;
  const FitOptions direct{.refine = false};
  double variance_hz = 0.0;
  bool determined = false;
  for (int iteration = 0; iteration < kMaxIterations; ++iteration) {
    const std::expected<EllipseFit, FitError> fit = fit_ellipse(points, direct);
    if (!fit) return std::unexpected(fit.error());
    const Normal sums = normal_equations(points, fit->ellipse, pitch_deg, roll_deg);
    const Eigen::LDLT<Eigen::Matrix3d> solver(sums.jtj);
    const Eigen::Vector3d step = solver.solve(-sums.jtr);
    const double unit_variance = solver.solve(Eigen::Vector3d::UnitX())(0);
    // Tilt that never varies leaves hz undetermined (a singular first column).
    determined = solver.info() == Eigen::Success && step.allFinite() && unit_variance > 0.0 &&
                 std::isfinite(unit_variance);
    if (!determined) break;
    const auto dof = static_cast<double>(points.cols()) - 6.0;  // 5 ellipse parameters and hz
    variance_hz = dof > 0.0 ? sums.rr / dof * unit_variance : 0.0;
    remove_offset(points, step(0), pitch_deg, roll_deg);
    out.offset.hz += step(0);
    out.iterations = iteration + 1;
    if (std::abs(step(0)) < kStepTolerance * 0.5 * (fit->ellipse.rx + fit->ellipse.ry)) break;
  }
  out.offset.sigma = std::sqrt(variance_hz);
  out.applied = determined && std::abs(out.offset.hz) > kSignificanceSigmas * out.offset.sigma;
  if (!out.applied) out.offset.hz = determined ? out.offset.hz : 0.0;
  // Not applied: the levelled field as given, copied into the working buffer
  // (same size, no second allocation).
  if (!out.applied) points = levelled;
  out.points = std::move(points);
  return out;
}

}  // namespace swinglab::analysis
