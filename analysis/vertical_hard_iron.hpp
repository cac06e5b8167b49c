// The vertical hard iron of a level turn: on a sensor that tilts while it
// turns, an offset hz in mz leaks into the levelled field (seed paper eqs. 2-3:
// Xh gains hz cos(roll) sin(pitch), Yh loses hz sin(roll)), by an amount that
// varies with the tilt and so bends the horizontal ellipse. The ellipsoid fit
// that would give hz is refused for a level turn (the field spans no sphere),
// so hz is estimated jointly with the horizontal ellipse instead.
#pragma once

#include <expected>
#include <span>

#include <Eigen/Core>

#include "analysis/ellipse_fit.hpp"

namespace swinglab::analysis {

// An offset in mz, in the field's unit, with its 1-sigma uncertainty from the residuals.
struct VerticalOffset {
  double hz = 0.0;
  double sigma = 0.0;
};

struct VerticalHardIron {
  VerticalOffset offset;
  bool applied = false;   // significant (|hz| > 3 sigma), so removed from `points`
  int iterations = 0;     // Gauss-Newton steps taken
  Eigen::Matrix2Xd points;  // the levelled field, hz removed when applied
};

// Estimates hz from the field levelled with it in place (horizontal_components
// of the raw field) and the per-sample pitch and roll (degrees, tilt.hpp
// frames), by variable projection: each step fits the ellipse to the levelled
// points (the direct fit) and solves the Sampson residuals r_i, linear in hz
// through d_i = d(levelled point)/d(hz) = -(cos(roll) sin(pitch), -sin(roll)),
// for the step in hz. A constant tilt only shifts the ellipse (hz is then
// neither determined nor harmful), so hz is applied only when significant.
// The three spans have one value per column. Fails with the fit's error when
// the levelled points trace no ellipse.
std::expected<VerticalHardIron, FitError> estimate_vertical_hard_iron(Eigen::Ref<const Eigen::Matrix2Xd> levelled,
                                                                     std::span<const double> pitch_deg,
                                                                     std::span<const double> roll_deg);

}  // namespace swinglab::analysis
