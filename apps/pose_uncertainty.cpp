#include "apps/pose_uncertainty.hpp"

#include <cmath>
#include <numbers>
#include <sstream>

#include "apps/cli_common.hpp"

namespace lscan::apps {

namespace {

std::string number(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream s;
  s.precision(10);
  s << v;
  return s.str();
}

std::string sigmaObject(const Eigen::Matrix<double, 6, 1>& s) {
  static const char* kNames[6] = {"tx_mm", "ty_mm", "tz_mm", "rx_deg", "ry_deg", "rz_deg"};
  std::string j = "{";
  for (int a = 0; a < 6; ++a) j += std::string(a ? ", " : "") + "\"" + kNames[a] + "\": " + number(s(a));
  return j + "}";
}

Eigen::Matrix<double, 6, 1> edge(const registration::Matrix6d& C) {
  Eigen::Matrix<double, 6, 1> s = C.diagonal().cwiseMax(0.0).cwiseSqrt();
  s.tail<3>() *= 180.0 / std::numbers::pi;
  return s;
}

}  // namespace

registration::PoseCovariance measurementCovariance(const PoseMeasurer& measurer,
                                                   const PoseMeasurementOptions& options,
                                                   const PoseMeasurement& measurement,
                                                   const PoseUncertaintyInput& input) {
  registration::ScanObservations scan;
  scan.points_base_mm = input.points_base_mm;
  scan.frame = input.frame;
  scan.line = input.line;
  scan.T_base_end = input.T_base_end_by_frame;
  scan.frame_t_ns = input.frame_t_ns;
  scan.viewpoint_base_mm = input.viewpoint_base_mm;
  if (measurement.support.found) {
    // The crop's plane with the normal towards the sensor: kept above offset + keep_above_mm.
    scan.keep_above_plane = Eigen::Vector4d(
        measurement.support.normal_base.x(), measurement.support.normal_base.y(),
        measurement.support.normal_base.z(),
        measurement.support.offset_mm + options.support.keep_above_mm);
  }
  registration::CalibrationUncertainty calibration;
  if (input.sensor) {
    calibration = registration::calibrationSigmasFromNames(input.sigmas);
    calibration.T_end_cam = input.sensor->T_end_cam;
    calibration.plane_normal_cam = input.sensor->laser_plane.normal_cam;
    calibration.plane_distance_mm = input.sensor->laser_plane.distance_mm;
  }
  return registration::poseCovariance(measurer.model(), measurement.T_base_object, scan,
                                      options.global.icp, calibration, input.robot);
}

Eigen::Matrix<double, 6, 1> edgeSigmas(const registration::PoseCovariance& c) {
  return edge(c.covariance);
}

std::string covarianceJsonMembers(const registration::PoseCovariance& c) {
  std::ostringstream j;
  j << "\"covariance\": [";
  for (int i = 0; i < 36; ++i) j << (i ? ", " : "") << number(c.covariance(i / 6, i % 6));
  j << "], \"sigma\": " << sigmaObject(edge(c.covariance))
    << ", \"covariance_parts\": {\"registration\": " << sigmaObject(edge(c.registration))
    << ", \"calibration\": " << sigmaObject(edge(c.calibration))
    << ", \"robot\": " << sigmaObject(edge(c.robot))
    << ", \"calibration_included\": " << (c.calibration_included ? "true" : "false") << "}"
    << ", \"effective_points\": " << number(c.effective_points)
    << ", \"residual_sigma_mm\": " << number(c.residual_sigma_mm)
    << ", \"correlation_lines\": " << number(c.tau_line)
    << ", \"correlation_frames\": " << number(c.tau_frame) << ", \"covariance_warnings\": [";
  for (std::size_t i = 0; i < c.warnings.size(); ++i)
    j << (i ? ", " : "") << "\"" << jsonEscape(c.warnings[i]) << "\"";
  j << "]";
  return j.str();
}

}  // namespace lscan::apps
