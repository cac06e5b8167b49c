// Ellipsoid calibration on real three-axis recordings from the shared folder:
// the sphere recordings fit, the QMC5883L centre matches its author's own
// calibration, the static and the partial-arc logs are refused.
#include <cmath>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/LU>
#include <gtest/gtest.h>

#include "analysis/ellipsoid_fit.hpp"

namespace swinglab::analysis {
namespace {

// Columns of a CSV with a header row, by name (the ingest module is not linked here).
std::map<std::string, std::vector<double>> read_csv(const std::string& relative) {
  std::map<std::string, std::vector<double>> columns;
  std::ifstream in(std::string(SWINGLAB_REAL_LOGS_DIR) + "/" + relative);
  EXPECT_TRUE(in.good()) << relative;
  std::string line;
  std::getline(in, line);
  std::vector<std::string> names;
  std::stringstream header(line);
  for (std::string name; std::getline(header, name, ',');) names.push_back(name);
  while (std::getline(in, line)) {
    std::stringstream row(line);
    std::size_t k = 0;
    for (std::string cell; std::getline(row, cell, ',') && k < names.size(); ++k) {
      columns[names[k]].push_back(std::stod(cell));
    }
  }
  return columns;
}

Eigen::Matrix3Xd field_of(const std::map<std::string, std::vector<double>>& columns) {
  const std::vector<double>& mx = columns.at("mx");
  Eigen::Matrix3Xd m(3, static_cast<Eigen::Index>(mx.size()));
  for (std::size_t i = 0; i < mx.size(); ++i) {
    m.col(static_cast<Eigen::Index>(i)) << mx[i], columns.at("my")[i], columns.at("mz")[i];
  }
  return m;
}

// Expected figures, measured on these recordings and asserted with margin:
// the HMC5883L resolves 1/1090 G ≈ 0.9 mG and hand tumbling adds motion
// noise; after the full model the residual is 0.46 % (full sphere) and 0.83 %
// (tilt sphere) of the 0.53 G field. Bounds: 0.7 % and 1.2 %.
constexpr double kFullSphereResidualPct = 0.7;
constexpr double kTiltSphereResidualPct = 1.2;
// The earth field at the recording site (Germany) is about 0.49 G; the board's
// own gain error puts the fitted radius at 0.53 G. Bound: 0.45–0.6 G.
constexpr double kMinFieldGauss = 0.45;
constexpr double kMaxFieldGauss = 0.6;

void expect_sphere_fit(const std::string& file, double max_residual_pct) {
  const auto fit = fit_ellipsoid(field_of(read_csv(file)));
  ASSERT_TRUE(fit.has_value()) << fit.error().message;
  const EllipsoidCalibration& cal = fit->calibration();
  EXPECT_EQ(fit->chosen, EllipsoidModel::Full) << fit->choice_reason;
  EXPECT_LT(cal.residual.pct, max_residual_pct) << file;
  EXPECT_GT(cal.field_magnitude, kMinFieldGauss);
  EXPECT_LT(cal.field_magnitude, kMaxFieldGauss);
  // The hand covered most of the sphere; the soft-iron correction removes most
  // of the offset-only model's residual.
  EXPECT_GT(fit->coverage.occupied_fraction, 0.85);
  EXPECT_TRUE(fit->coverage.missing_directions.empty());
  EXPECT_LT(cal.residual.rms, 0.3 * fit->sphere.residual.rms);
}

TEST(RealLogs3d, SunsidedFullSphereFits) {
  expect_sphere_fit("sunsided-hmc5883l/set-2_full-sphere/mag.csv", kFullSphereResidualPct);
}

TEST(RealLogs3d, SunsidedTiltSphereFits) {
  expect_sphere_fit("sunsided-hmc5883l/set-1_tilt-sphere/mag.csv", kTiltSphereResidualPct);
}

// The author's model m_cal = A·m + B puts the centre at −A⁻¹B. The recording it
// came from is not stated; both recordings' centres lie within 5 % of the field
// radius (≈ 54 counts) of it (measured: 34 counts noisy, 48 filtered), which is
// within the spread of the two recordings' own centres (61 counts apart).
constexpr double kAuthorCentreTolerance = 0.05;

TEST(RealLogs3d, QmcCentreMatchesAuthorCalibration) {
  std::ifstream in(std::string(SWINGLAB_REAL_LOGS_DIR) + "/qmc5883l-tomisuarez2/author_calibration_params.csv");
  std::vector<double> v;
  for (double x; in >> x;) v.push_back(x);
  ASSERT_EQ(v.size(), 12U);
  Eigen::Matrix3d a;
  a << v[0], v[1], v[2], v[3], v[4], v[5], v[6], v[7], v[8];
  const Eigen::Vector3d bias(v[9], v[10], v[11]);
  const Eigen::Vector3d author_centre = a.partialPivLu().solve(-bias);
  for (const char* file :
       {"qmc5883l-tomisuarez2/noisy_raw_data_mag.csv", "qmc5883l-tomisuarez2/filtered_raw_data_mag.csv"}) {
    const auto fit = fit_ellipsoid(field_of(read_csv(file)));
    ASSERT_TRUE(fit.has_value()) << fit.error().message;
    const EllipsoidCalibration& cal = fit->calibration();
    EXPECT_LT((cal.hard_iron - author_centre).norm(), kAuthorCentreTolerance * cal.field_magnitude) << file;
    // The offset is about six times the radius: strong hard iron, as documented.
    EXPECT_GT(cal.hard_iron.x(), 5.0 * cal.field_magnitude);
  }
}

TEST(RealLogs3d, PxPartialArcRefusedAsUnderCovered) {
  const auto fit = fit_ellipsoid(field_of(read_csv("px4-pyulog-sample/mag.csv")));
  ASSERT_FALSE(fit.has_value());
  EXPECT_EQ(fit.error().kind, EllipsoidErrorKind::ThinCoverage) << fit.error().message;
  EXPECT_NE(fit.error().message.find("small arc"), std::string::npos);
}

TEST(RealLogs3d, UnmovedSensorRefused) {
  const auto fit =
      fit_ellipsoid(field_of(read_csv("sunsided-hmc5883l/set-2_unmoved-with-x-pointing-forward/mag.csv")));
  ASSERT_FALSE(fit.has_value());
  EXPECT_EQ(fit.error().kind, EllipsoidErrorKind::DegenerateSpread) << fit.error().message;
}

TEST(RealLogs3d, LevelTurnsRefusedAsPlanar) {
  const auto fit =
      fit_ellipsoid(field_of(read_csv("sunsided-hmc5883l/set-2_rotate-ccw-around-z-pointing-up/mag.csv")));
  ASSERT_FALSE(fit.has_value());
  EXPECT_EQ(fit.error().kind, EllipsoidErrorKind::Planar) << fit.error().message;
}

TEST(RealLogs3d, XioLevelSpinsAndTiltsMissTheUpwardField) {
  const auto fit = fit_ellipsoid(field_of(read_csv("xio-fusion/mag.csv")));
  ASSERT_FALSE(fit.has_value());
  EXPECT_EQ(fit.error().kind, EllipsoidErrorKind::ThinCoverage) << fit.error().message;
  EXPECT_NE(fit.error().message.find("+z"), std::string::npos);
}

}  // namespace
}  // namespace swinglab::analysis
