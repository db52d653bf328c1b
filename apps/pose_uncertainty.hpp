#pragma once
/// The covariance of a measured pose (registration/pose_covariance.hpp) from what the commands
/// have at hand: the measurement (its pose and support-plane crop), the scanned cloud with its
/// per-point frame and image line, each frame's flange pose, the sensor model with its stated
/// sigmas, and the robot's pose noise. Shared by `lscan pose`, `lscan run` and the experiments.

#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <span>
#include <string>
#include <vector>

#include "apps/pose_measurement.hpp"
#include "calib/sensor_model.hpp"
#include "registration/pose_covariance.hpp"

namespace lscan::apps {

struct PoseUncertaintyInput {
  std::span<const Eigen::Vector3d> points_base_mm;  ///< the whole cloud (before the crop)
  std::span<const std::uint32_t> frame;             ///< per point (empty: no correlation)
  std::span<const std::uint16_t> line;
  /// Flange pose per frame index (empty: no calibration part; the robot part turns about
  /// `viewpoint_base_mm`).
  std::span<const Eigen::Isometry3d> T_base_end_by_frame;
  std::span<const std::int64_t> frame_t_ns;  ///< per frame index (the robot drift's times)
  Eigen::Vector3d viewpoint_base_mm = Eigen::Vector3d::Zero();
  const calib::SensorModel* sensor = nullptr;  ///< with `sigmas`: the calibration part
  std::map<std::string, double> sigmas;        ///< calib::CalibrationInfo::sigmas
  registration::RobotPoseNoise robot;
};

/// The covariance of `measurement.T_base_object` (registered) measured with `options`.
registration::PoseCovariance measurementCovariance(const PoseMeasurer& measurer,
                                                   const PoseMeasurementOptions& options,
                                                   const PoseMeasurement& measurement,
                                                   const PoseUncertaintyInput& input);

/// [tx ty tz (mm), rx ry rz (deg)] 1-sigma of a covariance: what the outputs print.
Eigen::Matrix<double, 6, 1> edgeSigmas(const registration::PoseCovariance& covariance);

/// The covariance's fields as JSON members (no braces): "covariance": [36 numbers, row-major,
/// mm and rad], "sigma": {"tx_mm", ..., "rz_deg"}, "covariance_parts": per-part sigmas,
/// "effective_points", "residual_sigma_mm", "correlation_lines", "correlation_frames",
/// "covariance_warnings": [...].
std::string covarianceJsonMembers(const registration::PoseCovariance& covariance);

}  // namespace lscan::apps
