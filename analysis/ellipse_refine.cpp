// Robust geometric refinement: Levenberg-Marquardt (Marquardt 1963) on the
// Sampson distance of G = u^2/rx^2 + v^2/ry^2 - 1, reweighted by Tukey's
// biweight with a MAD scale (Huber, Robust Statistics, Sec. 7.8).
#include "analysis/ellipse_refine.hpp"

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <new>
#include <numbers>
#include <utility>
#include <vector>

#include <Eigen/Dense>

#include "analysis/parts.hpp"
#include "analysis/simd.hpp"

namespace swinglab::analysis {
namespace {

// Tukey's biweight cut-off in units of the scale: 95% asymptotic efficiency at
// Gaussian noise (Huber, Sec. 4.8), so clean data lose almost nothing, while a
// residual beyond 4.685 sigma (3 in 10^6 Gaussian samples) gets weight zero.
constexpr double kTukeyC = 4.685;

// MAD to sigma for Gaussian residuals: 1 / Phi^-1(3/4).
constexpr double kMadToSigma = 1.482602218505602;

// The scale never falls below 1e-12 of the normalised spread (which is 1):
// noise-free samples leave residuals of rounding size (1e-16), and a cut-off
// of 5e-12 still keeps all of them while rejecting any real outlier.
constexpr double kMinScale = 1e-12;

// Marquardt's damping: start small (the direct fit is close), scale by 10 per
// rejected or accepted step, and give up past 1e12, where the step is a
// gradient step too short to change the parameters in double precision.
constexpr double kInitialDamping = 1e-3;
constexpr double kDampingFactor = 10.0;
constexpr double kMinDamping = 1e-12;
constexpr double kMaxDamping = 1e12;

// Converged when the step moves the fit by under 1% of its own standard
// error: delta' (J'WJ) delta below 1e-4 s^2 (the Mahalanobis length of the step
// squared, s the residual scale): a stricter test would only spend passes on
// digits the noise does not determine. Noise-free samples stop when
// the step falls below 1e-10 of the normalised spread (1e-10 rad).
constexpr double kStepDecrementTolerance = 1e-4;
constexpr double kStepTolerance = 1e-10;

// Gauss-Newton from the direct fit converges in a few steps; 50 bounds a
// pathological start without costing a normal fit anything.
constexpr int kMaxIterations = 50;

// Rounds of scale re-estimation: stop when the scale changes by under 1%,
// which moves every Tukey weight by under 4% of its own value.
constexpr double kScaleTolerance = 0.01;
constexpr int kMaxScaleRounds = 8;

// The median of |r| comes from a histogram filled by the pass itself, not from
// a stored residual per sample: a bin spans at most 2^-10 = 0.098% of its values
// (MedianHistogram), so the scale is within 0.1% of the exact MAD -- a tenth of
// kScaleTolerance, so that a settled scale is settled by the data and not by
// the bins, and below the MAD's own sampling error (1.17 / sqrt(N) of it at
// Gaussian noise) up to N = 10^6. The first pass's window is centred on the
// median of a subsample of kScaleSubsample residuals (about 2% off the full
// one), a later pass's on the scale it runs at; a miss costs two passes more.
constexpr Eigen::Index kScaleSubsample = 4096;

// Samples per block of a tallied pass: the residuals of one block are kept (on
// the stack, 8 KiB) for the histogram and the outlier indices after its
// vectorised loop.
constexpr Eigen::Index kTallyBlock = 1024;

// A damping diagonal entry below this fraction of the largest is a direction
// the data do not constrain (phi of a circle): it is damped as if it were this.
constexpr double kDampingFloor = 1e-12;

// Iteratively reweighted least squares solves with J'WJ, w = psi(r) / r, while
// the Tukey loss curves by sum psi'(r) J J' (psi' = (1 - q)(1 - 5q) <= w): at
// Gaussian noise the mean psi' is 0.83 of the mean w, so the plain IRLS step
// falls 17% short and converges only linearly (by a factor 0.17 per pass). The
// step is lengthened by sum w / sum psi' (Newton's step, the weights' share of
// the curvature taken as the same in every direction): one or two passes
// instead of four, to the same fixed point (J'W r = 0). The share is floored at
// a quarter: where most residuals sit near the cut-off (psi' < 0 beyond 0.45 c)
// it says little, and the step stays within 4x IRLS's.
constexpr double kMinCurvatureShare = 0.25;

using Vector5d = Eigen::Matrix<double, 5, 1>;

// Everything one pass over the samples gives at one geometry and scale.
struct Pass {
  Matrix5d information = Matrix5d::Zero();  // sum w J J' (lower triangle while accumulating)
  Vector5d gradient = Vector5d::Zero();     // sum w J r
  double cost = 0.0;                        // sum rho(r), Tukey
  double weight_sum = 0.0;    // sum w
  double psi2 = 0.0;          // sum (w r)^2
  double psi_slope = 0.0;     // sum psi'(r / s) = sum (1 - q)(1 - 5q)
  double inlier_r2 = 0.0;
  std::size_t inliers = 0;
};

// What a pass keeps of its residuals: their median histogram and the indices of
// the samples with |r| >= the Tukey cut-off (none at an infinite scale).
struct Tally {
  MedianHistogram histogram{0.0};
  std::vector<std::size_t> outliers;

