// Geometric refinement of an ellipse fit: robust Levenberg-Marquardt on Sampson
// distances in the five geometric parameters (cx, cy, rx, ry, phi), with Tukey
// weights and a MAD scale (iteratively reweighted least squares).
#pragma once

#include <cstddef>
#include <vector>

#include <Eigen/Core>

namespace swinglab::analysis {

// An ellipse in the normalised coordinates (p - mean) / spread of a fit.
struct EllipseGeometry {
  double cx = 0.0;
  double cy = 0.0;
  double rx = 0.0;
  double ry = 0.0;
  double phi = 0.0;
};

using Matrix5d = Eigen::Matrix<double, 5, 5>;

struct RefinedEllipse {
  EllipseGeometry geometry;  // canonical: rx >= ry, phi in (-pi/2, pi/2]
  // J'J of the inliers at the solution, J the Sampson residual's derivative in
  // (cx, cy, rx, ry, phi) of the canonical geometry; accumulated as J'WJ n / sum w
  // (W the Tukey weights, n the inliers), as the weights do not depend on J.
  Matrix5d information = Matrix5d::Zero();
  // The M-estimator's residual variance (Huber, Robust Statistics, eq. 7.6.5
  // without the small-sample factor): sum (w r)^2 / (n - 5) / (mean psi')^2, so
  // that residual_variance * information^-1 is the parameter covariance. Plain
  // least squares: sum r^2 / (n - 5). Zero when n <= 5.
  double residual_variance = 0.0;
  std::size_t inlier_count = 0;  // samples with w > 0
  double inlier_r2 = 0.0;        // sum of r^2 over them
  double scale = 0.0;        // robust residual scale 1.4826 MAD, normalised units (0: not estimated)
  std::vector<std::size_t> outliers;  // indices of the samples with w = 0, ascending
  int passes = 0;                     // passes over the samples
};

// Refines start on points normalised as (p - mean) / spread, minimising the
// Tukey loss of the Sampson distances. Each iteration is one fused pass
// (residual, weight, normal equations, robust cost); the scale is re-estimated
// between rounds of iterations until it settles. Never fails: a step that does
// not lower the cost is damped, and start itself is returned when none does.
// Memory: one residual per sample (for the median and the outlier indices).
RefinedEllipse refine_ellipse(Eigen::Ref<const Eigen::Matrix2Xd> points, const Eigen::Vector2d& mean, double spread,
                              const EllipseGeometry& start);

// The same summary of geometry itself in one plain least-squares pass (every
// weight 1, no outliers, no scale): what the direct fit alone determines.
RefinedEllipse evaluate_ellipse(Eigen::Ref<const Eigen::Matrix2Xd> points, const Eigen::Vector2d& mean, double spread,
                                const EllipseGeometry& geometry);

}  // namespace swinglab::analysis
