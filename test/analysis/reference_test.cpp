// Uniform-rotation reference estimation.
#include "analysis/reference.hpp"

#include <cmath>
#include <vector>

#include <gtest/gtest.h>

namespace swinglab::analysis {
namespace {

std::vector<double> line(double start, double rate, std::size_t n, double dt) {
  std::vector<double> h(n);
  for (std::size_t i = 0; i < n; ++i) h[i] = std::fmod(std::fmod(start + rate * dt * static_cast<double>(i), 360.0) + 360.0, 360.0);
  return h;
}

TEST(Reference, RecoversCounterClockwiseTurnFromTime) {
  const std::size_t n = 1800;
  const double dt = 0.1;
  const double rate = -360.0 / (static_cast<double>(n) * dt);  // one turn over the log
  std::vector<double> t(n);
  for (std::size_t i = 0; i < n; ++i) t[i] = 5.0 + dt * static_cast<double>(i);
  const auto est = estimate_uniform_rotation(line(123.0, rate, n, dt), t).value();
  EXPECT_NEAR(est.start_deg, 123.0, 1e-9);
  EXPECT_NEAR(est.rate_deg_per_s, rate, 1e-9);
  EXPECT_FALSE(est.clockwise);
  EXPECT_TRUE(est.whole_turns);
  EXPECT_NEAR(est.turns, 1.0, 1e-12);
  const std::vector<double> ref = uniform_reference(est, t, n);
  EXPECT_NEAR(ref[900], std::fmod(123.0 + rate * dt * 900.0 + 360.0, 360.0), 1e-9);
}

TEST(Reference, WholeTurnConstraintKeepsSemicircularDeviationOutOfTheRate) {
  // A heading with a 5-deg semicircular error over one turn: the free line tilts
  // to absorb part of the sine, the whole-turn line does not.
  const std::size_t n = 3600;
  std::vector<double> h(n);
  for (std::size_t i = 0; i < n; ++i) {
    const double truth = 0.1 * static_cast<double>(i);
    h[i] = std::fmod(truth + 5.0 * std::sin(truth * 3.14159265358979 / 180.0) + 360.0, 360.0);
  }
  const auto whole = estimate_uniform_rotation(h, {}, RateMode::WholeTurns).value();
  const auto free = estimate_uniform_rotation(h, {}, RateMode::Free).value();
  EXPECT_NEAR(whole.rate_deg_per_s, 0.1, 1e-12);  // per sample
  EXPECT_GT(std::abs(free.rate_deg_per_s - 0.1), 1e-4);
}

TEST(Reference, PartialArcKeepsFreeRate) {
  const auto est = estimate_uniform_rotation(line(10.0, 0.05, 1000, 1.0), {}).value();  // a 50-deg arc
  EXPECT_FALSE(est.whole_turns);
  EXPECT_NEAR(est.rate_deg_per_s, 0.05, 1e-12);
  EXPECT_NEAR(est.turns, 50.0 / 360.0, 1e-9);
}

TEST(Reference, ShiftsAndWraps) {
  const std::vector<double> r = shift_reference(std::vector{350.0, 5.0}, 20.0);
  EXPECT_NEAR(r[0], 10.0, 1e-12);
  EXPECT_NEAR(r[1], 25.0, 1e-12);
}

TEST(Reference, RejectsBadInput) {
  EXPECT_EQ(estimate_uniform_rotation(std::vector{1.0}, {}).error().kind, ReferenceErrorKind::TooFewSamples);
  EXPECT_EQ(estimate_uniform_rotation(std::vector{1.0, 2.0}, std::vector{1.0}).error().kind,
            ReferenceErrorKind::LengthMismatch);
  EXPECT_EQ(estimate_uniform_rotation(std::vector{1.0, 2.0}, std::vector{3.0, 3.0}).error().kind,
            ReferenceErrorKind::NoProgress);
  EXPECT_EQ(estimate_uniform_rotation(std::vector{1.0, std::nan("")}, {}).error().kind, ReferenceErrorKind::NonFinite);
}

}  // namespace
}  // namespace swinglab::analysis
