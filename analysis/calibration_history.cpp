#include "analysis/calibration_history.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>

namespace swinglab::analysis {
namespace {

constexpr double kRadToDeg = 180.0 / std::numbers::pi;

double mean_radius(const Ellipse& e) { return 0.5 * (e.rx + e.ry); }

// The anisotropic part of the soft iron, normalised by the mean radius:
// q = e (cos 2 phi, sin 2 phi), e = (rx - ry) / (rx + ry). Near a circle phi is
// undetermined but e is ~0, so q is well defined where phi is not.
Eigen::Vector2d anisotropy(const Ellipse& e) {
  const double ellipticity = (e.rx - e.ry) / (e.rx + e.ry);
  return ellipticity * Eigen::Vector2d(std::cos(2.0 * e.phi), std::sin(2.0 * e.phi));
}

// 1-sigma of each component of q, from the semi-axes' and phi's sigmas.
double anisotropy_sigma(const SwingFigures& s) {
  const double sum = s.ellipse.rx + s.ellipse.ry;
  const double de_drx = 2.0 * s.ellipse.ry / (sum * sum);
  const double de_dry = 2.0 * s.ellipse.rx / (sum * sum);
  const double sigma_e = std::hypot(de_drx * s.sigma.rx, de_dry * s.sigma.ry);
  const double ellipticity = (s.ellipse.rx - s.ellipse.ry) / sum;
  return std::hypot(sigma_e, 2.0 * ellipticity * s.sigma.phi);
}

// 1-sigma of the heading bound |dA| + hypot(dB, dC) + hypot(dD, dE) of one A-E
// fit: A has r / sqrt(N), each harmonic pair r sqrt(2 / N) for N samples spread
// over the turn with residual RMS r (least squares on orthogonal harmonics).
double smith_bound_sigma(const SmithCoefficients& k) {
  if (k.count == 0) return 0.0;
  const double n = static_cast<double>(k.count);
  const double a = k.residual_rms_deg / std::sqrt(n);
  const double pair = k.residual_rms_deg * std::sqrt(2.0 / n);
  return std::sqrt(a * a + 2.0 * pair * pair);
}

double smith_bound_deg(const SmithCoefficients& a, const SmithCoefficients& b) {
  return std::abs(b.a - a.a) + std::hypot(b.b - a.b, b.c - a.c) + std::hypot(b.d - a.d, b.e - a.e);
}

// A change counts when it passes both the sigma test and the heading floor.
bool significant(double value, double sigma, double heading_deg, const ChangePolicy& policy) {
  return value > policy.sigmas * sigma && heading_deg > policy.heading_floor_deg;
}

void measure_center(const SwingFigures& ref, const SwingFigures& cur, const ChangePolicy& policy, CalibrationChange& out) {
  const Eigen::Vector2d shift = cur.ellipse.center - ref.ellipse.center;
  out.center_shift = shift.norm();
  const Eigen::Vector2d var(cur.sigma.cx * cur.sigma.cx + ref.sigma.cx * ref.sigma.cx,
                            cur.sigma.cy * cur.sigma.cy + ref.sigma.cy * ref.sigma.cy);
  // Along the shift; the larger axis sigma when there is no shift to project on.
  out.center_shift_sigma = out.center_shift > 0.0
                               ? std::sqrt((shift.array().square() * var.array()).sum()) / out.center_shift
                               : std::sqrt(var.maxCoeff());
  out.center_heading_deg = std::atan2(out.center_shift, mean_radius(ref.ellipse)) * kRadToDeg;
  out.center_changed = significant(out.center_shift, out.center_shift_sigma, out.center_heading_deg, policy);
}

void measure_anisotropy(const SwingFigures& ref, const SwingFigures& cur, const ChangePolicy& policy,
                        CalibrationChange& out) {
  out.anisotropy_change = (anisotropy(cur.ellipse) - anisotropy(ref.ellipse)).norm();
  out.anisotropy_sigma = std::hypot(anisotropy_sigma(cur), anisotropy_sigma(ref));
  out.anisotropy_heading_deg = std::asin(std::min(1.0, out.anisotropy_change)) * kRadToDeg;
  out.anisotropy_changed =
      significant(out.anisotropy_change, out.anisotropy_sigma, out.anisotropy_heading_deg, policy);
  out.field_change_fraction = mean_radius(cur.ellipse) / mean_radius(ref.ellipse) - 1.0;
  out.field_magnitude_changed = std::abs(out.field_change_fraction) > kFieldMagnitudeChangeFraction;
}

void measure_smith(const SwingFigures& ref, const SwingFigures& cur, const ChangePolicy& policy, CalibrationChange& out) {
  if (!ref.smith || !cur.smith) return;
  const double bound = smith_bound_deg(*ref.smith, *cur.smith);
  const double sigma = std::hypot(smith_bound_sigma(*ref.smith), smith_bound_sigma(*cur.smith));
  out.smith_heading_deg = bound;
  out.smith_sigma_deg = sigma;
  out.smith_changed = significant(bound, sigma, bound, policy);
}

// The Table-1 vocabulary: hard iron when the centre moved, soft iron when the
// anisotropy did, combined for both. A change seen only in A-E is read from its
// terms: B, C are the hard iron's, D, E the soft iron's (eq. 3).
Disturbance classify(const SwingFigures& ref, const SwingFigures& cur, const CalibrationChange& c) {
  if (c.center_changed && c.anisotropy_changed) return Disturbance::Combined;
  if (c.center_changed) return Disturbance::HardIron;
  if (c.anisotropy_changed) return Disturbance::SoftIron;
  if (!c.smith_changed) return Disturbance::Unchanged;
  const double hard = std::hypot(cur.smith->b - ref.smith->b, cur.smith->c - ref.smith->c);
  const double soft = std::hypot(cur.smith->d - ref.smith->d, cur.smith->e - ref.smith->e);
  // A alone is the mounting or the reference index, not the iron.
  if (std::abs(cur.smith->a - ref.smith->a) > std::max(hard, soft)) return Disturbance::Unchanged;
  return hard >= soft ? Disturbance::HardIron : Disturbance::SoftIron;
}

template <typename... Figures>
std::string format(const char* pattern, Figures... figures) {
  char buffer[160];
  std::snprintf(buffer, sizeof buffer, pattern, figures...);
  return buffer;
}

std::string describe(const SwingFigures& ref, const SwingFigures& cur, const CalibrationChange& c) {
  const auto sigmas = [](double value, double sigma) { return sigma > 0.0 ? value / sigma : 0.0; };
  std::string text = format("centre moved %.2f %% of the field (%.2f deg of heading, %.1f sigma)",
                            100.0 * c.center_shift / mean_radius(ref.ellipse), c.center_heading_deg,
                            sigmas(c.center_shift, c.center_shift_sigma));
  text += format("; anisotropy changed %.3f (%.2f deg of heading, %.1f sigma)", c.anisotropy_change,
                 c.anisotropy_heading_deg, sigmas(c.anisotropy_change, c.anisotropy_sigma));
  if (c.smith_heading_deg) {
    text += format("; A-E curves differ by up to %.2f deg (%.1f sigma)", *c.smith_heading_deg,
                   sigmas(*c.smith_heading_deg, c.smith_sigma_deg.value_or(0.0)));
  }
  if (c.smith_changed && c.disturbance == Disturbance::Unchanged) {
    text += format("; A changed %+.2f deg: the mounting (lubber line) or the reference index moved",
                   cur.smith->a - ref.smith->a);
  }
  if (c.field_magnitude_changed) {
    text += format("; field magnitude changed %+.1f %% (no heading effect: site, unit or shielding)",
                   100.0 * c.field_change_fraction);
  }
  return text;
}

}  // namespace

CalibrationChange compare_swings(const SwingFigures& reference, const SwingFigures& current,
                                 const ChangePolicy& policy) {
  CalibrationChange out;
  measure_center(reference, current, policy, out);
  measure_anisotropy(reference, current, policy, out);
  measure_smith(reference, current, policy, out);
  out.disturbance = classify(reference, current, out);
  out.reason = describe(reference, current, out);
  return out;
}

std::vector<std::optional<CalibrationChange>> detect_changes(std::span<const SwingFigures> history,
                                                             std::optional<std::size_t> baseline,
                                                             const ChangePolicy& policy) {
  std::vector<std::optional<CalibrationChange>> out(history.size());
  for (std::size_t i = 1; i < history.size(); ++i) {
    if (baseline && *baseline == i) continue;
    const std::size_t reference = baseline && *baseline < i ? *baseline : i - 1;
    CalibrationChange change = compare_swings(history[reference], history[i], policy);
    change.reference_index = reference;
    out[i] = std::move(change);
  }
  return out;
}

}  // namespace swinglab::analysis
