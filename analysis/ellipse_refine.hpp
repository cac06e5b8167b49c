// Geometric refinement of an ellipse fit: robust Levenberg-Marquardt on Sampson
// distances in the five geometric parameters (cx, cy, rx, ry, phi), with Tukey
// weights and a MAD scale (iteratively reweighted least squares, its steps
// lengthened to Newton's), the MAD read from a histogram that each pass fills.
#pragma once

#include <algorithm>
#include <bit>
#include <cstddef>
#include <cstdint>
#include <optional>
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
// (residual, weight, normal equations, robust cost, and the residuals' median
// histogram and outliers); the scale is re-estimated between rounds of
// iterations until it settles. start_scale > 0 is the robust scale of the
// residuals at start (evaluate_ellipse's, when asked for it): the first scale
// then costs no pass of its own. Never fails: a step that does not lower the
// cost is damped, and start itself is returned when none does. threads as in
// FitOptions (ellipse_fit.hpp): every pass runs on them. Memory: fixed (two
// histograms per thread) plus the outliers' indices and a few hundred bytes
// per 16,384 samples (the parts' sums).
RefinedEllipse refine_ellipse(Eigen::Ref<const Eigen::Matrix2Xd> points, const Eigen::Vector2d& mean, double spread,
                              const EllipseGeometry& start, double start_scale = 0.0, std::size_t threads = 1);

// Receives the samples block by block, as offsets (dx, dy) from the ellipse's
// centre in input units (a direction, for the coverage), from the pass that computes them anyway (the
// angular coverage around the direct fit's centre costs no read of its own).
// A pass on several threads first calls start with their number; each then
// calls add with its own worker < workers, at the same time as the others.
class CentredBlockSink {
 public:
  virtual void start(std::size_t workers) = 0;
  virtual void add(std::size_t worker, const double* dx, const double* dy, Eigen::Index count) = 0;

 protected:
  ~CentredBlockSink() = default;
};

// The same summary of geometry itself in one plain least-squares pass (every
// weight 1, no outliers): what the direct fit alone determines. With
// with_scale, the pass also gives the robust scale of its residuals (scale);
// without it, sink (if any) receives every sample's offset from the centre.
// threads as in FitOptions (ellipse_fit.hpp): the passes run on them.
RefinedEllipse evaluate_ellipse(Eigen::Ref<const Eigen::Matrix2Xd> points, const Eigen::Vector2d& mean, double spread,
                                const EllipseGeometry& geometry, bool with_scale = false,
                                CentredBlockSink* sink = nullptr, std::size_t threads = 1);

// The median of many non-negative values (|residuals|) in one pass and fixed
// memory: a bin is a double's exponent and its top 10 mantissa bits, so it spans
// at most 2^-10 (0.098%) of the values in it; the fine window holds 4 binades,
// [reference / 4, 4 reference), and counts what falls outside it. A coarse
// histogram (whole binades over every double) locates a median that a fine
// window missed, for a second fine pass around it.
class MedianHistogram {
 public:
  static constexpr int kMantissaBits = 10;
  static constexpr std::int64_t kFineBins = std::int64_t{4} << kMantissaBits;
  static constexpr double kWindowFactor = 4.0;

  // Fine bins around reference (> 0 and finite, else the coarse histogram).
  explicit MedianHistogram(double reference) { reset(reference); }
  static MedianHistogram coarse() { return MedianHistogram(); }
  void reset(double reference);

  void add(double value) {
    const auto key = static_cast<std::int64_t>(std::bit_cast<std::uint64_t>(value) >> shift_);
    ++counts_[static_cast<std::size_t>(std::clamp<std::int64_t>(key - base_ + 1, 0, bins_ + 1))];
  }
  // The value of rank count / 2 (0-based, the upper median of an even count),
  // interpolated within its bin as if its values were evenly spread over it;
  // nullopt when it lies outside the window.
  std::optional<double> median() const;
  // Every count zero, the window kept (a thread's histogram of one pass).
  void clear() { std::fill(counts_.begin(), counts_.end(), std::uint64_t{0}); }
  // Adds the counts of other, a histogram of the same window.
  void merge(const MedianHistogram& other) {
    for (std::size_t k = 0; k < counts_.size(); ++k) counts_[k] += other.counts_[k];
  }

 private:
  MedianHistogram();  // coarse
  int shift_ = 0;
  std::int64_t base_ = 0;
  std::int64_t bins_ = 0;
  std::vector<std::uint64_t> counts_;  // slot 0: below the window, slot bins_ + 1: above
};

}  // namespace swinglab::analysis
