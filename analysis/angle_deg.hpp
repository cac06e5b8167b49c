// The direction of a plane vector in degrees, counter-clockwise from +x in
// [0, 360), without a call to atan2 per sample, so that loops over it
// vectorise: the coverage bins of the fit and the headings of a swing.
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

// The angle of (x, y) in [0, 360) deg, as atan2(y, x) * 180 / pi (+ 360 when
// negative) gives it, to within a unit in the last place: the quadrant from the signs, then
// a = atan(min / max) of |x|, |y| in [0, 45] deg, which lies along the
// quadrant's first axis or back from its second (90 - a). Selects, not
// branches. (0, 0) and -0 are 0; a NaN coordinate gives its quadrant's start.
inline double angle_deg(double x, double y) {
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
  const double a = ((wide ? std::numbers::pi / 4.0 : 0.0) + atan_small(t)) * kRadToDeg;
  const double angle = 90.0 * quadrant + (along <= lo ? a : 90.0 - a);
  return angle < 360.0 ? angle : 0.0;  // 360 - a rounded to 360: the turn's start, as atan2 + 360 is
}

}  // namespace swinglab::analysis::internal
