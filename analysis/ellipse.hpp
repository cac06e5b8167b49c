// The geometric ellipse shared by the fit, the compensation and the comparison.
#pragma once

#include <Eigen/Core>

namespace swinglab::analysis {

// Canonical form: rx is the semi-major axis and lies along the direction phi,
// measured counter-clockwise from the sensor's +x axis, phi in (-pi/2, pi/2];
// ry is the semi-minor axis, so rx >= ry > 0. A circle has phi = 0.
// This is the paper's (Cx, Cy, Rx, Ry, phi) of Table 1, made unique.
struct Ellipse {
  Eigen::Vector2d center = Eigen::Vector2d::Zero();
  double rx = 0.0;
  double ry = 0.0;
  double phi = 0.0;
};

}  // namespace swinglab::analysis
