// The direction of a plane vector in degrees, counter-clockwise from +x in
// [0, 360), without a call to atan2 per sample, so that loops over it
// vectorise: the headings of a swing to a unit in the last place, and the
// coverage bins of the fit to the precision they need.
// Not part of the module's API.
#pragma once

#include <cmath>
#include <numbers>

namespace swinglab::analysis::internal {

// tan(pi/8): above it atan(t) = pi/4 + atan((t - 1) / (t + 1)), so that the
// polynomial below only sees |x| <= tan(pi/8).
inline constexpr double kTanEighthTurn = 0.41421356237309503;

// atan(x) for |x| < 7/16 as x - x z P(z), z = x^2, with the coefficients of
// fdlibm's s_atan.c (its error there is below one unit in the last place),
// evaluated in two chains of z^2 for the vector units.
inline double atan_small(double x) {
  const double z = x * x, w = z * z;
  const double even = 3.33333333333329318027e-01 +
                      w * (1.42857142725034663711e-01 +
                           w * (9.09088713343650656196e-02 +
                                w * (6.66107313738753120669e-02 +
                                     w * (4.97687799461593236017e-02 + w * 1.62858201153657823623e-02))));
  const double odd = -1.99999999998764832476e-01 +
                     w * (-1.11111104054623557880e-01 +
                          w * (-7.69187620504482999495e-02 +
                               w * (-5.83357013379057348645e-02 + w * -3.65315727442169155270e-02)));
  return x - x * (z * even + w * odd);
}

// atan(x) for |x| <= tan(pi/8), to 5.2e-12 rad (3.0e-10 deg), as x + x z P(z),
// z = x^2: a polynomial of degree 13 fitted to atan on the interval by Lawson's
// iteration (weighted least squares that converge to the minimax error), with
// 4 multiply-adds fewer than atan_small. Enough for the coverage of a fit, not
// for a heading: see kCoverageAngleErrorDeg.
inline double atan_coverage(double x) {
  const double z = x * x, w = z * z;
  const double even = -3.33333317922546670e-01 + w * (-1.42808860497609320e-01 + w * -8.41703214939213700e-02);
  const double odd = 1.99998562013543520e-01 + w * (1.10327334742046260e-01 + w * 4.63318528108747300e-02);
  return x + x * z * (even + z * odd);
}

// The largest error of coverage_angle_deg against atan2 * 180 / pi (+ 360),
// deg: atan_coverage's, and the roundings of the quadrant's sum (below 1e-13).
// A sample then lands in the 0.1-deg bin of its exact angle unless it lies
// within 3e-10 deg of the bin's edge (a tie, physically), and a gap between
// two samples is measured to within twice this: 6e-10 deg, below the 1e-9 deg
// to which the coverage's figures are asserted.
inline constexpr double kCoverageAngleErrorDeg = 3.1e-10;

// The angle of (x, y) in [0, 360) deg, as atan2(y, x) * 180 / pi (+ 360 when
// negative) gives it, to within the error of atan_reduced on |t| <= tan(pi/8)
// and a unit in the last place: the quadrant from the signs, then
// a = atan(min / max) of |x|, |y| in [0, 45] deg, which lies along the
// quadrant's first axis or back from its second (90 - a). Selects, not
// branches. (0, 0) and -0 are 0; a NaN coordinate gives its quadrant's start.
template <double (*atan_reduced)(double)>
inline double angle_deg_with(double x, double y) {
  constexpr double kRadToDeg = 180.0 / std::numbers::pi;
  const double ax = std::abs(x), ay = std::abs(y);
  // Quadrants 0 and 2 start on the x axis (the angle is atan(ay / ax)), 1 and 3 on the y axis.
  const bool west = x < 0.0, south = y < 0.0;
  const double quadrant = south ? (west ? 2.0 : 3.0) : (west ? 1.0 : 0.0);
  const double along = (west == south) ? ay : ax;  // the coordinate across the quadrant's first axis
  const double lo = ax < ay ? ax : ay, hi = ax < ay ? ay : ax;
  const bool wide = lo > kTanEighthTurn * hi;
  const double denominator = wide ? lo + hi : hi;
  double t = (wide ? lo - hi : lo) / (denominator > 0.0 ? denominator : 1.0);
  t = ((t >= -1.0) & (t <= 1.0)) ? t : 0.0;  // NaN coordinates: at the quadrant's start
  const double a = ((wide ? std::numbers::pi / 4.0 : 0.0) + atan_reduced(t)) * kRadToDeg;
  const double angle = 90.0 * quadrant + (along <= lo ? a : 90.0 - a);
  return angle < 360.0 ? angle : 0.0;  // 360 - a rounded to 360: the turn's start, as atan2 + 360 is
}

// To within a unit in the last place of atan2's.
inline double angle_deg(double x, double y) { return angle_deg_with<atan_small>(x, y); }

// To within kCoverageAngleErrorDeg: the coverage bins and gaps of a fit.
inline double coverage_angle_deg(double x, double y) { return angle_deg_with<atan_coverage>(x, y); }

}  // namespace swinglab::analysis::internal
