// Analysis of one log: its horizontal field, the analysis, the result document;
// for a stored log, saving it under (log, version, parameters).
#include "pipeline/analyze.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdio>
#include <string>
#include <utility>

#include <Eigen/Eigenvalues>
#include <Eigen/Geometry>

#include "analysis/ellipsoid_fit.hpp"
#include "analysis/sensor_axes.hpp"
#include "analysis/tilt.hpp"
#include "pipeline/attitude.hpp"
#include "pipeline/device_history.hpp"

namespace swinglab::pipeline {
namespace {

// The samples the analysis reads: turned into the vehicle's axes, or as logged.
const SampleTable& frame_of(const SampleTable& logged, const PipelineInput& input) {
  return input.vehicle_samples ? *input.vehicle_samples : logged;
}

// Turns one three-axis vector column set (mx, my, mz or ax, ay, az) in place.
void turn_columns(SampleTable& samples, const std::array<Channel, 3>& columns, const analysis::SensorAxes& axes) {
  const std::array<std::vector<double>, 3> logged = {samples[columns[0]], samples[columns[1]], samples[columns[2]]};
  for (std::size_t k = 0; k < 3; ++k) {
    const std::vector<double>& from = logged[static_cast<std::size_t>(axes.axis[k])];
    std::vector<double>& to = samples[columns[k]];
    for (std::size_t i = 0; i < from.size(); ++i) to[i] = axes.sign[k] * from[i];
  }
}

// Turns the attitude quaternion columns: R_ned<-vehicle = R_ned<-sensor · M⁻¹
// for M = vehicle_from_sensor. A mirroring M makes no rotation of it: the
// columns are dropped then (the axes are warned of as left-handed).
void turn_quaternion(SampleTable& samples, const analysis::SensorAxes& axes) {
  const std::array<Channel, 4> q = {Channel::qw, Channel::qx, Channel::qy, Channel::qz};
  if (!analysis::right_handed(axes)) {
    for (Channel channel : q) samples[channel].clear();
    return;
  }
  const Eigen::Quaterniond sensor_from_vehicle(Eigen::Matrix3d(analysis::vehicle_from_sensor(axes).transpose()));
  for (std::size_t i = 0; i < samples[Channel::qw].size(); ++i) {
    const Eigen::Quaterniond turned = Eigen::Quaterniond(samples[q[0]][i], samples[q[1]][i], samples[q[2]][i],
                                                         samples[q[3]][i]) * sensor_from_vehicle;
    samples[q[0]][i] = turned.w();
    samples[q[1]][i] = turned.x();
    samples[q[2]][i] = turned.y();
    samples[q[3]][i] = turned.z();
  }
}

// A copy of the samples with the field, and the accelerometer and gyro when
// logged (taken to share the magnetometer's axes), in the vehicle's forward,
// right and down axes (analysis/tilt.hpp). InvalidOption when the log has no mz.
std::expected<SampleTable, analysis::AnalysisError> in_vehicle_axes(const SampleTable& samples,
                                                                    const analysis::SensorAxes& axes) {
  if (!samples.has(Channel::mz)) {
    return std::unexpected(analysis::AnalysisError{
        analysis::AnalysisErrorKind::InvalidOption,
        "axes " + analysis::to_string(axes) + " name the sensor's three axes but the log has no mz column; give "
            "the two horizontal ones as FORWARD,RIGHT (e.g. axes=x,y)"});
  }
  SampleTable turned = samples;
  turn_columns(turned, {Channel::mx, Channel::my, Channel::mz}, axes);
  if (samples.has(Channel::ax) && samples.has(Channel::ay) && samples.has(Channel::az)) {
    turn_columns(turned, {Channel::ax, Channel::ay, Channel::az}, axes);
  }
  if (samples.has(Channel::gx) && samples.has(Channel::gy) && samples.has(Channel::gz)) {
    turn_columns(turned, {Channel::gx, Channel::gy, Channel::gz}, axes);
  }
  if (samples.has(Channel::qw) && samples.has(Channel::qx) && samples.has(Channel::qy) && samples.has(Channel::qz)) {
    turn_quaternion(turned, axes);
  }
  return turned;
}

// The (mx; my; mz) columns as a 3xN matrix; the log has mz.
Eigen::Matrix3Xd field_3d(const SampleTable& samples) {
  const std::size_t n = samples.size();
  Eigen::Matrix3Xd field(3, static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    field.col(static_cast<Eigen::Index>(i)) << samples[Channel::mx][i], samples[Channel::my][i],
        samples[Channel::mz][i];
  }
  return field;
}

// Share of accelerometer samples in motion above which a refused fit is put
// down to the acceleration: a hand-held swing with most samples off 1 g levels
// the field with tilts wrong by up to atan(0.1 g / 1 g) = 5.7 deg and more.
constexpr double kMovingShareLimit = 0.3;

// A field whose RMS spread about its mean is below this share of its size did
// not turn: one turn spreads the horizontal field by about its radius (a share
// near 1), sensor noise by well under 1 %.
constexpr double kStaticSpreadShare = 0.05;

// The angle between gravity and the field of a hand-held tumble varies by the
// accelerations (0.1 g tilts gravity by 5.7 deg) and the calibration's residual:
// 3-6 deg RMS on the real tumbles in the test data. Well past that, the
// accelerometer does not measure in the magnetometer's axes...
constexpr double kDipSpreadLimitDeg = 10.0;
// ...when one permutation of its axes makes the dip at least twice as steady
// (motion alone spoils every permutation alike).
constexpr double kDipSteadierShare = 0.5;

// The (ax; ay; az) columns as a 3xN matrix; the log has them.
Eigen::Matrix3Xd accel_3d(const SampleTable& samples) {
  const std::size_t n = samples.size();
  Eigen::Matrix3Xd accel(3, static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    accel.col(static_cast<Eigen::Index>(i)) << samples[Channel::ax][i], samples[Channel::ay][i],
        samples[Channel::az][i];
  }
  return accel;
}

// Refuses an accelerometer attitude whose dip against the calibrated field is
// not constant while a permutation of its axes would make it so (DipConsistency).
std::optional<analysis::AnalysisError> accelerometer_axes_mismatch(const std::optional<analysis::DipConsistency>& dip) {
  if (!dip || dip->logged_spread_deg <= kDipSpreadLimitDeg) return std::nullopt;
  if (dip->best_spread_deg > kDipSteadierShare * dip->logged_spread_deg) return std::nullopt;
  char figures[160];
  std::snprintf(figures, sizeof figures, "%.1f deg RMS over the log; read as %s it varies by %.1f deg",
                dip->logged_spread_deg, analysis::to_string(dip->best).c_str(), dip->best_spread_deg);
  return analysis::AnalysisError{
      analysis::AnalysisErrorKind::AccelerometerAxesMismatch,
      std::string("accelerometer axes mismatch: the accelerometer does not measure in the magnetometer's axes. The "
                  "angle between its gravity and the calibrated field, fixed by the dip in every attitude, varies by ") +
          figures + " (the magnetometer's x, y, z being the accelerometer's " + analysis::to_string(dip->best) +
          "). Log both sensors in one frame or map the accelerometer's columns so; the 3-D calibration (swinglab "
          "calibration, GET /api/v1/logs/{id}/calibration) needs no accelerometer"};
}

// A level turn levelled without a 3-D calibration: its offset in mz leaks
// into the levelled field as the sensor tilts, so it is estimated with the
// ellipse and removed when significant. A fit that fails here is left to the
// analysis, which refuses the points with its own reason.
void remove_vertical_hard_iron(const Attitude& attitude, PipelineInput& input) {
  std::expected<analysis::VerticalHardIron, analysis::FitError> vertical =
      analysis::estimate_vertical_hard_iron(input.points, attitude.pitch_deg, attitude.roll_deg);
  if (!vertical || !vertical->applied) return;
  input.points = std::move(vertical->points);
  input.vertical_hard_iron = vertical->offset;
}

// Replaces the sensor's (mx; my) by the horizontal components when the log has
// mz and an attitude (the one policy, choose_attitude). When the field covers
// the sphere well enough for the ellipsoid fit, the hard and full soft iron are
// removed in 3-D first, so tumbling logs are levelled on a calibrated field.
void project_tilted_field(const SampleTable& samples, AttitudeSource source, PipelineInput& input) {
  if (!samples.has(Channel::mz)) return;
  AttitudeChoice choice = choose_attitude(samples, source);
  input.warnings.insert(input.warnings.end(), choice.warnings.begin(), choice.warnings.end());
  Eigen::Matrix3Xd field = field_3d(samples);
  std::expected<analysis::EllipsoidFit, analysis::EllipsoidError> sphere = analysis::fit_ellipsoid(field);
  if (!choice.attitude) {
    if (sphere) {
      input.refusal = analysis::AnalysisError{
          analysis::AnalysisErrorKind::ThreeDimensional,
          "three-dimensional: the field covers the sphere (" + std::to_string(sphere->coverage.occupied_cells) +
              " directions) but the log has no attitude to level it; use the ellipsoid chain "
              "(swinglab calibration) or log pitch/roll or an accelerometer"};
    }
    return;
  }
  input.moving_samples = choice.attitude->moving_samples;
  if (sphere) analysis::calibrate_in_place(sphere->calibration(), field);
  const bool from_accelerometer = choice.attitude->source == to_string(AttitudeSource::Accelerometer) ||
                                  choice.attitude->source == to_string(AttitudeSource::GyroAccelerometer);
  if (sphere && from_accelerometer) {
    const std::optional<analysis::DipConsistency> dip = analysis::dip_consistency(field, accel_3d(samples));
    if (dip) input.dip_spread_deg = dip->logged_spread_deg;
    if (std::optional<analysis::AnalysisError> mismatch = accelerometer_axes_mismatch(dip)) {
      input.refusal = std::move(*mismatch);
      return;
    }
  }
  std::expected<Eigen::Matrix2Xd, analysis::TiltError> horizontal =
      analysis::horizontal_components(field, choice.attitude->pitch_deg, choice.attitude->roll_deg);
  if (!horizontal) {
    input.warnings.push_back("tilt compensation not applied: " + horizontal.error().message);
    return;
  }
  // Neither the 3-D field nor the unlevelled points are read again: free them
  // before the vertical hard iron's working copies (a long log's peak).
  field = Eigen::Matrix3Xd();
  input.points = Eigen::Matrix2Xd();
  input.points = std::move(*horizontal);
  if (!sphere) remove_vertical_hard_iron(*choice.attitude, input);
  input.horizontal_source = sphere ? "ellipsoid_tilt_compensated" : "tilt_compensated";
  input.chain = sphere ? "3d" : "2d";
  input.attitude_source = choice.attitude->source;
}

// RMS spread of the points about their mean, as a share of the mean's size
// (or of the spread itself when the mean is smaller).
double spread_share(Eigen::Ref<const Eigen::MatrixXd> points) {
  if (points.cols() == 0) return 0.0;
  const Eigen::VectorXd mean = points.rowwise().mean();
  const double spread = std::sqrt((points.colwise() - mean).squaredNorm() / static_cast<double>(points.cols()));
  const double size = std::max(mean.norm(), spread);
  return size > 0.0 ? spread / size : 0.0;
}

// A turn in one plane spreads the field out of that plane by noise and wobble
// only: well under this share of its spread within the plane (a circle's RMS
// spread along any in-plane direction is its radius / sqrt(2)).
constexpr double kPlanarTurnShare = 0.3;

// A full turn spreads the field equally along both in-plane directions; an
// arc of under about 180 deg spreads it along its chord more than twice as much
// as across it, and is a short arc, not a mounting problem.
constexpr double kTurnRoundness = 0.5;

// A turn axis further than 45 deg from the sensor's z leaves an ellipse in
// mx-my thinner than cos(45 deg) = 0.71 of the circle, and at 90 deg a line.
constexpr double kTurnAxisZComponent = 0.7071;

// The FORWARD,RIGHT,DOWN axes of a sensor whose axis `down` (0 x, 1 y) points
// down with the given sign: forward the first other axis, right = down x forward.
analysis::SensorAxes side_mounting(int down, double sign) {
  const int forward = down == 0 ? 1 : 0;
  const int right = 3 - down - forward;
  Eigen::Vector3d d = Eigen::Vector3d::Zero();
  Eigen::Vector3d f = Eigen::Vector3d::Zero();
  d(down) = sign;
  f(forward) = 1.0;
  const Eigen::Vector3d r = d.cross(f);
  return analysis::SensorAxes{{forward, right, down}, {1.0, r(right), sign}};
}

// The turn lies in a plane that is not the sensor's x-y plane: the sensor was
// mounted on its side. Names the turn axis and the axes parameter for either
// way up; nothing when the field does not turn in one such plane.
std::optional<analysis::AnalysisError> side_mounted(const Eigen::Matrix3Xd& field, const analysis::AnalysisError& error) {
  if (field.cols() < 3) return std::nullopt;
  const Eigen::Vector3d mean = field.rowwise().mean();
  const Eigen::Matrix3Xd centred = field.colwise() - mean;
  const Eigen::Matrix3d scatter = centred * centred.transpose() / static_cast<double>(field.cols());
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> solver(scatter);
  if (solver.info() != Eigen::Success) return std::nullopt;
  const Eigen::Vector3d spread = solver.eigenvalues().cwiseMax(0.0).cwiseSqrt();  // ascending
  if (!(spread(1) > 0.0) || spread(0) > kPlanarTurnShare * spread(1)) return std::nullopt;
  if (spread(1) < kTurnRoundness * spread(2)) return std::nullopt;
  const Eigen::Vector3d axis = solver.eigenvectors().col(0);
  if (std::abs(axis(2)) >= kTurnAxisZComponent) return std::nullopt;
  const int down = std::abs(axis(0)) > std::abs(axis(1)) ? 0 : 1;
  const std::string names[3] = {"x", "y", "z"};
  const std::string plane = "m" + names[down == 0 ? 1 : 0] + "-mz";
  return analysis::AnalysisError{
      analysis::AnalysisErrorKind::TurnAxisNotZ,
      "turn axis not z: the field turns about the sensor's " + names[down] + " axis (the circle lies in the " +
          plane + " plane, " + std::to_string(static_cast<int>(std::lround(100.0 * spread(0) / spread(1)))) +
          " % out of it), so the sensor was mounted on its side; give its axes as FORWARD,RIGHT,DOWN: axes=" +
          analysis::to_string(side_mounting(down, 1.0)) + " if its " + names[down] + " axis points down, axes=" +
          analysis::to_string(side_mounting(down, -1.0)) + " if it points up (" + error.message + ")"};
}

// A sensor that stays put scatters its points by noise alone, from one sample
// to the next as much as over the whole log; a turning one moves them along a
// path, so their RMS spread is many times the sample-to-sample noise (white
// noise gives a ratio of 1, a full turn of 3,600 samples over 100). Past five,
// the points moved: a refused fit is then too short an arc, not a static sensor.
constexpr double kPathToNoiseRatio = 5.0;

// RMS spread about the mean, and the noise sqrt(E[d^2] / 2) of successive
// differences d between distinct samples (a held magnetometer repeats its
// reading, and repeats say nothing about its noise).
struct PathSpread {
  double spread = 0.0;
  double noise = 0.0;
};

PathSpread path_spread(const Eigen::Matrix2Xd& points) {
  PathSpread out;
  const Eigen::Index n = points.cols();
  if (n < 2) return out;
  const Eigen::Vector2d mean = points.rowwise().mean();
  out.spread = std::sqrt((points.colwise() - mean).squaredNorm() / static_cast<double>(n));
  double sum = 0.0;
  Eigen::Index steps = 0;
  for (Eigen::Index i = 1; i < n; ++i) {
    const double d2 = (points.col(i) - points.col(i - 1)).squaredNorm();
    if (d2 == 0.0) continue;
    sum += d2;
    ++steps;
  }
  out.noise = steps > 0 ? std::sqrt(sum / (2.0 * static_cast<double>(steps))) : 0.0;
  return out;
}

// The span of the unwrapped reference heading, in degrees; nothing without one.
std::optional<double> reference_span_deg(std::span<const double> reference_deg) {
  if (reference_deg.size() < 2) return std::nullopt;
  double heading = reference_deg.front();
  double low = heading;
  double high = heading;
  for (std::size_t i = 1; i < reference_deg.size(); ++i) {
    heading += std::remainder(reference_deg[i] - reference_deg[i - 1], 360.0);
    low = std::min(low, heading);
    high = std::max(high, heading);
  }
  return high - low;
}

// A refused fit of points that moved along a path (kPathToNoiseRatio): the
// heading covered too little of a turn to trace an ellipse. Points that stay
// within their noise while the 3-D field changed (the static check passed)
// come from a sensor that tilted without turning. Quotes the reference's span
// when there is one; nothing for a blob without a levelled 3-D field.
std::optional<analysis::AnalysisError> short_arc(const PipelineInput& input, const analysis::AnalysisError& error) {
  const PathSpread path = path_spread(input.points);
  const bool moved = path.spread > kPathToNoiseRatio * path.noise;
  if (!moved && input.attitude_source.empty()) return std::nullopt;
  char figures[240];
  if (moved) {
    std::snprintf(figures, sizeof figures,
                  "the field moved along a path (RMS spread %.3g, %.0f times its sample-to-sample noise %.3g) without "
                  "tracing an ellipse",
                  path.spread, path.noise > 0.0 ? path.spread / path.noise : 0.0, path.noise);
  } else {
    std::snprintf(figures, sizeof figures,
                  "the sensor tilted but its levelled field stayed within its noise (RMS spread %.3g against a "
                  "sample-to-sample noise of %.3g)",
                  path.spread, path.noise);
  }
  std::string message = std::string("insufficient coverage: ") + figures;
  if (const std::optional<double> span = reference_span_deg(input.reference_deg)) {
    char covered[80];
    std::snprintf(covered, sizeof covered, "; the reference heading spans only %.0f deg", *span);
    message += covered;
  }
  return analysis::AnalysisError{analysis::AnalysisErrorKind::InsufficientCoverage,
                                 message + ": the heading covered too short an arc. Turn the sensor through a full "
                                           "circle (" + error.message + ")"};
}

// A levelled field whose dip against gravity varies by more than this (RMS)
// was levelled with a wrong tilt: the 3-D calibration leaves well under 1 deg
// (a calibrated field is steady to 0.5 % of its size), and an error of e in the
// tilt moves the horizontal field by |B| e, 2.6 e of the heading at a dip of
// 67 deg. A static sensor held still in the real test data keeps it within 0.5 deg.
constexpr double kLevelledDipSpreadDeg = 2.0;

// Accelerometer tilt taken in motion: many samples off 1 g, or a dip that
// wanders although |a| stays near 1 g, as when a hand swings the sensor round
// and the centripetal force tilts the estimate.
std::optional<analysis::AnalysisError> tilt_in_motion(const SampleTable& samples, const PipelineInput& input,
                                                      const analysis::AnalysisError& error) {
  const std::size_t n = samples.size();
  if (input.attitude_source != to_string(AttitudeSource::Accelerometer) || n == 0) return std::nullopt;
  const bool off_one_g = static_cast<double>(input.moving_samples) > kMovingShareLimit * static_cast<double>(n);
  // Without a sphere to calibrate the field, on the raw one: its hard iron moves
  // the dip only through |m|, little over the short arc a refused fit is suspected of.
  const std::optional<double> dip = input.dip_spread_deg ? input.dip_spread_deg
                                                         : analysis::dip_spread_deg(field_3d(samples), accel_3d(samples));
  const bool wandering_dip = dip && *dip > kLevelledDipSpreadDeg;
  if (!off_one_g && !wandering_dip) return std::nullopt;
  char figures[240];
  if (off_one_g) {
    std::snprintf(figures, sizeof figures, "%zu of %zu samples were taken in motion (|a| off 1 g)", input.moving_samples,
                  n);
  } else {
    std::snprintf(figures, sizeof figures,
                  "the angle between the accelerometer's gravity and the field, fixed by the dip, varies by "
                  "%.1f deg RMS (above %.1f deg) although |a| stays near 1 g",
                  *dip, kLevelledDipSpreadDeg);
  }
  return analysis::AnalysisError{
      analysis::AnalysisErrorKind::TiltCorruptedByAcceleration,
      std::string("tilt corrupted by acceleration: ") + figures +
          ", so the accelerometer tilt scatters the levelled field; log pitch/roll from an attitude filter (or gyro "
          "columns) or swing more slowly (" + error.message + ")"};
}

// The real cause of a refused fit, when the log shows one: a static sensor, a
// sensor mounted on its side, accelerometer tilt taken in motion, or too short an arc. Otherwise the fit's own reason stands.
analysis::AnalysisError diagnose(const SampleTable& samples, const PipelineInput& input,
                                 analysis::AnalysisError error) {
  const bool on_its_side = samples.has(Channel::mz) && !input.vehicle_samples;
  if (error.kind == analysis::AnalysisErrorKind::InsufficientCoverage && on_its_side) {
    return side_mounted(field_3d(samples), error).value_or(error);
  }
  if (error.kind != analysis::AnalysisErrorKind::DegenerateSpread &&
      error.kind != analysis::AnalysisErrorKind::NotAnEllipse) {
    return error;
  }
  const double share = samples.has(Channel::mz) ? spread_share(field_3d(samples)) : spread_share(input.points);
  if (share < kStaticSpreadShare) {
    return {analysis::AnalysisErrorKind::StaticSensor,
            "static sensor: the field changes by " + std::to_string(100.0 * share) +
                " % of its size over the log; turn the sensor through a full circle (" + error.message + ")"};
  }
  if (on_its_side) {
    if (std::optional<analysis::AnalysisError> side = side_mounted(field_3d(samples), error)) return *side;
  }
  if (std::optional<analysis::AnalysisError> tilt = tilt_in_motion(samples, input, error)) return *tilt;
  return short_arc(input, error).value_or(error);
}
}  // namespace

PipelineInput make_pipeline_input(const SampleTable& logged, const AnalysisParameters& parameters) {
  PipelineInput input;
  if (parameters.sensor_axes) {
    std::expected<SampleTable, analysis::AnalysisError> turned = in_vehicle_axes(logged, *parameters.sensor_axes);
    if (!turned) {
      input.refusal = std::move(turned.error());
      return input;
    }
    input.vehicle_samples = std::make_shared<const SampleTable>(std::move(*turned));
    input.horizontal_source = "vehicle_axes";
    if (!analysis::right_handed(*parameters.sensor_axes)) {
      input.warnings.push_back("axes " + analysis::to_string(*parameters.sensor_axes) +
                               " form a left-handed frame (a mirror image): headings turn the wrong way round; "
                               "physical sensor axes are right-handed, so check the signs");
    }
  }
  const SampleTable& samples = frame_of(logged, input);
  const std::vector<double>& mx = samples[Channel::mx];
  const std::vector<double>& my = samples[Channel::my];
  const std::size_t n = std::min(mx.size(), my.size());
  input.points.resize(2, static_cast<Eigen::Index>(n));
  for (std::size_t i = 0; i < n; ++i) {
    input.points(0, static_cast<Eigen::Index>(i)) = mx[i];
    input.points(1, static_cast<Eigen::Index>(i)) = my[i];
  }
  input.time_s = samples[Channel::t];
  if (parameters.reference_mode != analysis::ReferenceMode::UniformRotation) {
    input.reference_deg = samples[parameters.reference_column];
  }
  project_tilted_field(samples, parameters.attitude, input);
  return input;
}

analysis::EllipsoidTiltHeading ellipsoid_tilt_heading(const SampleTable& samples,
                                                     const analysis::AxisConvention& convention,
                                                     AttitudeSource source) {
  if (!samples.has(Channel::mz)) return {{}, "the log has no mz column"};
  const AttitudeChoice choice = choose_attitude(samples, source);
  if (!choice.attitude) return {{}, "the log has no usable attitude (pitch/roll, quaternion, gyro or accelerometer)"};
  Eigen::Matrix3Xd field = field_3d(samples);
  std::expected<analysis::EllipsoidFit, analysis::EllipsoidError> fit = analysis::fit_ellipsoid(field);
  if (!fit) return {{}, "ellipsoid fit refused: " + fit.error().message};
  analysis::calibrate_in_place(fit->calibration(), field);
  std::expected<Eigen::Matrix2Xd, analysis::TiltError> level =
      analysis::horizontal_components(field, choice.attitude->pitch_deg, choice.attitude->roll_deg);
  if (!level) return {{}, level.error().message};
  return {analysis::headings_deg(*level, convention), {}};
}

ResultContext result_context(const SampleTable& samples, const PipelineInput& input,
                             std::optional<std::int64_t> log_id, std::string unit,
                             const AnalysisParameters& parameters, const analysis::SwingAnalysis* result) {
  ResultContext context;
  const SampleTable& frame = frame_of(samples, input);
  context.log_id = log_id;
  context.unit = std::move(unit);
  context.parameters = parameters;
  context.horizontal_source = input.horizontal_source;
  context.attitude_source = input.attitude_source;
  context.chain = input.chain;
  context.vertical_hard_iron = input.vertical_hard_iron;
  context.input_warnings = input.warnings;
  if (!result) {
    context.model_comparison_unavailable = "the analysis refused the log";
    return context;
  }
  // A uniform-rotation reference is fitted to the compensated heading itself:
  // scoring the models against it would favour the ellipse by construction.
  if (result->reference.source != analysis::ReferenceSource::Column) {
    context.model_comparison_unavailable = "the log has no heading_ref column to score the models against";
    return context;
  }
  std::expected<analysis::ModelComparison, analysis::ComparisonError> models =
      analysis::compare_models(*result, ellipsoid_tilt_heading(frame, result->convention, parameters.attitude));
  if (models) {
    context.model_comparison = std::move(*models);
  } else {
    context.model_comparison_unavailable = models.error().message;
  }
  return context;
}

std::expected<analysis::SwingAnalysis, analysis::AnalysisError> run_pipeline(const PipelineInput& input,
                                                                             const AnalysisParameters& parameters) {
  if (input.refusal) return std::unexpected(*input.refusal);
  analysis::SwingOptions options;
  options.time_s = input.time_s;
  options.reference_deg = input.reference_deg;
  options.reference_mode = parameters.reference_mode;
  options.rate_mode = parameters.rate_mode;
  options.convention = parameters.convention;
  options.baseline_zero_deg = parameters.baseline_zero_deg;
  return analysis::analyze_swing(input.points, options);
}

std::expected<LoadedLog, PipelineError> load_log(storage::Store& store, std::int64_t log_id) {
  storage::Result<storage::LogRecord> log = store.get_log(log_id);
  if (!log) return std::unexpected(from_storage(log.error()));
  storage::Result<SampleTable> samples = store.load_samples(log_id);
  if (!samples) return std::unexpected(from_storage(samples.error()));
  LoadedLog loaded;
  loaded.samples = std::move(*samples);
  loaded.unit = log->metadata.unit;
  loaded.log_id = log_id;
  return loaded;
}

namespace {

std::expected<LoadedLog, PipelineError> loaded(std::expected<ingest::ParsedLog, ingest::ParseError>&& parsed) {
  if (!parsed) return std::unexpected(PipelineError{PipelineError::Kind::InvalidPayload, parsed.error().message});
  LoadedLog loaded;
  loaded.samples = std::move(parsed->samples);
  loaded.unit = std::move(parsed->unit);
  loaded.format = parsed->format;
  for (const ingest::ParseWarning& warning : parsed->warnings) loaded.parse_warnings.push_back(warning.message);
  return loaded;
}

}  // namespace

std::expected<LoadedLog, PipelineError> load_log(std::string_view bytes, const ingest::ParseOptions& options) {
  return loaded(ingest::parse_log(bytes, options));
}

std::expected<LoadedLog, PipelineError> load_log(ingest::ByteSource& source, const ingest::ParseOptions& options) {
  return loaded(ingest::parse_log(source, options));
}

LogAnalysis analyze_log(const LoadedLog& log, const AnalysisParameters& parameters, std::size_t series_points) {
  PipelineInput input = make_pipeline_input(log.samples, parameters);
  std::expected<analysis::SwingAnalysis, analysis::AnalysisError> result = run_pipeline(input, parameters);
  if (!result) result = std::unexpected(diagnose(frame_of(log.samples, input), input, std::move(result.error())));
  ResultContext context =
      result_context(log.samples, input, log.log_id, log.unit, parameters, result ? &*result : nullptr);
  std::string document = result ? analysis_result_text(*result, input.points, input.time_s, context, series_points)
                                : refused_result_text(result.error(), context);
  return LogAnalysis{std::move(input), std::move(result), std::move(context), std::move(document)};
}

std::expected<ComputedResult, PipelineError> compute_result(storage::Store& store, std::int64_t log_id,
                                                           const AnalysisParameters& parameters,
                                                           std::size_t series_points) {
  std::expected<LoadedLog, PipelineError> log = load_log(store, log_id);
  if (!log) return std::unexpected(log.error());
  LogAnalysis analysed = analyze_log(*log, parameters, series_points);
  ComputedResult computed;
  computed.analysis.analysis_version = std::string(analysis::kAnalysisVersion);
  computed.analysis.parameters_key = parameters_key(parameters);
  computed.analysis.result = std::move(analysed.document);
  if (!analysed.result) computed.refusal = analysed.result.error();
  return computed;
}

std::expected<RunOutcome, PipelineError> run_analysis(storage::Store& store, std::int64_t log_id,
                                                 const AnalysisParameters& parameters, std::size_t series_points) {
  std::expected<ComputedResult, PipelineError> computed = compute_result(store, log_id, parameters, series_points);
  if (!computed) return std::unexpected(computed.error());
  storage::Result<storage::LogRecord> log = store.get_log(log_id);
  if (!log) return std::unexpected(from_storage(log.error()));
  // Against the device's reference swing among its earlier logs (pipeline/device_history.hpp).
  std::optional<ChangeDetector> detector;
  if (!log->metadata.device_id.empty()) {
    std::expected<ChangeDetector, PipelineError> opened = ChangeDetector::open(store, log->metadata.device_id);
    if (!opened) return std::unexpected(opened.error());
    detector.emplace(std::move(*opened));
    if (std::expected<void, PipelineError> warned = detector->annotate(log_id, computed->analysis.result); !warned) {
      return std::unexpected(warned.error());
    }
  }
  const storage::NewAnalysis& analysis = computed->analysis;
  storage::Result<storage::AnalysisRecord> saved =
      store.save_analysis(log_id, analysis.analysis_version, analysis.parameters_key, analysis.result);
  if (!saved) return std::unexpected(from_storage(saved.error()));
  RunOutcome outcome{std::move(*saved), computed->refusal};
  if (!detector) return outcome;
  // The device's later swings follow this result; this one is judged again in
  // case an earlier swing of the device was saved while it was computed.
  if (std::expected<void, PipelineError> noted = detector->saved(log_id, outcome.record); !noted) {
    return std::unexpected(noted.error());
  }
  std::expected<std::vector<storage::AnalysisRecord>, PipelineError> refreshed = detector->refresh(log_id);
  if (!refreshed) return std::unexpected(refreshed.error());
  for (storage::AnalysisRecord& record : *refreshed) {
    if (record.id == outcome.record.id) outcome.record = std::move(record);
  }
  return outcome;
}

}  // namespace swinglab::pipeline
