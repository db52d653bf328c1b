#include "registration/relative_pose.hpp"

#include <algorithm>
#include <cmath>

namespace lscan::registration {

namespace {

/// (rx, ry, rz) with R = Rz(rz) Ry(ry) Rx(rx). Error rotations are small, far from the gimbal
/// lock at |ry| = pi/2 (there atan2(0, 0) = 0 puts everything into rz).
Eigen::Vector3d zyxAngles(const Eigen::Matrix3d& R) {
  // Row 2 of Rz Ry Rx is (-sin ry, cos ry sin rx, cos ry cos rx); column 0 is
  // cos ry (cos rz, sin rz, .).
  const double cos_ry = std::hypot(R(2, 1), R(2, 2));
  return Eigen::Vector3d(std::atan2(R(2, 1), R(2, 2)), std::atan2(-R(2, 0), cos_ry),
                         std::atan2(R(1, 0), R(0, 0)));
}

}  // namespace

Eigen::Isometry3d relativePose(const Eigen::Isometry3d& T_base_object_a,
                               const Eigen::Isometry3d& T_base_object_b) {
  return T_base_object_a.inverse() * T_base_object_b;
}

RelativePoseError relativePoseError(const Eigen::Isometry3d& T_a_b_measured,
                                    const Eigen::Isometry3d& T_a_b_true) {
  RelativePoseError e;
  e.translation_mm = T_a_b_measured.translation() - T_a_b_true.translation();
  e.translation_norm_mm = e.translation_mm.norm();
  const Eigen::Matrix3d R_err = T_a_b_true.linear().transpose() * T_a_b_measured.linear();
  e.rotation_zyx_rad = zyxAngles(R_err);
  // Angle from the trace, accurate for small angles via atan2 of |log| parts.
  const Eigen::Vector3d axis_sin(R_err(2, 1) - R_err(1, 2), R_err(0, 2) - R_err(2, 0),
                                 R_err(1, 0) - R_err(0, 1));
  e.rotation_angle_rad = std::atan2(0.5 * axis_sin.norm(), 0.5 * (R_err.trace() - 1.0));
  return e;
}

RelativePoseErrorSummary summarizeRelativePoseErrors(std::span<const RelativePoseError> errors) {
  RelativePoseErrorSummary s;
  if (errors.empty()) return s;
  for (const RelativePoseError& e : errors) {
    s.mean_abs_translation_mm += e.translation_mm.cwiseAbs();
    s.mean_translation_norm_mm += e.translation_norm_mm;
    s.mean_abs_rotation_zyx_rad += e.rotation_zyx_rad.cwiseAbs();
    s.mean_rotation_angle_rad += e.rotation_angle_rad;
    s.max_translation_norm_mm = std::max(s.max_translation_norm_mm, e.translation_norm_mm);
    s.max_rotation_angle_rad = std::max(s.max_rotation_angle_rad, e.rotation_angle_rad);
  }
  s.trials = static_cast<int>(errors.size());
  const double n = static_cast<double>(errors.size());
  s.mean_abs_translation_mm /= n;
  s.mean_translation_norm_mm /= n;
  s.mean_abs_rotation_zyx_rad /= n;
  s.mean_rotation_angle_rad /= n;
  return s;
}

}  // namespace lscan::registration
