// Case comparison and hard/soft-iron classification.
#include "analysis/comparison.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <numbers>
#include <stdexcept>

namespace swinglab::analysis {
namespace {

CaseRow row_of(std::string_view name, const SwingAnalysis& a) {
  return CaseRow{std::string(name), a.fit.ellipse, a.fit.sigma, a.fit.axis_ratio, a.fit.phi_determined};
}

double ratio_sigma(const CaseRow& r) {
  const double rel_x = r.sigma.rx / r.ellipse.rx;
  const double rel_y = r.sigma.ry / r.ellipse.ry;
  return r.axis_ratio * std::hypot(rel_x, rel_y);
}

CaseChange change_of(const CaseRow& base, const CaseRow& row) {
  CaseChange ch;
  const double radius = 0.5 * (base.ellipse.rx + base.ellipse.ry);
  const Eigen::Vector2d shift = row.ellipse.center - base.ellipse.center;
  ch.center_shift = shift.norm();
  const double var_x = row.sigma.cx * row.sigma.cx + base.sigma.cx * base.sigma.cx;
  const double var_y = row.sigma.cy * row.sigma.cy + base.sigma.cy * base.sigma.cy;
  // Sigma of |shift| along the shift's direction (the mean of both when it is zero).
  ch.center_shift_sigma = ch.center_shift > 0.0
                              ? std::sqrt((shift.x() * shift.x() * var_x + shift.y() * shift.y() * var_y) /
                                          (ch.center_shift * ch.center_shift))
                              : std::sqrt(0.5 * (var_x + var_y));
  ch.center_shift_pct = 100.0 * ch.center_shift / radius;
  ch.center_threshold = std::max(kSignificanceSigmas * ch.center_shift_sigma, kCenterMoveFraction * radius);
  ch.center_moved = ch.center_shift > ch.center_threshold;

  ch.drx = row.ellipse.rx - base.ellipse.rx;
  ch.dry = row.ellipse.ry - base.ellipse.ry;
  ch.drx_sigma = std::hypot(row.sigma.rx, base.sigma.rx);
  ch.dry_sigma = std::hypot(row.sigma.ry, base.sigma.ry);
  ch.radius_threshold_rx = std::max(kSignificanceSigmas * ch.drx_sigma, kRadiusChangeFraction * radius);
  ch.radius_threshold_ry = std::max(kSignificanceSigmas * ch.dry_sigma, kRadiusChangeFraction * radius);
  ch.daxis_ratio = row.axis_ratio - base.axis_ratio;
  ch.axis_ratio_threshold = std::max(kSignificanceSigmas * std::hypot(ratio_sigma(row), ratio_sigma(base)), kAxisRatioChange);
  ch.radii_changed = std::abs(ch.drx) > ch.radius_threshold_rx || std::abs(ch.dry) > ch.radius_threshold_ry ||
                     std::abs(ch.daxis_ratio) > ch.axis_ratio_threshold;

  double dphi = std::remainder(row.ellipse.phi - base.ellipse.phi, std::numbers::pi);
  if (dphi <= -std::numbers::pi / 2.0) dphi += std::numbers::pi;
  ch.dphi = dphi;
  return ch;
}

std::string reason_of(const CaseChange& ch, double radius) {
  const double radius_pct = 100.0 * std::max(std::abs(ch.drx), std::abs(ch.dry)) / radius;
  char buffer[320];
  std::snprintf(buffer, sizeof buffer,
                "centre moved %.1f%% of the radius (%s %.1f%%); semi-axes changed up to %.2f%% (%s %.2f%%), "
                "axis ratio by %.4f (%s %.4f)",
                ch.center_shift_pct, ch.center_moved ? ">" : "<=", 100.0 * ch.center_threshold / radius, radius_pct,
                (std::abs(ch.drx) > ch.radius_threshold_rx || std::abs(ch.dry) > ch.radius_threshold_ry) ? ">" : "<=",
                100.0 * std::min(ch.radius_threshold_rx, ch.radius_threshold_ry) / radius, ch.daxis_ratio,
                std::abs(ch.daxis_ratio) > ch.axis_ratio_threshold ? ">" : "<=", ch.axis_ratio_threshold);
  return buffer;
}

}  // namespace

ComparisonTable compare_cases(const NamedAnalysis& baseline, const std::vector<NamedAnalysis>& cases) {
  if (baseline.analysis == nullptr) throw std::invalid_argument("compare_cases: null baseline analysis");
  ComparisonTable table;
  table.baseline = row_of(baseline.name, *baseline.analysis);
  table.baseline_zero_deg = baseline_zero_deg(*baseline.analysis);
  const double radius = 0.5 * (table.baseline.ellipse.rx + table.baseline.ellipse.ry);

  // Re-reference a run's compensated deviation to the baseline zero: its reference
  // was relative + zero_deg, it becomes relative + baseline zero.
  auto against_zero = [&](const SwingAnalysis& a) {
    const double shift = table.baseline_zero_deg - a.reference.zero_deg;
    std::vector<double> d(a.deviation_compensated_deg.size());
    std::transform(a.deviation_compensated_deg.begin(), a.deviation_compensated_deg.end(), d.begin(),
                   [&](double v) { return wrap_180(v + shift); });
    // A SwingAnalysis always has samples and finite deviations.
    return deviation_stats(d).value();
  };
  table.baseline_deviation = against_zero(*baseline.analysis);

  for (const NamedAnalysis& named : cases) {
    if (named.analysis == nullptr) throw std::invalid_argument("compare_cases: null case analysis");
    CaseComparison cmp;
    cmp.row = row_of(named.name, *named.analysis);
    cmp.change = change_of(table.baseline, cmp.row);
    cmp.against_baseline = against_zero(*named.analysis);
    if (cmp.change.center_moved && cmp.change.radii_changed) {
      cmp.disturbance = Disturbance::Combined;
    } else if (cmp.change.center_moved) {
      cmp.disturbance = Disturbance::HardIron;
    } else if (cmp.change.radii_changed) {
      cmp.disturbance = Disturbance::SoftIron;
    } else {
      cmp.disturbance = Disturbance::Unchanged;
    }
    cmp.reason = reason_of(cmp.change, radius);
    table.cases.push_back(std::move(cmp));
  }
  return table;
}

std::string_view to_string(Disturbance disturbance) {
  switch (disturbance) {
    case Disturbance::Unchanged: return "unchanged";
    case Disturbance::HardIron: return "hard_iron";
    case Disturbance::SoftIron: return "soft_iron";
    case Disturbance::Combined: return "combined";
  }
  return "unknown";
}

}  // namespace swinglab::analysis