  void reset(double reference) {
    histogram.reset(reference);
    outliers.clear();
  }
};

// What a pass over one part keeps of its residuals: their counts in its
// thread's histogram, and its outliers. A failed allocation of them is a value
// (lost): the part's outliers are then found again on the calling thread.
struct PartTally {
  MedianHistogram* histogram = nullptr;
  std::vector<std::size_t> outliers;
  bool lost = false;

  void record_outliers(const double* abs_r, Eigen::Index begin, Eigen::Index end, double cut) noexcept {
    if (lost) return;
    try {
      for (Eigen::Index i = begin; i < end; ++i)
        if (!(abs_r[i - begin] < cut)) outliers.push_back(static_cast<std::size_t>(i));
    } catch (const std::bad_alloc&) {
      lost = true;
    }
  }
};

bool valid(const EllipseGeometry& g) {
  return std::isfinite(g.cx) && std::isfinite(g.cy) && std::isfinite(g.phi) && std::isfinite(g.rx) &&
         std::isfinite(g.ry) && g.rx > 0.0 && g.ry > 0.0;
}

// One fused pass: Sampson residual r = G / |grad G| and its exact derivative J
// (with the derivative of 1 / |grad G|, so that Gauss-Newton's fixed point is the
// minimum of the cost), Tukey weight w = (1 - (r / c s)^2)^2 and loss
// rho = r^2 / 2 (1 - q + q^2 / 3) with q = (r / c s)^2, saturating at c^2 s^2 / 6.
// The body is branch-free (masks instead of `continue`) and every sum is a
// local scalar, so that `omp simd` vectorises it. It runs in blocks; with
// kTally (a compile-time choice: a run-time test in the loop stops the
// vectoriser) each block's |r| are then added to tally's histogram, and the
// samples at or beyond the cut-off to its outliers. One part of the samples.
template <bool kTally>
SWINGLAB_VECTOR_CLONES Pass accumulate_part(const double* data, internal::Part part, const Eigen::Vector2d& mean,
                                            double inv_spread, const EllipseGeometry& g, double scale,
                                            PartTally* tally) noexcept {
  const double cphi = std::cos(g.phi), sphi = std::sin(g.phi);
  const double irx = 1.0 / g.rx, iry = 1.0 / g.ry;
  const double irx2 = irx * irx, iry2 = iry * iry;
  const double cut = kTukeyC * scale;
  const double inv_cut2 = 1.0 / (cut * cut);
  const double saturated = std::isfinite(cut) ? cut * cut / 6.0 : 0.0;
  const double mx = mean.x(), my = mean.y();
  const double cx = g.cx, cy = g.cy;
  double h00 = 0, h10 = 0, h11 = 0, h20 = 0, h21 = 0, h22 = 0, h30 = 0, h31 = 0, h32 = 0, h33 = 0, h40 = 0, h41 = 0,
         h42 = 0, h43 = 0, h44 = 0;  // lower triangle of sum w J J'
  double g0 = 0, g1 = 0, g2 = 0, g3 = 0, g4 = 0;
  double cost = 0.0, weight_sum = 0.0, psi2 = 0.0, psi_slope = 0.0, inlier_r2 = 0.0, inliers = 0.0;
  [[maybe_unused]] std::array<double, kTallyBlock> block_abs_r;
  for (Eigen::Index begin = part.begin; begin < part.end; begin += kTallyBlock) {
    const Eigen::Index end = std::min(begin + kTallyBlock, part.end);
#pragma omp simd reduction(+ : h00, h10, h11, h20, h21, h22, h30, h31, h32, h33, h40, h41, h42, h43, h44, g0, g1, \
                               g2, g3, g4, cost, weight_sum, psi2, psi_slope, inlier_r2, inliers)
    for (Eigen::Index i = begin; i < end; ++i) {
      const double x = (data[2 * i] - mx) * inv_spread;
      const double y = (data[2 * i + 1] - my) * inv_spread;
      const double dx = x - cx, dy = y - cy;
      const double u = cphi * dx + sphi * dy;
      const double v = -sphi * dx + cphi * dy;
      const double ur = u * irx2, vr = v * iry2;
      const double gradient2 = ur * ur + vr * vr;
      // A point at the exact centre has no direction to measure along: it counts
      // nowhere. The choices are 0/1 factors, not branches, so the loop vectorises.
      const double measurable = static_cast<double>(gradient2 > 0.0);
      const double ig = measurable * 0.5 / std::sqrt(gradient2 + (1.0 - measurable));  // 1 / |grad G|
      const double r = (u * ur + v * vr - 1.0) * ig;
      if constexpr (kTally) block_abs_r[static_cast<std::size_t>(i - begin)] = std::abs(r);
      const double q = r * r * inv_cut2;
      const double inlier = measurable * static_cast<double>(q < 1.0);
      const double w = inlier * (1.0 - q) * (1.0 - q);
      // q stays far below the double range (residuals of normalised points over a
      // scale of at least kMinScale), so 0 * the inlier loss is 0.
      cost += inlier * 0.5 * r * r * (1.0 - q + q * q / 3.0) + (measurable - inlier) * saturated;
      weight_sum += w;
      psi2 += w * w * r * r;
      psi_slope += inlier * (1.0 - q) * (1.0 - 5.0 * q);
      inlier_r2 += inlier * r * r;
      inliers += inlier;
      // dr = dG / |grad G| - 4 r ig^2 (ur dur + vr dvr): the derivative of G and of
      // the gradient's length, with (ur, vr) = (u / rx^2, v / ry^2).
      const double ig2 = 2.0 * ig;
      const double k2 = 4.0 * r * ig * ig;
      const double j0 = (-cphi * ur + sphi * vr) * ig2 - k2 * (-cphi * ur * irx2 + sphi * vr * iry2);
      const double j1 = (-sphi * ur - cphi * vr) * ig2 - k2 * (-sphi * ur * irx2 - cphi * vr * iry2);
      const double j2 = -u * ur * irx * ig2 + k2 * 2.0 * ur * ur * irx;
      const double j3 = -v * vr * iry * ig2 + k2 * 2.0 * vr * vr * iry;
      const double j4 = u * v * (irx2 - iry2) * ig2 - k2 * (ur * v * irx2 - vr * u * iry2);
      const double w0 = w * j0, w1 = w * j1, w2 = w * j2, w3 = w * j3, w4 = w * j4;
      g0 += w0 * r;
      g1 += w1 * r;
      g2 += w2 * r;
      g3 += w3 * r;
      g4 += w4 * r;
      h00 += w0 * j0;
      h10 += w1 * j0;
      h11 += w1 * j1;
      h20 += w2 * j0;
      h21 += w2 * j1;
      h22 += w2 * j2;
      h30 += w3 * j0;
      h31 += w3 * j1;
      h32 += w3 * j2;
      h33 += w3 * j3;
      h40 += w4 * j0;
      h41 += w4 * j1;
      h42 += w4 * j2;
      h43 += w4 * j3;
      h44 += w4 * j4;
    }
    if constexpr (kTally) {
      for (Eigen::Index i = begin; i < end; ++i)
        tally->histogram->add(block_abs_r[static_cast<std::size_t>(i - begin)]);
      tally->record_outliers(block_abs_r.data(), begin, end, cut);
    }
  }
  Pass pass;
  pass.gradient << g0, g1, g2, g3, g4;
  pass.information << h00, h10, h20, h30, h40,  //
      h10, h11, h21, h31, h41,                  //
      h20, h21, h22, h32, h42,                  //
      h30, h31, h32, h33, h43,                  //
      h40, h41, h42, h43, h44;
  pass.cost = cost;
  pass.weight_sum = weight_sum;
  pass.psi2 = psi2;
  pass.psi_slope = psi_slope;
  pass.inlier_r2 = inlier_r2;
  pass.inliers = static_cast<std::size_t>(inliers);
  return pass;
}

// The outliers of a part whose worker could not keep them, found again on the
// calling thread (where a failed allocation is thrown as usual).
PartTally lost_outliers(const double* data, internal::Part part, const Eigen::Vector2d& mean, double inv_spread,
                        const EllipseGeometry& g, double scale) {
  MedianHistogram scratch = MedianHistogram::coarse();
  PartTally again{&scratch, {}, false};
  accumulate_part<true>(data, part, mean, inv_spread, g, scale, &again);
  if (again.lost) throw std::bad_alloc();
  return again;
}

void add(Pass& total, const Pass& p) {
  total.information += p.information;
  total.gradient += p.gradient;
  total.cost += p.cost;
  total.weight_sum += p.weight_sum;
  total.psi2 += p.psi2;
  total.psi_slope += p.psi_slope;
  total.inlier_r2 += p.inlier_r2;
  total.inliers += p.inliers;
}

// The pass over the parts on `threads` threads, the parts' sums added in part
// order. With kTally their |r| go to a histogram per thread, added to tally's
// (counts: the same in any order), and their outliers to tally's in part order.
template <bool kTally>
Pass accumulate(Eigen::Ref<const Eigen::Matrix2Xd> points, const Eigen::Vector2d& mean, double inv_spread,
                const EllipseGeometry& g, double scale, Tally* tally, std::size_t threads) {
  struct Partial {
    Pass pass;
    PartTally tally;
  };
  const double* const data = points.data();  // contiguous: the callers make sure (stride 2)
  const Eigen::Index n = points.cols();
  threads = internal::thread_count(n, threads);
  std::vector<MedianHistogram> histograms;  // of the threads but the calling one, which fills tally's
  if constexpr (kTally) histograms.assign(threads - 1, tally->histogram);
  for (MedianHistogram& histogram : histograms) histogram.clear();
  std::vector<Partial> partials(static_cast<std::size_t>(internal::part_count(n)));
  internal::for_each_part(internal::part_count(n), threads, [&](std::size_t worker, Eigen::Index k) noexcept {
    Partial& partial = partials[static_cast<std::size_t>(k)];
    if constexpr (kTally) partial.tally.histogram = worker == 0 ? &tally->histogram : &histograms[worker - 1];
    partial.pass = accumulate_part<kTally>(data, internal::part(k, n), mean, inv_spread, g, scale, &partial.tally);
  });
  Pass pass = partials.front().pass;
  for (std::size_t k = 1; k < partials.size(); ++k) add(pass, partials[k].pass);
  if constexpr (kTally) {
    for (const MedianHistogram& histogram : histograms) tally->histogram.merge(histogram);
    for (std::size_t k = 0; k < partials.size(); ++k) {
      const internal::Part part = internal::part(static_cast<Eigen::Index>(k), n);
      if (partials[k].tally.lost) partials[k].tally = lost_outliers(data, part, mean, inv_spread, g, scale);
      const std::vector<std::size_t>& outliers = partials[k].tally.outliers;
      tally->outliers.insert(tally->outliers.end(), outliers.begin(), outliers.end());
    }
  }
  return pass;
}

// accumulate's pass at an infinite scale (every measurable sample weighs 1),
// reduced to what summarise reads: J'J, sum r^2 and the count. With
// q = 1 / |grad G / 2|^2 the residual is r^2 = q G^2 / 4 and J = sqrt(q) K,
// K free of square roots, so J'J = sum q K K' needs one division per sample and
// no square root. K is accumulate's J / sqrt(q) simplified, in (ur, vr) =
// (u / rx^2, v / ry^2) and h = G q / 2: the centre's two entries are
// K_uv = (ur (1 - h / rx^2), vr (1 - h / ry^2)), turned by the constant rotation
// (to_centre, applied to the sums once), K_rx = ur^2 (2 h - rx^2) / rx,
// K_ry = vr^2 (2 h - ry^2) / ry and K_phi = u v (1/rx^2 - 1/ry^2) (1 - h (1/rx^2
// + 1/ry^2)) = ur vr (ry^2 - rx^2) (1 - h (1/rx^2 + 1/ry^2)). The loop sums K
// without its constant factors (1 / rx, 1 / ry, ry^2 - rx^2), which scale the
// sums once after it: the loop is bound by its multiplications, and this way it
// does 39 of them per sample instead of 50. The same sums as accumulate's, to
// rounding.
// Samples per block of the plain pass: their offsets from the centre (8 KiB on
// the stack) go to the sink after each block's vectorised loop.
constexpr Eigen::Index kCentredBlock = 512;

// plain_pass's sums over one part: the lower triangle of sum K K' q (the
// centre along the axes), sum G^2 q and the measurable samples.
struct PlainSums {
  std::array<double, 15> h{};
  double g2_sum = 0.0, measured = 0.0;
};

SWINGLAB_VECTOR_CLONES PlainSums plain_sums(const double* data, internal::Part part, const Eigen::Vector2d& mean,
                                            double inv_spread, const EllipseGeometry& g, CentredBlockSink* sink,
                                            std::size_t worker) noexcept {
  const double cphi = std::cos(g.phi), sphi = std::sin(g.phi);
  const double rx2 = g.rx * g.rx, ry2 = g.ry * g.ry;
  const double irx2 = 1.0 / rx2, iry2 = 1.0 / ry2;
  // (ur, vr) from the offsets (dx, dy) in input units: the normalisation, the
  // rotation by -phi and the division by the squared semi-axes in one.
  const double uxr = cphi * irx2 * inv_spread, uyr = sphi * irx2 * inv_spread;
  const double vxr = -sphi * iry2 * inv_spread, vyr = cphi * iry2 * inv_spread;
  const double half_irx2 = 0.5 * irx2, half_iry2 = 0.5 * iry2, half_axis_sum = 0.5 * (irx2 + iry2);
  const double mx = mean.x(), my = mean.y();
  const double cx = g.cx / inv_spread, cy = g.cy / inv_spread;  // from the mean, input units
  double h00 = 0, h10 = 0, h11 = 0, h20 = 0, h21 = 0, h22 = 0, h30 = 0, h31 = 0, h32 = 0, h33 = 0, h40 = 0, h41 = 0,
         h42 = 0, h43 = 0, h44 = 0;  // lower triangle of sum K K' q, the centre along the axes (u, v)
  double g2_sum = 0.0, measured = 0.0;
  std::array<double, kCentredBlock> block_dx, block_dy;
  for (Eigen::Index begin = part.begin; begin < part.end; begin += kCentredBlock) {
    const Eigen::Index end = std::min(begin + kCentredBlock, part.end);
#pragma omp simd reduction(+ : h00, h10, h11, h20, h21, h22, h30, h31, h32, h33, h40, h41, h42, h43, h44, g2_sum, \
                               measured)
    for (Eigen::Index i = begin; i < end; ++i) {
      // Centred on the mean first, then on the centre: no multiplication (the loop's bound).
      const double dx = (data[2 * i] - mx) - cx;
      const double dy = (data[2 * i + 1] - my) - cy;
      block_dx[static_cast<std::size_t>(i - begin)] = dx;
      block_dy[static_cast<std::size_t>(i - begin)] = dy;
      const double ur = uxr * dx + uyr * dy;
      const double vr = vxr * dx + vyr * dy;
      const double ur2 = ur * ur, vr2 = vr * vr;
      const double gradient2 = ur2 + vr2;  // |grad G / 2|^2
      // A point at the exact centre has no direction to measure along: it counts nowhere.
      const bool centred = !(gradient2 > 0.0);
      const double measurable = centred ? 0.0 : 1.0;
      const double q = centred ? 0.0 : 1.0 / gradient2;  // computed on every lane, then selected
      const double G = rx2 * ur2 + ry2 * vr2 - 1.0;  // u ur + v vr - 1
      const double qG = q * G;                        // 2 h
      g2_sum += qG * G;
      measured += measurable;
      const double k0 = ur * (1.0 - qG * half_irx2);
      const double k1 = vr * (1.0 - qG * half_iry2);
      const double k2 = ur2 * (qG - rx2);
      const double k3 = vr2 * (qG - ry2);
      const double k4 = ur * vr * (1.0 - qG * half_axis_sum);
      const double q0 = q * k0, q1 = q * k1, q2 = q * k2, q3 = q * k3, q4 = q * k4;
      h00 += q0 * k0;
      h10 += q1 * k0;
      h11 += q1 * k1;
      h20 += q2 * k0;
      h21 += q2 * k1;
      h22 += q2 * k2;
      h30 += q3 * k0;
      h31 += q3 * k1;
      h32 += q3 * k2;
      h33 += q3 * k3;
      h40 += q4 * k0;
      h41 += q4 * k1;
      h42 += q4 * k2;
      h43 += q4 * k3;
      h44 += q4 * k4;
    }
    if (sink) sink->add(worker, block_dx.data(), block_dy.data(), end - begin);
  }
  return {{h00, h10, h11, h20, h21, h22, h30, h31, h32, h33, h40, h41, h42, h43, h44}, g2_sum, measured};
}

