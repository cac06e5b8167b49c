// The exact angle wraps against the std::remainder / std::fmod forms they replace
// on every sample: equal bit for bit, signed zeros included.
#include <cmath>
#include <limits>
#include <random>
#include <vector>

#include <gtest/gtest.h>

#include "analysis/deviation.hpp"
#include "analysis/reference.hpp"

namespace swinglab::analysis {
namespace {

double remainder_wrap_180(double deg) {
  double wrapped = std::remainder(deg, 360.0);
  if (wrapped <= -180.0) wrapped += 360.0;
  return wrapped + 0.0;
}

double fmod_wrap_360(double deg) {
  double wrapped = std::fmod(deg, 360.0);
  if (wrapped < 0.0) wrapped += 360.0;
  if (wrapped >= 360.0) wrapped -= 360.0;
  return wrapped + 0.0;
}

// The edges of both fast ranges, their neighbours one ulp away, and many values around them.
std::vector<double> probe_values() {
  std::vector<double> values;
  for (double edge : {0.0, 180.0, 360.0, 540.0, 720.0, 1e-300, 1e6 + 0.25, 1e12}) {
    for (double v : {edge, std::nextafter(edge, 0.0), std::nextafter(edge, 2e12)}) {
      values.push_back(v);
      values.push_back(-v);
    }
  }
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> wide(-2000.0, 2000.0);
  for (int i = 0; i < 100000; ++i) values.push_back(wide(rng));
  return values;
}

TEST(Wrap, Wrap180IsTheRemainderWrap) {
  for (double v : probe_values()) {
    const double expected = remainder_wrap_180(v);
    EXPECT_EQ(wrap_180(v), expected) << v;
    EXPECT_EQ(std::signbit(wrap_180(v)), std::signbit(expected)) << v;
  }
  EXPECT_TRUE(std::isnan(wrap_180(std::numeric_limits<double>::quiet_NaN())));
  EXPECT_TRUE(std::isnan(wrap_180(std::numeric_limits<double>::infinity())));
}

TEST(Wrap, ShiftedReferenceIsTheFmodWrap) {
  const std::vector<double> values = probe_values();
  const std::vector<double> shifted = shift_reference(values, 0.0);
  ASSERT_EQ(shifted.size(), values.size());
  for (std::size_t i = 0; i < values.size(); ++i) {
    EXPECT_EQ(shifted[i], fmod_wrap_360(values[i])) << values[i];
    EXPECT_FALSE(std::signbit(shifted[i])) << values[i];
  }
}

}  // namespace
}  // namespace swinglab::analysis
