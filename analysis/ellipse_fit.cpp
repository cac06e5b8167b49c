// Ellipse-specific direct least squares (Halir & Flusser 1998) on centred and
// scaled coordinates, refined geometrically and robustly (ellipse_refine), with
// the linearised parameter covariance, the heading error it predicts, and the
// angular coverage seen from the fitted centre.
#include "analysis/ellipse_fit.hpp"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <numbers>
#include <optional>
#include <ranges>
#include <vector>

#include <Eigen/Dense>
#include <Eigen/Eigenvalues>

#include "analysis/angle_deg.hpp"
#include "analysis/ellipse_refine.hpp"
#include "analysis/parts.hpp"
#include "analysis/simd.hpp"

namespace swinglab::analysis {
namespace {

// Five geometric parameters need at least five points (Fitzgibbon 1999, Sec. 1).
constexpr std::size_t kMinPoints = 5;

// Normalised coordinates (x - mean) / spread keep about 16 - log10(|mean| / spread)
// significant digits; below 1e-9 of the coordinate magnitude fewer than 7 remain,
// and the samples are constant for every practical purpose.
constexpr double kMinRelativeSpread = 1e-9;

// S3 (the moments of x, y, 1) is rank-deficient when the points are collinear.
// Its pivots scale with the variance along each direction, so 1e-10 means a
// minor spread below 1e-5 of the major one: the solve for (d, e, f) would keep
// fewer than ~6 of double's 16 digits.
constexpr double kCollinearPivotRatio = 1e-10;

// On a traced curve every point holds about 1/N of the squared spread around the
// mean; one point holding more than 90% of it is an outlier, and a singular
// scatter is then named as its consequence rather than as a line in the data.
constexpr double kDominantSpreadShare = 0.9;

// Eigenvalues of the 3x3 reduced problem (Halir eq. 28) whose imaginary part is
// below this fraction of the largest modulus are rounding noise on a real root.
constexpr double kRealEigenTolerance = 1e-9;

// 4ac - b^2 below this fraction of (a^2 + b^2/2 + c^2) is a parabola within
// rounding: the semi-axes would be dominated by cancellation.
constexpr double kParabolaTolerance = 1e-12;

// A curve traced by a turning sensor stays close to its ellipse even when
// distorted (a hand-held real HMC5883L swing: 10% of the radius). A static
// sensor's noise blob fitted around its own centre scatters by about half its
// fitted radius (Rayleigh spread 0.66 sigma around a mean of 1.25 sigma). A
// quarter, of the RMS spread and of the minor semi-axis, separates the two.
constexpr double kMaxResidualFraction = 0.25;

// Another real eigenvector of the reduced problem (a hyperbola or parabola)
// that fits with less than half the ellipse's Sampson residual means the
// points trace that conic, not an ellipse.
constexpr double kNotEllipseResidualRatio = 0.5;

// A fit whose own uncertainty predicts a heading error above 1 deg somewhere on
// the turn (1 sigma, after removing the constant part) cannot deliver the seed
// paper's +-1 deg target, the residual an adjuster calls good (NGA Pub. 226).
constexpr double kMaxPredictedHeadingErrorDeg = 1.0;

// The noise the covariance assumes is never below 0.1% of the mean radius:
// magnetoresistive compass sensors (HMR3000, HMC5883L) are linear to about 0.1%
// of full scale, so the ellipse model is no better than that even when the
// residuals are (a noise-free arc would otherwise predict a perfect heading).
constexpr double kMinNoiseFraction = 1e-3;

// Headings at which the predicted error is evaluated: every 1 deg of the turn.
constexpr int kPredictionHeadings = 360;

// Central-difference step for the heading's derivative in the normalised
// parameters (which are of order 1): the cube root of double's epsilon.
constexpr double kDerivativeStep = 6e-6;

// phi is reported as meaningful only when its 1-sigma uncertainty is below 2 deg.
constexpr double kMaxPhiSigma = 2.0 * std::numbers::pi / 180.0;

// Below a 2% axis excess the orientation is set by effects the ellipse model does
// not contain (sensor cross-axis and nonlinearity, turntable tilt): the seed
// paper's phi jumps between repeated runs of that kind (Table 1, rows 1-3).
constexpr double kMinAxisRatioExcess = 0.02;

// The standard deviation of an angle spread uniformly over its whole range of
// pi: the most a linearised sigma of phi can meaningfully say.
constexpr double kPhiSigmaUndetermined = std::numbers::pi / 3.4641016151377544;  // pi / sqrt(12)

// A normalised information-matrix pivot below this is a parameter the data do
// not constrain (phi of an exact circle has an identically zero derivative).
constexpr double kInformationPivotTolerance = 1e-12;

// Fine angle bins for the largest gap: memory stays fixed whatever N, and the
// gap is exact whenever it exceeds one bin (0.1 deg), far below any threshold.
constexpr int kGapBins = 3600;

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

std::string number(double value, int significant = 6) {
  char buffer[64];
  std::snprintf(buffer, sizeof buffer, "%.*g", significant, value);
  return buffer;
}

std::unexpected<FitError> fail(FitErrorKind kind, std::string message) {
  return std::unexpected(FitError{kind, std::move(message)});
}

using Conic = Eigen::Matrix<double, 6, 1>;

// Sampson distance squared of one point from a conic: F^2 / |grad F|^2, the
// first-order geometric distance. A zero gradient (the point at a degenerate
// conic's singular point) counts as distance zero only when F is zero too.
double sampson_squared(const Conic& q, double x, double y) {
  const double f = q[0] * x * x + q[1] * x * y + q[2] * y * y + q[3] * x + q[4] * y + q[5];
  const double gx = 2.0 * q[0] * x + q[1] * y + q[3];
  const double gy = q[1] * x + 2.0 * q[2] * y + q[4];
  const double g2 = gx * gx + gy * gy;
  if (g2 > 0.0) return f * f / g2;
  return f == 0.0 ? 0.0 : std::numeric_limits<double>::max();
}

// The refusal of input that no scaling can fit, found again point by point (the
// fast passes only see that a sum or a range left the double range): the first
// non-finite coordinate, or the largest one when the moments overflow.
std::unexpected<FitError> input_failure(Eigen::Ref<const Eigen::Matrix2Xd> points) {
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  Eigen::Index largest_point = 0;
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const double x = points(0, i), y = points(1, i);
    if (!std::isfinite(x) || !std::isfinite(y)) {
      return fail(FitErrorKind::NonFinite, "non-finite coordinate at point " + std::to_string(i) + ": (" +
                                               number(x) + ", " + number(y) + ")");
    }
    if (points.col(i).cwiseAbs().maxCoeff() > points.col(largest_point).cwiseAbs().maxCoeff()) largest_point = i;
    sum += points.col(i);
  }
  const Eigen::Vector2d mean = sum / static_cast<double>(points.cols());
  double sum_d2 = 0.0;
  for (Eigen::Index i = 0; i < points.cols(); ++i) sum_d2 += (points.col(i) - mean).squaredNorm();
  const double spread = std::sqrt(sum_d2 / static_cast<double>(points.cols()));
  return fail(FitErrorKind::NonFinite,
              "the points' moments overflow the double range (mean (" + number(mean.x()) + ", " + number(mean.y()) +
                  "), RMS spread " + number(spread) + "): point " + std::to_string(largest_point) + " at (" +
                  number(points(0, largest_point)) + ", " + number(points(1, largest_point)) +
                  ") is out of range for the fit");
}

std::unexpected<FitError> static_points(double spread, const Eigen::Vector2d& mean) {
  return fail(FitErrorKind::DegenerateSpread,
              "the points do not move: RMS spread " + number(spread) + " around (" + number(mean.x()) + ", " +
                  number(mean.y()) + "), below " + number(kMinRelativeSpread) + " of the coordinate magnitude");
}

// The point farthest from the mean, its squared distance and the sum of all of
// them: named when a singular scatter is one outlier's doing.
struct Farthest {
  Eigen::Index index = 0;
  double d2 = 0.0;
  double sum_d2 = 0.0;
};

Farthest farthest_from(Eigen::Ref<const Eigen::Matrix2Xd> points, const Eigen::Vector2d& mean) {
  Farthest out;
  for (Eigen::Index i = 0; i < points.cols(); ++i) {
    const double d2 = (points.col(i) - mean).squaredNorm();
    out.sum_d2 += d2;
    if (d2 > out.d2) {
      out.index = i;
      out.d2 = d2;
    }
  }
  return out;
}

// Sum of the squared Sampson distances of the normalised points from a conic.
double sampson_sum(Eigen::Ref<const Eigen::Matrix2Xd> points, const Eigen::Vector2d& mean, double inv_spread,
                   const Conic& q) {
  double sum = 0.0;
  for (Eigen::Index i = 0; i < points.cols(); ++i)
    sum += sampson_squared(q, (points(0, i) - mean.x()) * inv_spread, (points(1, i) - mean.y()) * inv_spread);
  return sum;
}

using Geometry = EllipseGeometry;  // in normalised coordinates

double wrap_half_turn(double phi) {
  // Canonical range (-pi/2, pi/2]: an axis direction is defined modulo pi.
  while (phi > std::numbers::pi / 2.0) phi -= std::numbers::pi;
  while (phi <= -std::numbers::pi / 2.0) phi += std::numbers::pi;
  return phi;
}

// Centre, semi-axes and orientation of an ellipse conic; nullopt when the conic
// is a parabola, a hyperbola or an ellipse with no real points.
std::optional<Geometry> geometry_of(Conic q) {
  if (q[0] + q[2] < 0.0) q = -q;  // make the quadratic form positive definite
  const double a = q[0], b = q[1], c = q[2], d = q[3], e = q[4], f = q[5];
  const double disc = 4.0 * a * c - b * b;
  if (!(disc > kParabolaTolerance * (a * a + 0.5 * b * b + c * c))) return std::nullopt;
  // Centre: [2a b; b 2c] (x0, y0) = -(d, e).
  const double x0 = (b * e - 2.0 * c * d) / disc;
  const double y0 = (b * d - 2.0 * a * e) / disc;
  // Conic value at the centre: the quadratic form equals -f0 on the curve.
  const double f0 = f + 0.5 * (d * x0 + e * y0);
  if (!(f0 < 0.0)) return std::nullopt;
  // Eigenvalues of [[a, b/2], [b/2, c]]; the smaller one belongs to the major axis.
  // lambda_min from det / lambda_max avoids cancellation for eccentric ellipses.
  const double rho = std::hypot(0.5 * (a - c), 0.5 * b);
  const double lambda_max = 0.5 * (a + c) + rho;
  const double lambda_min = (0.25 * disc) / lambda_max;
  // The form a cos^2 t + b cos t sin t + c sin^2 t = (a+c)/2 + rho cos(2t - atan2(b, a-c))
  // is largest along atan2(b, a-c)/2 (the minor axis); the major axis is a quarter turn on.
  const double phi = wrap_half_turn(0.5 * std::atan2(b, a - c) + std::numbers::pi / 2.0);
  return Geometry{x0, y0, std::sqrt(-f0 / lambda_min), std::sqrt(-f0 / lambda_max), rho == 0.0 ? 0.0 : phi};
}

// The conic A xn^2 + B xn yn + C yn^2 + D xn + E yn + F = 0 in xn = (x - m) / s,
// multiplied by s^2 and expanded in x, then scaled to 4ac - b^2 = 1 with a > 0.
std::array<double, 6> denormalise(const Conic& qn, const Eigen::Vector2d& m, double s) {
  const double A = qn[0], B = qn[1], C = qn[2], D = qn[3], E = qn[4], F = qn[5];
  const double mx = m.x(), my = m.y();
  Conic q;
  q << A, B, C, -2.0 * A * mx - B * my + D * s, -B * mx - 2.0 * C * my + E * s,
      A * mx * mx + B * mx * my + C * my * my - D * s * mx - E * s * my + F * s * s;
  const double scale = std::sqrt(4.0 * A * C - B * B);
  q /= (A > 0.0 ? scale : -scale);
  return {q[0], q[1], q[2], q[3], q[4], q[5]};
}

// The conic of a geometry, u^2/rx^2 + v^2/ry^2 - 1 = 0 expanded: Q = R diag(rx^-2, ry^-2) R',
// (a, b, c) = (Q00, 2 Q01, Q11), (d, e) = -2 Q c0, f = c0' Q c0 - 1.
Conic conic_of_geometry(const Geometry& g) {
  const Eigen::Matrix2d rotation = Eigen::Rotation2Dd(g.phi).toRotationMatrix();
  const Eigen::Matrix2d q =
      rotation * Eigen::Vector2d(1.0 / (g.rx * g.rx), 1.0 / (g.ry * g.ry)).asDiagonal() * rotation.transpose();
  const Eigen::Vector2d c0(g.cx, g.cy);
  const Eigen::Vector2d linear = -2.0 * q * c0;
  Conic conic;
  conic << q(0, 0), 2.0 * q(0, 1), q(1, 1), linear, c0.dot(q * c0) - 1.0;
  return conic;
}

// Compensated direction (seed paper eq. 5-7) of the point p under geometry g, as a
// vector: R(phi) diag(1, rx/ry) R(-phi) (p - c), with rotation = R(g.phi).
Eigen::Vector2d compensated_direction(const Geometry& g, const Eigen::Matrix2d& rotation, const Eigen::Vector2d& p) {
  const Eigen::Vector2d local = rotation.transpose() * (p - Eigen::Vector2d(g.cx, g.cy));
  return rotation * Eigen::Vector2d(local.x(), local.y() * g.rx / g.ry);
}

// The angle from direction a to direction b in (-pi, pi]: one atan2 of their
// cross and dot products, without the cancellation of two nearly equal angles.
double angle_between(const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
  return std::atan2(a.x() * b.y() - a.y() * b.x(), a.dot(b));
}

// Worst 1-sigma heading error over a full turn, in degrees, that the covariance
// (of the first `used` parameters) predicts: the heading of each point of the
// fitted ellipse, compensated with perturbed parameters, linearised by central
// differences. The constant part (the mean over the turn) is removed: it is a
// zero offset, which the reference or a baseline run fixes (coefficient A).
double predicted_heading_error_deg(const Geometry& g, const Eigen::MatrixXd& covariance) {
  const Eigen::Index used = covariance.rows();
  Eigen::MatrixXd derivatives(used, kPredictionHeadings);
  const Eigen::Matrix2d rotation = Eigen::Rotation2Dd(g.phi).toRotationMatrix();
  // R(phi +- step), for the perturbed phi; every other perturbation keeps R(phi).
  const Eigen::Matrix2d rotation_plus = Eigen::Rotation2Dd(g.phi + kDerivativeStep).toRotationMatrix();
  const Eigen::Matrix2d rotation_minus = Eigen::Rotation2Dd(g.phi - kDerivativeStep).toRotationMatrix();
  for (int k = 0; k < kPredictionHeadings; ++k) {
    const double t = 2.0 * std::numbers::pi * k / kPredictionHeadings;
    const Eigen::Vector2d p =
        Eigen::Vector2d(g.cx, g.cy) + rotation * Eigen::Vector2d(g.rx * std::cos(t), g.ry * std::sin(t));
    for (Eigen::Index j = 0; j < used; ++j) {
      Geometry plus = g, minus = g;
      double* const plus_parameters[5] = {&plus.cx, &plus.cy, &plus.rx, &plus.ry, &plus.phi};
      double* const minus_parameters[5] = {&minus.cx, &minus.cy, &minus.rx, &minus.ry, &minus.phi};
      *plus_parameters[j] += kDerivativeStep;
      *minus_parameters[j] -= kDerivativeStep;
      const bool turned = j == 4;
      const double difference = angle_between(compensated_direction(minus, turned ? rotation_minus : rotation, p),
                                              compensated_direction(plus, turned ? rotation_plus : rotation, p));
      derivatives(j, k) = difference / (2.0 * kDerivativeStep);
    }
  }
  const Eigen::VectorXd mean = derivatives.rowwise().mean();
  derivatives.colwise() -= mean;
  const Eigen::RowVectorXd variance = (covariance * derivatives).cwiseProduct(derivatives).colwise().sum();
  return std::sqrt(std::max(variance.maxCoeff(), 0.0)) * kRadToDeg;
}

// sigma2 (J'J)^-1 for the information J'J of (cx, cy, rx, ry, phi): 5x5, or 4x4
// without phi when the data do not constrain it (a circle). The matrix is scaled
// to unit diagonal first so the pivot test is scale-free. Collinear when singular.
std::expected<Eigen::MatrixXd, FitError> parameter_covariance(const Eigen::Matrix<double, 5, 5>& information,
                                                              double sigma2) {
  const Eigen::Matrix<double, 5, 1> diagonal = information.diagonal();
  const bool phi_constrained = diagonal(4) > kInformationPivotTolerance * diagonal.maxCoeff();
  const int used = phi_constrained ? 5 : 4;
  const Eigen::MatrixXd block = information.topLeftCorner(used, used);
  const Eigen::VectorXd scale = block.diagonal().cwiseSqrt().cwiseInverse();
  const Eigen::MatrixXd normalised = scale.asDiagonal() * block * scale.asDiagonal();
  const Eigen::LDLT<Eigen::MatrixXd> ldlt(normalised);
  const Eigen::VectorXd pivots = ldlt.vectorD();
  if (ldlt.info() != Eigen::Success || !scale.allFinite() || !(pivots.minCoeff() > kInformationPivotTolerance)) {
    return fail(FitErrorKind::Collinear,
                "the points do not constrain the ellipse: the parameter information matrix is singular "
                "(smallest normalised pivot " +
                    number(pivots.minCoeff(), 3) + ")");
  }
  return Eigen::MatrixXd(sigma2 * scale.asDiagonal() * ldlt.solve(Eigen::MatrixXd::Identity(used, used)) *
                         scale.asDiagonal());
}

// The samples as a contiguous 2 x N array (x0, y0, x1, y1, ...), which every
// per-sample loop below reads: the stride is fixed so that they vectorise.
struct Samples {
  const double* xy;
  Eigen::Index n;
};

// The scan when the guessed frame cannot serve: sums and ranges of the raw
// coordinates, vectorised (min/max ignore a NaN, the sum does not, so a
// non-finite coordinate shows in the sum).
struct Scan {
  double sum_x = 0.0, sum_y = 0.0;
  double min_x = 0.0, max_x = 0.0, min_y = 0.0, max_y = 0.0;
};

SWINGLAB_VECTOR_CLONES Scan scan(Samples s) {
  double sx = 0.0, sy = 0.0;
  double lox = std::numeric_limits<double>::infinity(), loy = lox, hix = -lox, hiy = -lox;
#pragma omp simd reduction(+ : sx, sy) reduction(min : lox, loy) reduction(max : hix, hiy)
  for (Eigen::Index i = 0; i < s.n; ++i) {
    const double x = s.xy[2 * i], y = s.xy[2 * i + 1];
    sx += x;
    sy += y;
    lox = x < lox ? x : lox;
    hix = x > hix ? x : hix;
    loy = y < loy ? y : loy;
    hiy = y > hiy ? y : hiy;
  }
  return {sx, sy, lox, hix, loy, hiy};
}

// The 14 moments x^i y^j (0 < i + j <= 4) of (p - origin) / scale, in one
// vectorised pass (14 separate sums, so no reassociation of any one of them
// beyond the SIMD lanes).
struct Moments {
  double m40 = 0, m31 = 0, m22 = 0, m13 = 0, m04 = 0, m30 = 0, m21 = 0, m12 = 0, m03 = 0, m20 = 0, m11 = 0,
         m02 = 0, m10 = 0, m01 = 0;
};

SWINGLAB_VECTOR_CLONES Moments moments(Samples s, const Eigen::Vector2d& origin, double inv_scale) {
  const double mx = origin.x(), my = origin.y();
  double m40 = 0, m31 = 0, m22 = 0, m13 = 0, m04 = 0, m30 = 0, m21 = 0, m12 = 0, m03 = 0, m20 = 0, m11 = 0,
         m02 = 0, m10 = 0, m01 = 0;
#pragma omp simd reduction(+ : m40, m31, m22, m13, m04, m30, m21, m12, m03, m20, m11, m02, m10, m01)
  for (Eigen::Index i = 0; i < s.n; ++i) {
    const double x = (s.xy[2 * i] - mx) * inv_scale;
    const double y = (s.xy[2 * i + 1] - my) * inv_scale;
    const double xx = x * x, xy = x * y, yy = y * y;
    m40 += xx * xx;
    m31 += xx * xy;
    m22 += xx * yy;
    m13 += xy * yy;
    m04 += yy * yy;
    m30 += xx * x;
    m21 += xx * y;
    m12 += x * yy;
    m03 += yy * y;
    m20 += xx;
    m11 += xy;
    m02 += yy;
    m10 += x;
    m01 += y;
  }
  return {m40, m31, m22, m13, m04, m30, m21, m12, m03, m20, m11, m02, m10, m01};
}

// The samples of one part.
Samples part_of(Samples s, internal::Part part) { return {s.xy + 2 * part.begin, part.end - part.begin}; }

// scan over the parts on `threads` threads, combined in part order.
Scan scan_parts(Samples s, std::size_t threads) {
  return internal::reduce_parts(
      s.n, threads, [&](std::size_t, internal::Part part) noexcept { return scan(part_of(s, part)); },
      [](Scan& total, const Scan& p) {
        total.sum_x += p.sum_x;
        total.sum_y += p.sum_y;
        total.min_x = p.min_x < total.min_x ? p.min_x : total.min_x;
        total.max_x = p.max_x > total.max_x ? p.max_x : total.max_x;
        total.min_y = p.min_y < total.min_y ? p.min_y : total.min_y;
        total.max_y = p.max_y > total.max_y ? p.max_y : total.max_y;
      });
}

// moments over the parts on `threads` threads, their sums added in part order.
Moments moments_parts(Samples s, const Eigen::Vector2d& origin, double inv_scale, std::size_t threads) {
  return internal::reduce_parts(
      s.n, threads,
      [&](std::size_t, internal::Part part) noexcept { return moments(part_of(s, part), origin, inv_scale); },
      [](Moments& t, const Moments& p) {
        t = {t.m40 + p.m40, t.m31 + p.m31, t.m22 + p.m22, t.m13 + p.m13, t.m04 + p.m04,
             t.m30 + p.m30, t.m21 + p.m21, t.m12 + p.m12, t.m03 + p.m03, t.m20 + p.m20,
             t.m11 + p.m11, t.m02 + p.m02, t.m10 + p.m10, t.m01 + p.m01};
      });
}

// Moments of (p - mean) / scale rescaled to (p - mean) / spread: x^i y^j by
// (scale / spread)^(i + j).
Moments rescaled(Moments m, double ratio) {
  const double r2 = ratio * ratio, r3 = r2 * ratio, r4 = r2 * r2;
  return {m.m40 * r4, m.m31 * r4, m.m22 * r4, m.m13 * r4, m.m04 * r4, m.m30 * r3, m.m21 * r3,
          m.m12 * r3, m.m03 * r3, m.m20 * r2, m.m11 * r2, m.m02 * r2, m.m10 * ratio, m.m01 * ratio};
}

// The samples the frame of pass 1 is guessed from, evenly strided: spread over
// the whole turn when the samples come in turn order, and read in about as many
// cache lines, not a pass.
constexpr Eigen::Index kFrameSubsample = 1024;

// The origin the moments pass centres the samples on and the scale it divides
// them by (a guess: the moments' finiteness is checked, not assumed).
struct Frame {
  Eigen::Vector2d origin;
  double scale = 0.0;
};

// The mean and half-range of every (n / kFrameSubsample)-th sample, or nullopt
// when they cannot serve (not finite, or no range) or would be every sample
// (the scan reads them faster). The moments are then moved to the points' own
// mean, which costs precision the further it lies from this origin
// (kMaxFrameShift).
std::optional<Frame> guessed_frame(Samples s) {
  const Eigen::Index step = s.n / kFrameSubsample;
  if (step < 2) return std::nullopt;
  Eigen::Vector2d sum = Eigen::Vector2d::Zero();
  Eigen::Vector2d lo = Eigen::Vector2d::Constant(std::numeric_limits<double>::infinity()), hi = -lo;
  Eigen::Index taken = 0;
  for (Eigen::Index i = 0; i < s.n; i += step, ++taken) {
    const Eigen::Vector2d p(s.xy[2 * i], s.xy[2 * i + 1]);
    sum += p;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const Frame frame{sum / static_cast<double>(taken), 0.5 * (hi - lo).maxCoeff()};
  if (!frame.origin.allFinite() || !std::isfinite(frame.scale) || !(frame.scale > 0.0)) return std::nullopt;
  return frame;
}

bool all_finite(const Moments& m) {
  return std::isfinite(m.m40 + m.m31 + m.m22 + m.m13 + m.m04 + m.m30 + m.m21 + m.m12 + m.m03 + m.m20 + m.m11 +
                       m.m02 + m.m10 + m.m01);
}

// Moments about the origin moved to the points' own mean, (m10, m01) / n away,
// by the binomial theorem: sum (x - a)^i (y - b)^j = sum_k sum_l C(i, k) C(j, l)
// (-a)^(i-k) (-b)^(j-l) sum x^k y^l. The origin lies among the points, so the
// shift is within their extent, and a term is at most (|a| + |x|)^4 against a
// central moment of order (x - a)^4: a few of double's 53 bits lost to
// cancellation where the subsample guesses badly (all of it on one arc), none
// to speak of where it is spread over the turn.
Moments about_mean(const Moments& m, double count) {
  const double raw[5][5] = {{count, m.m01, m.m02, m.m03, m.m04},
                            {m.m10, m.m11, m.m12, m.m13, 0.0},
                            {m.m20, m.m21, m.m22, 0.0, 0.0},
                            {m.m30, m.m31, 0.0, 0.0, 0.0},
                            {m.m40, 0.0, 0.0, 0.0, 0.0}};
  constexpr double kBinomial[5][5] = {
      {1, 0, 0, 0, 0}, {1, 1, 0, 0, 0}, {1, 2, 1, 0, 0}, {1, 3, 3, 1, 0}, {1, 4, 6, 4, 1}};
  double shift_x[5] = {1.0}, shift_y[5] = {1.0};  // (-a)^k, (-b)^k
  for (int k = 1; k < 5; ++k) {
    shift_x[k] = shift_x[k - 1] * -(m.m10 / count);
    shift_y[k] = shift_y[k - 1] * -(m.m01 / count);
  }
  const auto central = [&](int i, int j) {
    double sum = 0.0;
    for (int k = 0; k <= i; ++k) {
      for (int l = 0; l <= j; ++l) {
        sum += kBinomial[i][k] * kBinomial[j][l] * shift_x[i - k] * shift_y[j - l] * raw[k][l];
      }
    }
    return sum;
  };
  return {central(4, 0), central(3, 1), central(2, 2), central(1, 3), central(0, 4), central(3, 0), central(2, 1),
          central(1, 2), central(0, 3), central(2, 0), central(1, 1), central(0, 2), central(1, 0), central(0, 1)};
}

// Pass 1 (and one more, when the guessed frame cannot serve): the mean, the
// scale and the moments about the mean, or the refusal of input that no
// scaling can fit or that does not move.
struct CentredMoments {
  Eigen::Vector2d mean;
  double scale = 0.0;
  Moments moments;
};

// How far the points' mean may lie from the guessed origin, in units of the
// guessed scale, for the moments to be moved there: a term of the shift is up
// to (1 + shift)^4 times a fourth moment, so 0.25 costs at most about 1.3 of
// double's 53 bits. Further away (a subsample on one arc of the turn, an
// outlier that the subsample missed) the samples are read again about their
// own mean.
constexpr double kMaxFrameShift = 0.25;

std::expected<CentredMoments, FitError> centred_moments(Eigen::Ref<const Eigen::Matrix2Xd> points, Samples s,
                                                        std::size_t threads) {
  const double count = static_cast<double>(s.n);
  // One read of the samples: the moments in a guessed frame, moved to the mean.
  if (const std::optional<Frame> frame = guessed_frame(s)) {
    const Moments guessed = moments_parts(s, frame->origin, 1.0 / frame->scale, threads);
    const Eigen::Vector2d shift = Eigen::Vector2d(guessed.m10, guessed.m01) / count;
    if (all_finite(guessed) && shift.lpNorm<Eigen::Infinity>() <= kMaxFrameShift) {
      const Moments central = about_mean(guessed, count);
      if (all_finite(central)) return CentredMoments{frame->origin + frame->scale * shift, frame->scale, central};
    }
  }
  // Two: the mean and the range first (a non-finite coordinate, an overflow or
  // points that do not move are refused on this path, named as such).
  const Scan range = scan_parts(s, threads);
  const Eigen::Vector2d mean(range.sum_x / count, range.sum_y / count);
  const double scale = 0.5 * std::max(range.max_x - range.min_x, range.max_y - range.min_y);
  if (!std::isfinite(mean.x()) || !std::isfinite(mean.y()) || !std::isfinite(scale)) return input_failure(points);
  if (!(scale > 0.0)) return static_points(0.0, mean);
  return CentredMoments{mean, scale, moments_parts(s, mean, 1.0 / scale, threads)};
}

constexpr int kBinsPerSector = kGapBins / Coverage::kSectorCount;
constexpr double kBinsPerDeg = kGapBins / 360.0;

// Bin (0.1 deg, counter-clockwise from +x) and angle in [0, 360) deg of each
// offset (dx, dy) of a block, without atan2 (internal::coverage_angle_deg).
constexpr Eigen::Index kCoverageBlock = 512;

// The bins and angles of each kRunChunk samples of a block, summarised: a chunk
// that lies in one bin (a swing stays about N / 3600 samples in each) is then
// added as one run, without a look at each of its samples.
constexpr Eigen::Index kRunChunk = 32;
static_assert(kCoverageBlock % kRunChunk == 0);

struct ChunkSpan {
  int lo_bin = 0, hi_bin = 0;
  double lo = 0.0, hi = 0.0;
};

SWINGLAB_VECTOR_CLONES void bin_block(const double* dxs, const double* dys, Eigen::Index count, int* bins,
                                      double* angles, ChunkSpan* spans) {
  // The angles alone first: a loop of doubles only, four samples per AVX2
  // vector (an int among them would make it eight, in twice the registers).
#pragma omp simd
  for (Eigen::Index i = 0; i < count; ++i) angles[i] = internal::coverage_angle_deg(dxs[i], dys[i]);
  for (Eigen::Index begin = 0; begin < count; begin += kRunChunk) {
    const Eigen::Index end = std::min(begin + kRunChunk, count);
    int lo_bin = kGapBins, hi_bin = -1;
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
#pragma omp simd reduction(min : lo_bin, lo) reduction(max : hi_bin, hi)
    for (Eigen::Index i = begin; i < end; ++i) {
      const int raw_bin = static_cast<int>(angles[i] * kBinsPerDeg);
      const int bin = raw_bin < kGapBins ? raw_bin : kGapBins - 1;
      bins[i] = bin;
      lo_bin = bin < lo_bin ? bin : lo_bin;
      hi_bin = bin > hi_bin ? bin : hi_bin;
      lo = angles[i] < lo ? angles[i] : lo;
      hi = angles[i] > hi ? angles[i] : hi;
    }
    spans[begin / kRunChunk] = {lo_bin, hi_bin, lo, hi};
  }
}

// Per fine bin, the smallest angle seen, the largest one negated, the samples
// (a double counts exactly up to 2^53) and a lane that is never read: one
// vector of four doubles, so that a sample updates its bin with one addition
// and one minimum, one load and one store, and no branch (noisy samples hop
// between neighbouring bins, which no branch predicts). The widest empty arc
// lies between one occupied bin's largest angle and the next one's smallest.
// (Aligned in a struct: as a template argument, std::vector's, the vector type
// would lose its alignment.)
using BinLanes = double __attribute__((vector_size(4 * sizeof(double))));
constexpr int kBinLow = 0, kBinNegatedHigh = 1, kBinCount = 2;
constexpr double kInfinity = std::numeric_limits<double>::infinity();

struct alignas(sizeof(BinLanes)) Bin {
  BinLanes lanes = {kInfinity, kInfinity, 0.0, kInfinity};
};

// Adds `samples` samples with angles within [lo, hi] to bin.
inline void add_to(Bin& bin, double samples, double lo, double hi) {
  const BinLanes raised = bin.lanes + BinLanes{0.0, 0.0, samples, 0.0};
  const BinLanes seen = {lo, -hi, kInfinity, kInfinity};
  bin.lanes = raised < seen ? raised : seen;
}

// Adds each sample of [begin, end) to its bin. Its lanes (a, -a, NaN, NaN) are
// the angle a >= 0 in every lane with bits set by one OR: the sign (-a) and a
// quiet NaN's (a NaN lane leaves the bin's own lane to the minimum below, the
// count raised by one).
SWINGLAB_VECTOR_CLONES void add_each(Bin* fine, const int* bins, const double* angles, Eigen::Index begin,
                                     Eigen::Index end) {
  using BitLanes = std::int64_t __attribute__((vector_size(sizeof(BinLanes))));
  constexpr std::int64_t kSign = std::numeric_limits<std::int64_t>::min();
  constexpr auto kQuietNaN = std::bit_cast<std::int64_t>(std::numeric_limits<double>::quiet_NaN());
  constexpr BitLanes kSetBits = {0, kSign, kQuietNaN, kQuietNaN};
  constexpr BinLanes kOneSample = {0.0, 0.0, 1.0, 0.0};
  for (Eigen::Index i = begin; i < end; ++i) {
    BinLanes& bin = fine[bins[i]].lanes;
    const BinLanes raised = bin + kOneSample;
    const double a = angles[i];
    const BinLanes seen = reinterpret_cast<BinLanes>(reinterpret_cast<BitLanes>(BinLanes{a, a, a, a}) | kSetBits);
    bin = seen < raised ? seen : raised;  // a NaN lane compares false: raised
  }
}

// The coverage of offsets from a centre, added block by block, on each worker
// into bins of its own: their minima and counts (exact in a double up to 2^53)
// combine to the same bins whichever worker added which block.
class CoverageTally final : public CentredBlockSink {
 public:
  void start(std::size_t workers) override { workers_.resize(std::max<std::size_t>(workers, 1)); }
  void add(std::size_t worker, const double* dx, const double* dy, Eigen::Index count) override {
    workers_[worker].add(dx, dy, count);
  }
  Coverage result() const;

 private:
  struct Worker {
    void add(const double* dx, const double* dy, Eigen::Index count) {
      for (Eigen::Index start = 0; start < count; start += kCoverageBlock) {
        const Eigen::Index size = std::min(kCoverageBlock, count - start);
        bin_block(dx + start, dy + start, size, bins.data(), angles.data(), spans.data());
        add_block(size);
      }
    }
    void add_block(Eigen::Index count) {
      for (Eigen::Index begin = 0; begin < count; begin += kRunChunk) {
        const ChunkSpan& span = spans[static_cast<std::size_t>(begin / kRunChunk)];
        const Eigen::Index end = std::min(begin + kRunChunk, count);
        if (span.lo_bin == span.hi_bin) {
          add_to(fine[static_cast<std::size_t>(span.lo_bin)], static_cast<double>(end - begin), span.lo, span.hi);
        } else {
          add_each(fine.data(), bins.data(), angles.data(), begin, end);
        }
      }
    }

    std::vector<Bin> fine = std::vector<Bin>(kGapBins);
    std::array<int, kCoverageBlock> bins;
    std::array<double, kCoverageBlock> angles;
    std::array<ChunkSpan, kCoverageBlock / kRunChunk> spans;
  };

  // Every worker's bins in one (a sample count of zero leaves a bin's minima at infinity).
  std::vector<Bin> combined() const {
    std::vector<Bin> fine = workers_.front().fine;
    for (std::size_t w = 1; w < workers_.size(); ++w) {
      for (std::size_t bin = 0; bin < fine.size(); ++bin) {
        const BinLanes& other = workers_[w].fine[bin].lanes;
        fine[bin].lanes = fine[bin].lanes + BinLanes{0.0, 0.0, other[kBinCount], 0.0};
        fine[bin].lanes[kBinLow] = std::min(fine[bin].lanes[kBinLow], other[kBinLow]);
        fine[bin].lanes[kBinNegatedHigh] = std::min(fine[bin].lanes[kBinNegatedHigh], other[kBinNegatedHigh]);
      }
    }
    return fine;
  }

  std::vector<Worker> workers_ = std::vector<Worker>(1);
};

Coverage CoverageTally::result() const {
  const std::vector<Bin> fine = combined();
  Coverage coverage;
  for (std::size_t bin = 0; bin < static_cast<std::size_t>(kGapBins); ++bin)
    coverage.samples_per_sector[bin / kBinsPerSector] += static_cast<std::size_t>(fine[bin].lanes[kBinCount]);
  coverage.occupied_sectors = static_cast<int>(std::count_if(
      coverage.samples_per_sector.begin(), coverage.samples_per_sector.end(), [](std::size_t n) { return n > 0; }));
  coverage.full_turn = coverage.occupied_sectors == Coverage::kSectorCount;

  double first_min = 0.0;
  double previous_max = 0.0;
  bool any = false;
  double gap = 0.0;
  for (int bin = 0; bin < kGapBins; ++bin) {
    const auto b = static_cast<std::size_t>(bin);
    if (fine[b].lanes[kBinCount] == 0.0) continue;
    const double lowest = fine[b].lanes[kBinLow], highest = -fine[b].lanes[kBinNegatedHigh];
    if (!any) {
      first_min = lowest;
      any = true;
    } else {
      gap = std::max(gap, lowest - previous_max);
    }
    previous_max = highest;
  }
  // The wrap from the last sample round to the first; a single sample leaves 360.
  coverage.largest_gap_deg = any ? std::max(gap, first_min + 360.0 - previous_max) : 360.0;
  return coverage;
}

// The offsets of one part's samples from a centre, block by block, to a tally.
void add_offsets(Eigen::Ref<const Eigen::Matrix2Xd> points, const Eigen::Vector2d& center, internal::Part part,
                 std::size_t worker, CoverageTally& tally) noexcept {
  std::array<double, kCoverageBlock> dx, dy;
  for (Eigen::Index start = part.begin; start < part.end; start += kCoverageBlock) {
    const Eigen::Index count = std::min(kCoverageBlock, part.end - start);
    for (Eigen::Index i = 0; i < count; ++i) {
      dx[static_cast<std::size_t>(i)] = points(0, start + i) - center.x();
      dy[static_cast<std::size_t>(i)] = points(1, start + i) - center.y();
    }
    tally.add(worker, dx.data(), dy.data(), count);
  }
}

}  // namespace

Coverage angular_coverage(Eigen::Ref<const Eigen::Matrix2Xd> points, const Eigen::Vector2d& center,
                          std::size_t threads) {
  const std::size_t thread_count = internal::thread_count(points.cols(), threads);
  CoverageTally tally;
  tally.start(thread_count);
  internal::for_each_part(internal::part_count(points.cols()), thread_count,
                          [&](std::size_t worker, Eigen::Index k) noexcept {
                            add_offsets(points, center, internal::part(k, points.cols()), worker, tally);
                          });
  return tally.result();
}

std::expected<EllipseFit, FitError> fit_ellipse(Eigen::Ref<const Eigen::Matrix2Xd> points, FitOptions options) {
  const std::size_t n = static_cast<std::size_t>(points.cols());
  if (n < kMinPoints) {
    return fail(FitErrorKind::TooFewPoints,
                "too few points: " + std::to_string(n) + " given, at least " + std::to_string(kMinPoints) +
                    " are needed to determine an ellipse");
  }

  // The passes below read x0, y0, x1, y1, ... at a fixed stride.
  if (points.outerStride() != 2) return fit_ellipse(Eigen::Matrix2Xd(points), options);
  const Samples samples{points.data(), points.cols()};

  // Pass 1: the 14 moments x^i y^j (0 < i + j <= 4) of the points centred on
  // their mean (the centring of Halir Sec. 3), scaled by a half-range so that no
  // power up to the fourth can overflow, give the RMS spread (the scaling of
  // Halir Sec. 3, from m20 + m02) and, rescaled to it, the scatter matrices
  // S1 = D1'D1, S2 = D1'D2, S3 = D2'D2 (Halir eq. 16) without building the
  // N x 6 design matrix.
  const std::size_t threads = internal::thread_count(points.cols(), options.threads);
  const std::expected<CentredMoments, FitError> centred = centred_moments(points, samples, threads);
  if (!centred) return std::unexpected(centred.error());
  const auto& [mean, scale, ranged] = *centred;
  const double count = static_cast<double>(n);
  const double magnitude = mean.cwiseAbs().maxCoeff();
  const double spread = scale * std::sqrt((ranged.m20 + ranged.m02) / count);
  // Finite coordinates can still overflow the squares (one 1e308 outlier):
  // normalising by an infinite spread would collapse every point to the origin
  // and the scatter would look singular, not out of range.
  if (!std::isfinite(spread * spread * count)) return input_failure(points);
  if (!(spread > kMinRelativeSpread * magnitude)) return static_points(spread, mean);
  const double inv_spread = 1.0 / spread;
  const auto [m40, m31, m22, m13, m04, m30, m21, m12, m03, m20, m11, m02, m10, m01] =
      rescaled(ranged, scale * inv_spread);
  Eigen::Matrix3d s1;
  s1 << m40, m31, m22, m31, m22, m13, m22, m13, m04;
  Eigen::Matrix3d s2;
  s2 << m30, m21, m20, m21, m12, m11, m12, m03, m02;
  Eigen::Matrix3d s3;
  s3 << m20, m11, m10, m11, m02, m01, m10, m01, count;

  // T = -S3^-1 S2' (Halir eq. 20), by a rank-revealing QR rather than an inverse.
  Eigen::ColPivHouseholderQR<Eigen::Matrix3d> qr(s3);
  qr.setThreshold(kCollinearPivotRatio);
  if (qr.rank() < 3) {
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix2d> principal(s3.topLeftCorner<2, 2>() / count);
    const double minor = std::sqrt(std::max(principal.eigenvalues()(0), 0.0));
    const double major = std::sqrt(std::max(principal.eigenvalues()(1), 0.0));
    const auto [farthest, farthest_d2, sum_d2] = farthest_from(points, mean);
    std::string cause;
    if (farthest_d2 > kDominantSpreadShare * sum_d2) {
      cause = "; point " + std::to_string(farthest) + " at (" + number(points(0, farthest)) + ", " +
              number(points(1, farthest)) + ") alone holds " + number(100.0 * farthest_d2 / sum_d2, 4) +
              "% of the squared spread: one outlier makes any scatter look like a line";
    }
    return fail(FitErrorKind::Collinear, "the points lie on a line: spread across it is " +
                                             number(major > 0.0 ? minor / major : 0.0, 3) +
                                             " of the spread along it (scatter matrix singular)" + cause);
  }
  const Eigen::Matrix3d t = -qr.solve(s2.transpose());

  // Reduced scatter M = C1^-1 (S1 + S2 T) (Halir eq. 29) with C1^-1 written out:
  // C1 = [[0, 0, 2], [0, -1, 0], [2, 0, 0]], so C1^-1 = [[0, 0, 1/2], [0, -1, 0], [1/2, 0, 0]].
  const Eigen::Matrix3d reduced = s1 + s2 * t;
  Eigen::Matrix3d m;
  m.row(0) = 0.5 * reduced.row(2);
  m.row(1) = -reduced.row(1);
  m.row(2) = 0.5 * reduced.row(0);

  const Eigen::EigenSolver<Eigen::Matrix3d> solver(m);
  if (solver.info() != Eigen::Success) {
    return fail(FitErrorKind::NotAnEllipse, "no conic found: the eigen-decomposition of the reduced scatter failed");
  }
  const Eigen::Vector3cd lambdas = solver.eigenvalues();
  const Eigen::Matrix3cd vectors = solver.eigenvectors();
  const double largest = lambdas.cwiseAbs().maxCoeff();

  // Ellipse: the real eigenvector with 4ac - b^2 > 0 (Halir eq. 30); if rounding
  // leaves several, the smallest eigenvalue is the smallest algebraic cost.
  std::optional<int> ellipse_index;
  std::vector<int> others;
  for (int k = 0; k < 3; ++k) {
    if (std::abs(lambdas(k).imag()) > kRealEigenTolerance * largest) continue;
    const Eigen::Vector3d v = vectors.col(k).real();
    const double constraint = 4.0 * v(0) * v(2) - v(1) * v(1);
    if (constraint > 0.0) {
      if (ellipse_index && lambdas(*ellipse_index).real() <= lambdas(k).real()) {
        others.push_back(k);
        continue;
      }
      if (ellipse_index) others.push_back(*ellipse_index);
      ellipse_index = k;
    } else {
      others.push_back(k);
    }
  }
  auto conic_of = [&](int k) {
    const Eigen::Vector3d a1 = vectors.col(k).real();
    const Eigen::Vector3d a2 = t * a1;  // (d, e, f) = T (a, b, c), Halir eq. 24
    Conic q;
    q << a1, a2;
    return q;
  };
  if (!ellipse_index) {
    return fail(FitErrorKind::NotAnEllipse,
                "the points do not fit an ellipse: no solution of the reduced problem has 4ac - b^2 > 0");
  }
  const Conic qn = conic_of(*ellipse_index);
  const std::optional<Geometry> g = geometry_of(qn);
  if (!g) {
    const double disc = 4.0 * qn[0] * qn[2] - qn[1] * qn[1];
    return fail(FitErrorKind::NotAnEllipse, "the best ellipse-constrained conic is degenerate (a parabola or "
                                            "an ellipse without real points): 4ac - b^2 = " +
                                                number(disc / (qn[0] * qn[0] + qn[2] * qn[2])) +
                                                " relative to a^2 + c^2");
  }
  // Pass 2: Sampson residuals r = G / |grad G| of the direct fit, G = u^2/rx^2 +
  // v^2/ry^2 - 1 (u, v along the axes), fused with their information matrix (the
  // direct fit's covariance when it is not refined): do the points trace an
  // ellipse at all? The refinement takes its first scale from this pass.
  // Unrefined, the fit's centre is the direct one: its coverage comes from this pass.
  CoverageTally direct_coverage;
  const RefinedEllipse direct =
      evaluate_ellipse(points, mean, spread, *g, options.refine, options.refine ? nullptr : &direct_coverage, threads);
  const double rms_n = std::sqrt(direct.inlier_r2 / count);
  const double direct_rms = spread * rms_n;

  // Relative to the RMS spread (1 in normalised units): do the points trace a curve?
  if (rms_n > kMaxResidualFraction) {
    for (int k : others | std::views::take(2)) {
      const double alt_rms = std::sqrt(sampson_sum(points, mean, inv_spread, conic_of(k)) / count);
      if (alt_rms < kNotEllipseResidualRatio * rms_n && alt_rms <= kMaxResidualFraction) {
        return fail(FitErrorKind::NotAnEllipse,
                    "the points trace a hyperbola or parabola, not an ellipse: that conic's RMS Sampson residual is " +
                        number(100.0 * alt_rms, 3) + "% of the points' RMS spread, the best ellipse's " +
                        number(100.0 * rms_n, 3) + "%");
      }
    }
    return fail(FitErrorKind::DegenerateSpread,
                "the points do not trace a curve (static sensor?): RMS residual " + number(direct_rms) + " is " +
                    number(100.0 * rms_n, 3) + "% of the points' RMS spread " + number(spread) + ", above the " +
                    number(100.0 * kMaxResidualFraction, 3) + "% limit");
  }
  // Relative to the minor semi-axis: is the ellipse wider than the scatter? A thin
  // ellipse hugging a noisy short arc determines nothing.
  if (rms_n > kMaxResidualFraction * g->ry) {
    return fail(FitErrorKind::InsufficientCoverage,
                "the samples do not resolve an ellipse, as on a short arc: RMS residual " + number(direct_rms) +
                    " is " + number(100.0 * rms_n / g->ry, 3) + "% of the fitted minor semi-axis " +
                    number(spread * g->ry) + ", above the " + number(100.0 * kMaxResidualFraction, 3) + "% limit");
  }

  // Passes 3+: robust geometric refinement from the direct fit.
  const RefinedEllipse refined =
      options.refine ? refine_ellipse(points, mean, spread, *g, direct.scale, threads) : direct;
  const Geometry& h = refined.geometry;
  EllipseFit fit;
  fit.point_count = n;
  fit.ellipse.center = mean + spread * Eigen::Vector2d(h.cx, h.cy);
  fit.ellipse.rx = spread * h.rx;
  fit.ellipse.ry = spread * h.ry;
  fit.ellipse.phi = h.phi;
  fit.conic = denormalise(conic_of_geometry(h), mean, spread);
  fit.axis_ratio = h.rx / h.ry;
  fit.outliers = refined.outliers;
  const double mean_radius_n = 0.5 * (h.rx + h.ry);
  const std::size_t inliers = refined.inlier_count;
  const double refined_rms_n = inliers > 0 ? std::sqrt(refined.inlier_r2 / static_cast<double>(inliers)) : 0.0;
  fit.rms_residual = spread * refined_rms_n;
  fit.rms_residual_pct = 100.0 * refined_rms_n / mean_radius_n;
  fit.coverage = options.refine ? angular_coverage(points, fit.ellipse.center, threads) : direct_coverage.result();

  // Covariance sigma^2 (J'J)^-1 over the inliers, sigma^2 the M-estimator's
  // residual variance floored at kMinNoiseFraction of the radius.
  const double floor2 = (kMinNoiseFraction * mean_radius_n) * (kMinNoiseFraction * mean_radius_n);
  const std::expected<Eigen::MatrixXd, FitError> covariance =
      parameter_covariance(refined.information, std::max(refined.residual_variance, floor2));
  if (!covariance) return std::unexpected(covariance.error());
  const Eigen::MatrixXd& covariance_n = *covariance;
  const bool phi_constrained = covariance_n.rows() == 5;
  const Eigen::VectorXd sd = covariance_n.diagonal().cwiseMax(0.0).cwiseSqrt();
  fit.sigma.cx = spread * sd(0);
  fit.sigma.cy = spread * sd(1);
  fit.sigma.rx = spread * sd(2);
  fit.sigma.ry = spread * sd(3);
  fit.sigma.phi = phi_constrained ? std::min(sd(4), kPhiSigmaUndetermined) : kPhiSigmaUndetermined;
  // Exactly five points interpolate: nothing says how well phi is known.
  fit.phi_determined =
      n > kMinPoints && fit.sigma.phi <= kMaxPhiSigma && fit.axis_ratio - 1.0 >= kMinAxisRatioExcess;

  fit.predicted_heading_error_deg = predicted_heading_error_deg(h, covariance_n);
  if (fit.predicted_heading_error_deg > kMaxPredictedHeadingErrorDeg) {
    return fail(FitErrorKind::InsufficientCoverage,
                "the samples cover only " + number(360.0 - fit.coverage.largest_gap_deg, 4) +
                    " deg of the turn around the fitted centre (largest gap " +
                    number(fit.coverage.largest_gap_deg, 4) +
                    " deg): the fit's uncertainty predicts a heading error of up to " +
                    number(fit.predicted_heading_error_deg, 3) + " deg (1 sigma) over a full turn, above the " +
                    number(kMaxPredictedHeadingErrorDeg, 3) + " deg limit");
  }
  return fit;
}

}  // namespace swinglab::analysis