// The plain pass (see plain_sums) over the parts on `threads` threads, their
// sums added in part order, then scaled and turned to the geometry's parameters.
Pass plain_pass(Eigen::Ref<const Eigen::Matrix2Xd> points, const Eigen::Vector2d& mean, double inv_spread,
                const EllipseGeometry& g, CentredBlockSink* sink, std::size_t threads) {
  const double* const data = points.data();  // contiguous: the callers make sure (stride 2)
  threads = internal::thread_count(points.cols(), threads);
  if (sink) sink->start(threads);
  const PlainSums sums = internal::reduce_parts(
      points.cols(), threads,
      [&](std::size_t worker, internal::Part part) noexcept {
        return plain_sums(data, part, mean, inv_spread, g, sink, worker);
      },
      [](PlainSums& total, const PlainSums& p) {
        for (std::size_t k = 0; k < total.h.size(); ++k) total.h[k] += p.h[k];
        total.g2_sum += p.g2_sum;
        total.measured += p.measured;
      });
  const auto& [h00, h10, h11, h20, h21, h22, h30, h31, h32, h33, h40, h41, h42, h43, h44] = sums.h;
  const double cphi = std::cos(g.phi), sphi = std::sin(g.phi);
  const double rx2 = g.rx * g.rx, ry2 = g.ry * g.ry;
  const double g2_sum = sums.g2_sum, measured = sums.measured;
  Matrix5d along_axes;
  along_axes << h00, h10, h20, h30, h40,  //
      h10, h11, h21, h31, h41,            //
      h20, h21, h22, h32, h42,            //
      h30, h31, h32, h33, h43,            //
      h40, h41, h42, h43, h44;
  // The constant factors of K left out of the loop; then d/d(cx, cy) = -R d/d(u, v), R the rotation by phi.
  Vector5d factors;
  factors << 1.0, 1.0, 1.0 / g.rx, 1.0 / g.ry, ry2 - rx2;
  Matrix5d to_centre = factors.asDiagonal();
  to_centre.topLeftCorner<2, 2>() << -cphi, sphi, -sphi, -cphi;
  const double r2_sum = 0.25 * g2_sum;
  Pass pass;
  pass.information = to_centre * along_axes * to_centre.transpose();
  pass.cost = 0.5 * r2_sum;
  pass.weight_sum = measured;
  pass.psi2 = r2_sum;
  pass.psi_slope = measured;
  pass.inlier_r2 = r2_sum;
  pass.inliers = static_cast<std::size_t>(measured);
  return pass;
}

