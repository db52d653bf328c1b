#pragma once
/// The paper's pose measurement experiment (IV-D, Tables III-IV): the object is measured, turned
/// on the rotary platform about its own centre (10 deg), measured again, and the transform between
/// the two measured poses is compared with the true one.
///
/// Relative pose ("the transformation between two measured poses"), in the first object frame:
///   T_a_b = T_base_object_a^-1 * T_base_object_b
/// i.e. where the object frame of measurement b lies in the object frame of measurement a. A turn
/// of the platform by theta about the object's vertical axis through its origin gives T_a_b =
/// Rz(theta) exactly, whatever the object's place in the base frame.
///
/// Errors of a measured T_a_b against the true one (Tables III-IV):
///   translation_mm = t(T_a_b measured) - t(T_a_b true)          (Trans-X/Y/Z, frame a, mm)
///   Trans-E        = |translation_mm|
///   rotation_zyx   = Euler Z-Y-X (rx, ry, rz) of R_true^T * R_measured   (Rot-X/Y/Z, rad)
/// with Z-Y-X meaning R = Rz(rz) * Ry(ry) * Rx(rx). When the true rotation is about z only
/// (a platform turn) these are exactly the differences of the Z-Y-X angles of the measured and true
/// rotations. Tables III-IV report means of the absolute values over trials.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <span>

namespace lscan::registration {

/// T_a_b = T_base_object_a^-1 * T_base_object_b (see above).
Eigen::Isometry3d relativePose(const Eigen::Isometry3d& T_base_object_a,
                               const Eigen::Isometry3d& T_base_object_b);

/// Signed errors of one measured relative pose against the true one.
struct RelativePoseError {
  Eigen::Vector3d translation_mm = Eigen::Vector3d::Zero();  ///< Trans-X/Y/Z (signed, mm)
  double translation_norm_mm = 0.0;                           ///< Trans-E (mm)
  Eigen::Vector3d rotation_zyx_rad = Eigen::Vector3d::Zero();  ///< Rot-X/Y/Z (signed, rad)
  double rotation_angle_rad = 0.0;  ///< angle of R_true^T R_measured (rad)
};

/// Errors of `T_a_b_measured` against `T_a_b_true` (formulas above).
RelativePoseError relativePoseError(const Eigen::Isometry3d& T_a_b_measured,
                                    const Eigen::Isometry3d& T_a_b_true);

/// Means of the absolute errors over trials, as Tables III-IV report them.
struct RelativePoseErrorSummary {
  int trials = 0;
  Eigen::Vector3d mean_abs_translation_mm = Eigen::Vector3d::Zero();  ///< Trans-X/Y/Z
  double mean_translation_norm_mm = 0.0;                                ///< Trans-E
  Eigen::Vector3d mean_abs_rotation_zyx_rad = Eigen::Vector3d::Zero();  ///< Rot-X/Y/Z
  double mean_rotation_angle_rad = 0.0;
  double max_translation_norm_mm = 0.0;
  double max_rotation_angle_rad = 0.0;
};

/// Summary of `errors`; all zero (trials 0) for an empty span.
RelativePoseErrorSummary summarizeRelativePoseErrors(std::span<const RelativePoseError> errors);

}  // namespace lscan::registration
