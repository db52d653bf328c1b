#pragma once
/// Eye-in-hand calibration (the paper's section III-D): T_end_cam from views of one fixed target.
///
/// With the target fixed on the platform, T_base_target = T_base_end_i * T_end_cam *
/// T_cam_target_i is the same for every view i (eq. 16). For a pair (i, j) this gives eq. (17),
///   A X = X B,  A = T_base_end_j^-1 * T_base_end_i,  B = T_cam_target_j * T_cam_target_i^-1,
/// with X = T_end_cam. A is the flange motion, expressed in the end frame; B the camera motion.
/// Views only pair with views of the same target placement (same `target` id).
///
/// Preconditions of a stable solution (checked, valid = false otherwise): at least 3 poses of one
/// placement, pairs rotating at least min_pair_rotation_rad, and rotation axes that are not all
/// parallel (the translation along a lone common axis is unobservable). Tsai-Lenz cannot return a
/// T_end_cam that rotates by 180 degrees (its tan(theta/2) parameters diverge there).

#include <Eigen/Geometry>
#include <string>
#include <vector>

namespace lscan::calib {

enum class HandEyeMethod {
  kTsaiLenz,          ///< lscan's own Tsai & Lenz (1989) on the selected pairs (default)
  kOpenCvTsai,        ///< cv::calibrateHandEye, CALIB_HAND_EYE_TSAI (all pairs i < j)
  kOpenCvPark,        ///< CALIB_HAND_EYE_PARK
  kOpenCvHoraud,      ///< CALIB_HAND_EYE_HORAUD
  kOpenCvAndreff,     ///< CALIB_HAND_EYE_ANDREFF
  kOpenCvDaniilidis,  ///< CALIB_HAND_EYE_DANIILIDIS
};

/// One view: the robot pose (flange in base) and the board pose seen by the camera.
struct HandEyeView {
  Eigen::Isometry3d T_base_end = Eigen::Isometry3d::Identity();    ///< mm
  Eigen::Isometry3d T_cam_target = Eigen::Isometry3d::Identity();  ///< mm
  int target = 0;  ///< target placement id; pairs are formed within one placement only
};

struct HandEyeOptions {
  HandEyeMethod method = HandEyeMethod::kTsaiLenz;
  /// Keep at most this many pairs, those with the largest flange rotation (the paper's Fig. 4: the
  /// 10 best of the 15 pairs of 6 poses); 0 keeps every pair. kTsaiLenz only: OpenCV's methods
  /// always use every pair i < j of the views they are given.
  int max_pairs = 10;
  /// Pairs whose flange rotation is smaller than this are dropped (kTsaiLenz only).
  double min_pair_rotation_rad = 0.0872665;  ///< 5 degrees
  /// Below this effective angle between the pairs' rotation axes the set counts as degenerate.
  double min_axis_spread_rad = 0.0872665;  ///< 5 degrees
};

/// One pair (i, j) of view indices and how well the solution fits it.
struct HandEyePair {
  int i = 0;
  int j = 0;
  double rotation_rad = 0.0;             ///< flange rotation angle of A
  double residual_rotation_rad = 0.0;    ///< angle of (A X)^-1 (X B)
  double residual_translation_mm = 0.0;  ///< |t(A X) - t(X B)|
};

struct HandEyeResult {
  Eigen::Isometry3d T_end_cam = Eigen::Isometry3d::Identity();  ///< identity when !valid
  bool valid = false;
  std::string reason;  ///< why not valid, naming the pose that would fix it; empty when valid
  std::vector<HandEyePair> pairs_used;
  /// Conditioning of the stacked rotation system of eq. (12) (Tsai & Lenz), [skew(Pg + Pc)]:
  /// smallest singular value and sigma_max / sigma_min (infinite when singular).
  double rotation_system_min_singular = 0.0;
  double rotation_system_condition = 0.0;
  /// Effective angle between the flange rotation axes: 2 atan(sqrt(l2 / l1)) of the eigenvalues
  /// l1 >= l2 of sum(a a^T) over the unit axes a (exactly the angle between them for two axes).
  double axis_spread_rad = 0.0;
  /// Unit end-frame axis that is least represented (a new pose rotating about it helps most).
  Eigen::Vector3d weakest_axis_end = Eigen::Vector3d::Zero();
  double rms_rotation_rad = 0.0;    ///< over pairs_used
  double rms_translation_mm = 0.0;  ///< over pairs_used
  double max_rotation_rad = 0.0;
  double max_translation_mm = 0.0;
};

/// Mean of rigid transforms (at least one): translations averaged, rotations by the normalised
/// quaternion sum (the chordal L2 mean; exact for identical rotations, accurate for small spreads).
Eigen::Isometry3d meanPose(const std::vector<Eigen::Isometry3d>& poses);

/// Solves A X = X B for X = T_end_cam with the selected method. Never throws on degenerate
/// input: the result says what is missing.
HandEyeResult calibrateHandEye(const std::vector<HandEyeView>& views,
                               const HandEyeOptions& options = {});

/// The pairs lscan's Tsai-Lenz uses: every pair of one placement with at least
/// min_pair_rotation_rad of flange rotation, the max_pairs largest, sorted by (i, j).
std::vector<HandEyePair> selectHandEyePairs(const std::vector<HandEyeView>& views,
                                            const HandEyeOptions& options = {});

/// Per-pair residuals of a given X (fills the residual fields of `pairs`).
void evaluateHandEyePairs(const std::vector<HandEyeView>& views, const Eigen::Isometry3d& T_end_cam,
                          std::vector<HandEyePair>& pairs);

}  // namespace lscan::calib