EllipseGeometry step(const EllipseGeometry& g, const Vector5d& delta) {
  return {g.cx + delta(0), g.cy + delta(1), g.rx + delta(2), g.ry + delta(3), g.phi + delta(4)};
}

// Marquardt's step: (J'WJ + lambda diag(J'WJ)) delta = -J'Wr, by LDLT, lengthened
// by sum w / sum psi' (kMinCurvatureShare).
bool solve_step(const Pass& pass, double lambda, Vector5d& delta) {
  Vector5d diagonal = pass.information.diagonal();
  const double floor = kDampingFloor * std::max(diagonal.maxCoeff(), std::numeric_limits<double>::min());
  diagonal = diagonal.cwiseMax(floor);
  Matrix5d damped = pass.information;
  damped.diagonal() += lambda * diagonal;
  const Eigen::LDLT<Matrix5d> ldlt(damped);
  if (ldlt.info() != Eigen::Success) return false;
  const double share = pass.weight_sum > 0.0 ? pass.psi_slope / pass.weight_sum : 1.0;
  delta = -ldlt.solve(pass.gradient) / std::clamp(share, kMinCurvatureShare, 1.0);
  return delta.allFinite();
}

struct State {
  EllipseGeometry geometry;
  Pass pass;
  Tally tally;  // of the residuals at geometry
};

