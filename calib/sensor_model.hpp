#pragma once
/// The scanner as one value: camera, laser plane (camera frame) and hand-eye transform.
/// A stripe pixel (u, v) maps to the robot base frame by eq. (2):
///   p_base = T_base_end(t) * T_end_cam * triangulatePixel(camera, laser_plane, (u, v)).

#include <map>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "calib/camera_model.hpp"
#include "calib/laser_plane.hpp"

namespace lscan::calib {

struct SensorModel {
  CameraModel camera;
  LaserPlane laser_plane;
  Eigen::Isometry3d T_end_cam = Eigen::Isometry3d::Identity();  ///< the paper's ^E_C M, mm
  /// A calibration from data that allowed only some stages (e.g. board images only) has no laser
  /// plane or no hand-eye: then the value above is meaningless and is not written to files.
  bool has_laser_plane = true;
  bool has_hand_eye = true;
};

/// Which parts a reader needs; a file without a required part is an error naming the key.
struct SensorModelRequirement {
  bool laser_plane = true;
  bool hand_eye = true;
};

/// What a calibration says about itself; written beside the model, all optional.
struct CalibrationInfo {
  std::string date_utc;        ///< ISO 8601, e.g. "2026-12-13T08:00:00Z"
  std::string lscan_version;   ///< filled in by the writer when empty
  std::string source;          ///< e.g. the dataset directory it came from
  /// Named residuals, e.g. "reprojection_rms_px", "plane_rms_mm", "hand_eye_rms_mm".
  std::map<std::string, double> residuals;
  /// Named 1-sigma uncertainties in the parameter's own unit, e.g. "fx_px", "plane_distance_mm",
  /// "T_end_cam_tx_mm", "T_end_cam_rx_rad".
  std::map<std::string, double> sigmas;
  std::vector<std::string> warnings;
};

}  // namespace lscan::calib
