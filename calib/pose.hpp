#pragma once
/// Rotation and rigid-transform helpers shared by every module: plain functions on Eigen types.
/// Convention (docs/conventions.md): `T_a_b` maps coordinates in frame b into frame a,
/// p_a = T_a_b * p_b, so indices chain: T_base_cam = T_base_end * T_end_cam. Millimetres, radians.

#include <Eigen/Geometry>

namespace lscan {

/// Rotation from a rotation vector (axis * angle, rad): the exponential map of SO(3).
Eigen::Matrix3d rotationFromVector(const Eigen::Vector3d& rotvec_rad);

/// Rotation vector of R with angle in [0, pi]: the logarithm of SO(3), accurate near 0 and pi.
/// Precondition: R is a rotation matrix.
Eigen::Vector3d rotationVector(const Eigen::Matrix3d& R);

/// Angle of the rotation R in [0, pi] (rad).
double rotationAngle(const Eigen::Matrix3d& R);

/// R = Rz(rz) * Ry(ry) * Rx(rx) from (rx, ry, rz) in rad (the paper's Table IV "Z-Y-X" Euler).
Eigen::Matrix3d rotationFromEulerZyx(const Eigen::Vector3d& rxyz_rad);

/// Inverse of rotationFromEulerZyx: (rx, ry, rz) in rad with ry in [-pi/2, pi/2]; at the gimbal
/// lock (|ry| = pi/2) rx is set to 0 and rz carries the remaining rotation.
Eigen::Vector3d eulerZyxFromRotation(const Eigen::Matrix3d& R);

/// T from a translation (mm) and a rotation vector (rad): the UR controller's pose form.
Eigen::Isometry3d isometryFromAxisAngle(const Eigen::Vector3d& t_mm,
                                        const Eigen::Vector3d& rotvec_rad);

/// Translation difference |t_a - t_b| in mm and rotation angle of R_a^T R_b in rad.
struct PoseDifference {
  double translation_mm;
  double rotation_rad;
};
PoseDifference poseDifference(const Eigen::Isometry3d& T_a, const Eigen::Isometry3d& T_b);

/// Degrees <-> radians, for the input/output edges only.
constexpr double degToRad(double deg) { return deg * 0.017453292519943295769; }
constexpr double radToDeg(double rad) { return rad * 57.295779513082320877; }

}  // namespace lscan