// The median |r| a scale implies: the centre of the window of a pass at it.
double median_of_scale(double scale) { return scale / kMadToSigma; }

// The robust scale 1.4826 median |r| at geometry from tally, filled by a pass
// there at scale; a median outside its window is located by a coarse pass and
// read from a fine one around it (passes counts them). Floored at kMinScale.
double scale_from(Eigen::Ref<const Eigen::Matrix2Xd> points, const Eigen::Vector2d& mean, double inv_spread,
                  const EllipseGeometry& geometry, double scale, const Tally& tally, int& passes,
                  std::size_t threads) {
  std::optional<double> median = tally.histogram.median();
  if (!median) {
    Tally search;
    search.histogram = MedianHistogram::coarse();
    accumulate<true>(points, mean, inv_spread, geometry, scale, &search, threads);
    ++passes;
    const double binade = search.histogram.median().value_or(0.0);  // the coarse window holds every double
    if (!(kMadToSigma * binade * MedianHistogram::kWindowFactor > kMinScale)) return kMinScale;
    search.reset(binade);
    accumulate<true>(points, mean, inv_spread, geometry, scale, &search, threads);
    ++passes;
    median = search.histogram.median();
  }
  return std::max(kMadToSigma * median.value_or(0.0), kMinScale);
}

// The robust scale of the residuals at geometry (one pass at an infinite scale),
// its window centred on the median of a subsample's residuals.
double scale_at(Eigen::Ref<const Eigen::Matrix2Xd> points, const Eigen::Vector2d& mean, double inv_spread,
                const EllipseGeometry& geometry, Pass& pass, int& passes, std::size_t threads) {
  const double inf = std::numeric_limits<double>::infinity();
  const Eigen::Index stride = std::max<Eigen::Index>(points.cols() / kScaleSubsample, 1);
  Eigen::Matrix2Xd subsample(2, (points.cols() + stride - 1) / stride);
  for (Eigen::Index i = 0; i < subsample.cols(); ++i) subsample.col(i) = points.col(i * stride);
  Tally tally;
  tally.histogram = MedianHistogram::coarse();
  accumulate<true>(subsample, mean, inv_spread, geometry, inf, &tally, 1);
  tally.reset(tally.histogram.median().value_or(0.0));
  pass = accumulate<true>(points, mean, inv_spread, geometry, inf, &tally, threads);
  ++passes;
  return scale_from(points, mean, inv_spread, geometry, inf, tally, passes, threads);
}

