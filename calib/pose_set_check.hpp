#pragma once
/// Is a calibration's pose set good enough? (issue 4, item 5) Pure math on the robot poses and
/// board extrinsics of the hand-eye step, plus the depths of the laser-plane points.
///
/// Hand-eye information. For a pair with flange motion A = T_base_end_j^-1 * T_base_end_i (end
/// frame, rotation R_A by theta about unit axis a), a small rotation error d of X = T_end_cam
/// (left perturbation, end frame) changes the rotation residual of A X = X B by (R_A - I) d, and an
/// error of X's translation changes the translation residual (Tsai & Lenz eq. 15) by
/// (R_A - I) dt. Both steps are therefore governed by
///     H = sum_pairs (R_A - I)^T (R_A - I) = sum_pairs 2 (1 - cos theta) (I - a a^T),
/// whose smallest eigenvalue sets the worst 1-sigma (sigma_X ~ sigma_pair / sqrt(lambda_min)), its
/// eigenvector being the least-determined direction. lambda_max / lambda_min is the condition
/// number; all rotations about one axis a make it infinite (a rotation about a says nothing about
/// X along a), tiny rotations make every eigenvalue small (~ theta^2). Since
/// H = (sum c) I - sum c a a^T, the eigenvector of lambda_max is the axis the poses rotate about
/// least: the least-excited rotation axis, perpendicular to the least-determined direction.
///
/// Suggested pose. When the set is weak, a new robot pose is proposed: the flange of an existing
/// posed view r is rotated by an angle alpha about an end-frame axis w (the least-excited rotation
/// axis, and the middle eigenvector of H as a second candidate), about a
/// pivot at the board centre, T_new = T_base_end_r * Tr(p) * Rot(w, alpha) * Tr(-p) with p the
/// board centre in the end frame of view r (p = T_end_cam * T_cam_target_r * c). The board centre
/// then stays at the same camera coordinates (same pixel, same distance) and the pair (new, r)
/// rotates exactly about w. Every view r, both signs and the angles of
/// PoseSetCheckOptions::suggestion_angles_rad are tried; candidates that tilt the board more than
/// max_view_tilt_rad away from the optical axis are discarded; the one with the largest resulting
/// lambda_min (pairs selected as the solver would) wins. Needs T_end_cam (the calibrated or an
/// approximate one). Robot reachability is not checked (no kinematics here).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>
#include <string>
#include <vector>

#include "calib/hand_eye.hpp"

namespace lscan::calib {

struct PoseSetCheckOptions {
  /// Pair selection and thresholds as the hand-eye solver uses them.
  HandEyeOptions hand_eye;
  /// The largest pair rotation below this: "tiny rotations".
  double min_largest_rotation_rad = 0.2617994;  ///< 15 degrees
  /// lambda_max / lambda_min of H above this: the poses excite one axis too little.
  double max_information_condition = 25.0;
  /// Effective spread of the pair rotation axes (as HandEyeResult::axis_spread_rad) below this.
  double min_axis_spread_rad = 0.2617994;  ///< 15 degrees
  /// Depth range (camera z) of the laser-plane points below this: the plane's tilt is weak.
  double min_depth_span_mm = 20.0;
  /// Candidate rotations of the suggested pose.
  std::vector<double> suggestion_angles_rad = {0.2617994, 0.4363323, 0.6108652};  ///< 15 25 35 deg
  /// Largest angle between the optical axis and the board normal allowed for the suggested pose.
  double max_view_tilt_rad = 0.7853982;  ///< 45 degrees
};

struct PoseSetInput {
  /// The posed views of the hand-eye step (pairs are formed within one `target` only).
  std::vector<HandEyeView> views;
  /// Needed for a suggested pose; without it only the axis is suggested.
  std::optional<Eigen::Isometry3d> T_end_cam;
  /// Pivot of the suggested rotation: the board centre in the target frame (mm).
  Eigen::Vector3d board_centre_target_mm = Eigen::Vector3d::Zero();
  /// Camera-frame depths (z, mm) of the laser-plane points; empty when there are none.
  std::vector<double> stripe_depths_mm;
};

/// One pair of posed views of the same placement (indices into PoseSetInput::views).
struct PosePair {
  int i = 0;
  int j = 0;
  double rotation_rad = 0.0;                        ///< flange rotation angle of A
  Eigen::Vector3d axis_end = Eigen::Vector3d::Zero();  ///< unit rotation axis of A (end frame)
  bool used = false;  ///< selected by the solver's pair selection (selectHandEyePairs)
};

/// Diagnostics of a pose set, computed over the used pairs.
struct HandEyeConditioning {
  int pairs_used = 0;
  Eigen::Vector3d information_eigenvalues = Eigen::Vector3d::Zero();  ///< of H, ascending
  double information_condition = 0.0;  ///< lambda_max / lambda_min; infinite when singular
  /// Eigenvector of lambda_min: the direction (of X's rotation and translation errors) that the
  /// pairs determine worst. Zero when no pair is used.
  Eigen::Vector3d weakest_direction_end = Eigen::Vector3d::Zero();
  /// Eigenvector of lambda_max: the rotation axis the poses excite least; a pose rotating about it
  /// helps most. Zero when no pair is used.
  Eigen::Vector3d least_excited_axis_end = Eigen::Vector3d::Zero();
  double tsai_rotation_condition = 0.0;  ///< of Tsai-Lenz eq. (12), from calibrateHandEye
  double axis_spread_rad = 0.0;          ///< from calibrateHandEye
};

struct SuggestedPose {
  Eigen::Isometry3d T_base_end = Eigen::Isometry3d::Identity();  ///< the new robot pose (mm)
  int reference_view = 0;  ///< index into PoseSetInput::views of the pose it is derived from
  Eigen::Vector3d rotation_axis_end = Eigen::Vector3d::Zero();  ///< unit, end frame of the reference
  double rotation_rad = 0.0;  ///< signed angle about rotation_axis_end
  double view_tilt_rad = 0.0;  ///< angle between the optical axis and the board normal there
  /// Predicted board pose in the camera there: (T_base_end * T_end_cam)^-1 * T_base_target.
  Eigen::Isometry3d T_cam_target = Eigen::Isometry3d::Identity();
  HandEyeConditioning after;  ///< the pose set with this pose added
};

struct PoseSetCheck {
  int posed_views = 0;
  int placements = 0;             ///< placements seen from >= 2 poses
  std::vector<PosePair> pairs;    ///< every pair within a placement, by (i, j)
  double min_rotation_rad = 0.0;  ///< over all pairs
  double median_rotation_rad = 0.0;
  double max_rotation_rad = 0.0;
  HandEyeConditioning conditioning;
  /// Laser-plane coverage over depth.
  int depth_points = 0;
  double depth_min_mm = 0.0, depth_max_mm = 0.0, depth_span_mm = 0.0;
  bool hand_eye_weak = false;  ///< any hand-eye warning
  bool depth_weak = false;
  std::vector<std::string> warnings;  ///< human-readable, one per finding (degrees in texts)
  std::optional<SuggestedPose> suggestion;  ///< when hand_eye_weak and T_end_cam is known
};

/// Conditioning of a pose set (pairs selected as calibrateHandEye's kTsaiLenz does).
HandEyeConditioning handEyeConditioning(const std::vector<HandEyeView>& views,
                                        const HandEyeOptions& options = {});

/// The whole check, with warnings and, when weak, a suggested extra pose.
PoseSetCheck checkPoseSet(const PoseSetInput& input, const PoseSetCheckOptions& options = {});

}  // namespace lscan::calib
