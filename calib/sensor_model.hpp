#pragma once
/// The scanner as one value: camera, laser plane (camera frame) and hand-eye transform.
/// A stripe pixel (u, v) maps to the robot base frame by eq. (2):
///   p_base = T_base_end(t) * T_end_cam * triangulatePixel(camera, laser_plane, (u, v))
/// for a sensor on the arm (Mount::kEyeInHand). A sensor fixed in the cell (Mount::kEyeToHand)
/// has T_base_cam instead, and the robot carries the part: a stripe pixel maps into the flange
/// frame the part is fixed to, p_end = T_base_end(t)^-1 * T_base_cam * p_cam (docs/conventions.md).

#include <map>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "calib/camera_model.hpp"
#include "calib/laser_plane.hpp"

namespace lscan::calib {

/// Where the sensor (camera and laser) is mounted.
enum class Mount {
  kEyeInHand,  ///< on the robot's flange: the hand-eye transform is T_end_cam
  kEyeToHand,  ///< fixed in the cell, the robot presents the board or part: T_base_cam
};

/// "eye_in_hand" / "eye_to_hand" (the files' spelling).
const char* mountName(Mount mount);

struct SensorModel {
  CameraModel camera;
  LaserPlane laser_plane;
  Mount mount = Mount::kEyeInHand;
  Eigen::Isometry3d T_end_cam = Eigen::Isometry3d::Identity();  ///< the paper's ^E_C M, mm
  /// kEyeToHand only: the fixed camera in the robot base frame, mm (T_end_cam is then unused).
  Eigen::Isometry3d T_base_cam = Eigen::Isometry3d::Identity();
  /// A calibration from data that allowed only some stages (e.g. board images only) has no laser
  /// plane or no hand-eye: then the value above is meaningless and is not written to files.
  /// has_hand_eye covers T_end_cam (kEyeInHand) or T_base_cam (kEyeToHand).
  bool has_laser_plane = true;
  bool has_hand_eye = true;
};

/// Which parts a reader needs; a file without a required part is an error naming the key.
inline const char* mountName(Mount mount) {
  return mount == Mount::kEyeToHand ? "eye_to_hand" : "eye_in_hand";
}

struct SensorModelRequirement {
  bool laser_plane = true;
  bool hand_eye = true;
  /// A reader that needs the hand-eye and handles a fixed sensor sets this; otherwise a model with
  /// mount eye_to_hand is an error naming the `mount` key (its T_end_cam does not exist).
  bool eye_to_hand = false;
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