// Levenberg-Marquardt at a fixed scale from state, until it converges or an
// accepted step moves the scale; returns the number of passes.
int minimise(Eigen::Ref<const Eigen::Matrix2Xd> points, const Eigen::Vector2d& mean, double inv_spread, double scale,
             State& state, Tally& trial_tally, std::size_t threads) {
  double lambda = kInitialDamping;
  int passes = 0;
  for (int iteration = 0; iteration < kMaxIterations && lambda <= kMaxDamping; ++iteration) {
    Vector5d delta;
    if (!solve_step(state.pass, lambda, delta)) {
      lambda *= kDampingFactor;
      continue;
    }
    if (delta.cwiseAbs().maxCoeff() < kStepTolerance) break;
    if (lambda <= kInitialDamping && delta.dot(state.pass.information * delta) < kStepDecrementTolerance * scale * scale)
      break;
    const EllipseGeometry trial = step(state.geometry, delta);
    if (!valid(trial)) {
      lambda *= kDampingFactor;
      continue;
    }
    trial_tally.reset(median_of_scale(scale));
    Pass trial_pass = accumulate<true>(points, mean, inv_spread, trial, scale, &trial_tally, threads);
    ++passes;
    if (trial_pass.cost <= state.pass.cost) {
      state.geometry = trial;
      state.pass = trial_pass;
      std::swap(state.tally, trial_tally);
      lambda = std::max(lambda / kDampingFactor, kMinDamping);
      // A step that has already moved the residuals' scale by more than
      // kScaleTolerance (from the direct fit's, inflated by outliers) ends the
      // round: further steps at the old scale would be redone at the new one.
      if (const std::optional<double> median = state.tally.histogram.median();
          median && std::abs(std::max(kMadToSigma * *median, kMinScale) - scale) > kScaleTolerance * scale)
        break;
    } else {
      lambda *= kDampingFactor;
    }
  }
  return passes;
}

