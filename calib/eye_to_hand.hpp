#pragma once
/// Eye-to-hand calibration: the camera fixed in the cell, the board on the robot's flange.
///
/// With the board fixed to the flange, T_end_board = T_base_end_i^-1 * T_base_cam *
/// T_cam_board_i is the same for every view i. With the robot poses inverted (T_end_base_i =
/// T_base_end_i^-1) this is eye-in-hand's eq. (16) with X = T_base_cam, so a pair (i, j) gives
///   A X = X B,  A = T_end_base_j^-1 * T_end_base_i = T_base_end_j * T_base_end_i^-1,
///               B = T_cam_board_j * T_cam_board_i^-1,
/// solved by calibrateHandEye (calib/hand_eye.hpp) on the inverted poses (OpenCV's documented
/// eye-to-hand use of calibrateHandEye). A fixed camera looking down is nearly a half turn from
/// the base frame, where Tsai-Lenz is ill-conditioned: the solve runs twice, the second time for
/// X Q with Q the inverse rotation of the first X (near the identity), and returns X.
/// T_end_board follows as the mean over the views.
///
/// Checks (valid = false otherwise, with a reason): at least 3 distinct robot rotations (at least
/// min_pair_rotation_rad apart), everything calibrateHandEye checks, and consistency. A pair's
/// rotation angles agree (angle(A) = angle(B)) whatever the mount, so their mismatch measures the
/// rotation noise of the data; the AX = XB rotation residuals of a consistent solution are of that
/// size (sqrt(3) times: three axes against one). Poses of a sensor on the arm give residuals far
/// larger: beyond max_residual_to_noise times the noise the solution counts as inconsistent, and
/// the reason gives both residuals and, for comparison, those of the eye-in-hand reading.

#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "calib/hand_eye.hpp"

namespace lscan::calib {

/// One view: the robot pose (flange in base) and the board pose seen by the fixed camera.
struct EyeToHandView {
  Eigen::Isometry3d T_base_end = Eigen::Isometry3d::Identity();   ///< mm
  Eigen::Isometry3d T_cam_board = Eigen::Isometry3d::Identity();  ///< mm
  int target = 0;  ///< board mounting id; pairs are formed within one mounting only
};

struct EyeToHandOptions {
  HandEyeOptions hand_eye;  ///< method and pair selection of the AX = XB solve
  /// The AX = XB rotation residuals may be at most this many times sqrt(3) x the rotation noise
  /// (RMS of the pairs' angle mismatch) before the poses count as inconsistent (a 5-sigma test
  /// on the RMS).
  double max_residual_to_noise = 5.0;
  /// Rotation noise below this counts as this (rounding of noise-free data), rad.
  double min_rotation_noise_rad = 1e-9;
};

struct EyeToHandResult {
  Eigen::Isometry3d T_base_cam = Eigen::Isometry3d::Identity();   ///< identity when !valid
  Eigen::Isometry3d T_end_board = Eigen::Isometry3d::Identity();  ///< of the first mounting
  /// T_end_board per board mounting (target id), mean over its views.
  std::vector<std::pair<int, Eigen::Isometry3d>> T_end_board_by_target;
  bool valid = false;
  std::string reason;  ///< why not valid; empty when valid
  /// The AX = XB solve on the inverted poses: pairs, residuals, conditioning (its T_end_cam field
  /// is T_base_cam; its axes are base-frame axes).
  HandEyeResult solve;
  int distinct_rotations = 0;     ///< robot rotations at least min_pair_rotation_rad apart
  double rotation_noise_rad = 0;  ///< RMS of |angle(A) - angle(B)| over the solve's pairs
  /// The same views read as a sensor on the arm (T_end_cam from the poses as given): its residual
  /// RMS, for the inconsistency message; eye_in_hand_valid false when that solve failed.
  bool eye_in_hand_valid = false;
  double eye_in_hand_rms_rotation_rad = 0;
  double eye_in_hand_rms_translation_mm = 0;
  /// Spread of the per-view T_end_board about their mean: RMS translation (mm), rotation (rad).
  double board_rms_translation_mm = 0;
  double board_rms_rotation_rad = 0;
};

/// Solves T_base_cam and T_end_board. Never throws on degenerate input: the result says why.
EyeToHandResult calibrateEyeToHand(const std::vector<EyeToHandView>& views,
                                   const EyeToHandOptions& options = {});

/// Robot rotations at least min_angle_rad from every rotation counted before (in view order).
int countDistinctRotations(const std::vector<Eigen::Isometry3d>& T_base_end, double min_angle_rad);

}  // namespace lscan::calib