// Canonical form rx >= ry, phi in (-pi/2, pi/2]; swapping the axes turns phi
// a quarter and swaps the rx and ry rows and columns of the information.
void canonicalise(EllipseGeometry& g, Matrix5d& information) {
  if (g.ry > g.rx) {
    std::swap(g.rx, g.ry);
    g.phi += std::numbers::pi / 2.0;
    information.row(2).swap(information.row(3));
    information.col(2).swap(information.col(3));
  }
  g.phi = std::remainder(g.phi, std::numbers::pi);  // [-pi/2, pi/2]
  if (g.phi <= -std::numbers::pi / 2.0) g.phi += std::numbers::pi;
}

// The summary of a pass at its geometry (see RefinedEllipse).
RefinedEllipse summarise(const EllipseGeometry& geometry, const Pass& pass) {
  RefinedEllipse out;
  out.geometry = geometry;
  out.inlier_count = pass.inliers;
  out.inlier_r2 = pass.inlier_r2;
  const double n = static_cast<double>(pass.inliers);
  out.information = pass.weight_sum > 0.0 ? Matrix5d(pass.information * (n / pass.weight_sum)) : pass.information;
  canonicalise(out.geometry, out.information);
  if (pass.inliers > 5 && pass.psi_slope > 0.0) {
    const double mean_slope = pass.psi_slope / n;
    out.residual_variance = pass.psi2 / (n - 5.0) / (mean_slope * mean_slope);
  }
  return out;
}

}  // namespace

RefinedEllipse refine_ellipse(Eigen::Ref<const Eigen::Matrix2Xd> points, const Eigen::Vector2d& mean, double spread,
                              const EllipseGeometry& start, double start_scale, std::size_t threads) {
  if (points.outerStride() != 2)
    return refine_ellipse(Eigen::Matrix2Xd(points), mean, spread, start, start_scale, threads);
  const double inv_spread = 1.0 / spread;
  int passes = 0;
  State state{start, {}, {}};
  // The first scale comes from the direct fit's residuals, from the caller's
  // pass when it gave it.
  double scale = start_scale;
  if (!(scale > 0.0)) scale = scale_at(points, mean, inv_spread, start, state.pass, passes, threads);
  state.tally.reset(median_of_scale(scale));
  state.pass = accumulate<true>(points, mean, inv_spread, start, scale, &state.tally, threads);
  ++passes;
  Tally trial_tally;
  for (int round = 0; round < kMaxScaleRounds; ++round) {
    passes += minimise(points, mean, inv_spread, scale, state, trial_tally, threads);
    const double next = scale_from(points, mean, inv_spread, state.geometry, scale, state.tally, passes, threads);
    if (std::abs(next - scale) <= kScaleTolerance * scale) break;
    scale = next;
    state.tally.reset(median_of_scale(scale));
    state.pass = accumulate<true>(points, mean, inv_spread, state.geometry, scale, &state.tally, threads);
    ++passes;
  }

  RefinedEllipse out = summarise(state.geometry, state.pass);
  out.passes = passes;
  out.scale = scale;
  out.outliers = std::move(state.tally.outliers);  // ascending: the pass visits the samples in order
  return out;
}

RefinedEllipse evaluate_ellipse(Eigen::Ref<const Eigen::Matrix2Xd> points, const Eigen::Vector2d& mean, double spread,
                                const EllipseGeometry& geometry, bool with_scale, CentredBlockSink* sink,
                                std::size_t threads) {
  if (points.outerStride() != 2)
    return evaluate_ellipse(Eigen::Matrix2Xd(points), mean, spread, geometry, with_scale, sink, threads);
  Pass pass;
  int passes = 0;
  double scale = 0.0;
  if (with_scale) {
    scale = scale_at(points, mean, 1.0 / spread, geometry, pass, passes, threads);
  } else {
    pass = plain_pass(points, mean, 1.0 / spread, geometry, sink, threads);
    passes = 1;
  }
  RefinedEllipse out = summarise(geometry, pass);
  out.passes = passes;
  out.scale = scale;
  return out;
}

MedianHistogram::MedianHistogram() : shift_(52), base_(0), bins_(2048), counts_(2048 + 2, 0) {}

void MedianHistogram::reset(double reference) {
  if (!(reference > 0.0) || !std::isfinite(reference * kWindowFactor)) {
    *this = MedianHistogram();
    return;
  }
  shift_ = 52 - kMantissaBits;
  base_ = static_cast<std::int64_t>(std::bit_cast<std::uint64_t>(reference / kWindowFactor) >> shift_);
  bins_ = kFineBins;
  counts_.assign(static_cast<std::size_t>(bins_) + 2, 0);
}

std::optional<double> MedianHistogram::median() const {
  std::uint64_t total = 0;
  for (const std::uint64_t c : counts_) total += c;
  if (total == 0) return std::nullopt;
  const std::uint64_t rank = total / 2;
  std::uint64_t below = counts_[0];
  if (rank < below) return std::nullopt;
  for (std::int64_t bin = 0; bin < bins_; ++bin) {
    const std::uint64_t count = counts_[static_cast<std::size_t>(bin + 1)];
    if (rank < below + count) {
      const auto value = [&](std::int64_t key) { return std::bit_cast<double>(static_cast<std::uint64_t>(key) << shift_); };
      const double lo = value(base_ + bin), hi = value(base_ + bin + 1);
      return lo + (hi - lo) * (static_cast<double>(rank - below) + 0.5) / static_cast<double>(count);
    }
    below += count;
  }
  return std::nullopt;
}

}  // namespace swinglab::analysis
