#include "calib/pose.hpp"

#include <algorithm>
#include <cmath>

namespace lscan {

Eigen::Matrix3d rotationFromVector(const Eigen::Vector3d& rotvec_rad) {
  const double angle = rotvec_rad.norm();
  if (angle < 1e-300) return Eigen::Matrix3d::Identity();
  return Eigen::AngleAxisd(angle, rotvec_rad / angle).toRotationMatrix();
}

double rotationAngle(const Eigen::Matrix3d& R) {
  // atan2 of |sin| and cos is accurate over the whole range, unlike acos((tr - 1) / 2).
  const Eigen::Vector3d axis_sin(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));
  return std::atan2(0.5 * axis_sin.norm(), 0.5 * (R.trace() - 1.0));
}

Eigen::Vector3d rotationVector(const Eigen::Matrix3d& R) {
  const Eigen::Vector3d w(R(2, 1) - R(1, 2), R(0, 2) - R(2, 0), R(1, 0) - R(0, 1));  // 2 sin(a) axis
  const double s = 0.5 * w.norm();
  const double c = 0.5 * (R.trace() - 1.0);
  const double angle = std::atan2(s, c);
  if (angle < 1e-6) {
    // sin(a)/a -> 1: first-order, exact to O(a^2) relative.
    return 0.5 * w * (1.0 + angle * angle / 6.0);
  }
  if (angle < 3.14159265358979323846 - 1e-2) {
    return w * (angle / (2.0 * s));
  }
  // Near pi sin(a) is small and w loses relative accuracy: take the axis from the symmetric part,
  // S = (R + R^T) / 2 = c I + (1 - c) a a^T, using the column of its largest diagonal entry, and
  // fix the axis's sign with w (at exactly pi both signs are the same rotation).
  const Eigen::Matrix3d S = 0.5 * (R + R.transpose());
  const Eigen::Matrix3d aaT = (S - c * Eigen::Matrix3d::Identity()) / (1.0 - c);
  int k = 0;
  aaT.diagonal().maxCoeff(&k);
  Eigen::Vector3d axis = aaT.col(k) / std::sqrt(std::max(aaT(k, k), 1e-300));
  axis.normalize();
  if (axis.dot(w) < 0.0) axis = -axis;
  return axis * angle;
}

Eigen::Matrix3d rotationFromEulerZyx(const Eigen::Vector3d& rxyz_rad) {
  return (Eigen::AngleAxisd(rxyz_rad.z(), Eigen::Vector3d::UnitZ()) *
          Eigen::AngleAxisd(rxyz_rad.y(), Eigen::Vector3d::UnitY()) *
          Eigen::AngleAxisd(rxyz_rad.x(), Eigen::Vector3d::UnitX()))
      .toRotationMatrix();
}

Eigen::Vector3d eulerZyxFromRotation(const Eigen::Matrix3d& R) {
  // R = Rz Ry Rx: R(2,0) = -sin(ry), R(2,1) = cos(ry) sin(rx), R(2,2) = cos(ry) cos(rx),
  // R(1,0) = sin(rz) cos(ry), R(0,0) = cos(rz) cos(ry).
  const double sy = std::clamp(-R(2, 0), -1.0, 1.0);
  const double cy = std::hypot(R(0, 0), R(1, 0));
  if (cy > 1e-12) {
    return {std::atan2(R(2, 1), R(2, 2)), std::atan2(sy, cy), std::atan2(R(1, 0), R(0, 0))};
  }
  // Gimbal lock: only rz -/+ rx is defined; set rx = 0.
  // ry = +pi/2: R(0,1) = -sin(rz - rx)... with rx = 0: R(0,1) = -sin(rz), R(1,1) = cos(rz).
  const double ry = sy > 0 ? 1.57079632679489661923 : -1.57079632679489661923;
  return {0.0, ry, std::atan2(-R(0, 1), R(1, 1))};
}

Eigen::Isometry3d isometryFromAxisAngle(const Eigen::Vector3d& t_mm,
                                        const Eigen::Vector3d& rotvec_rad) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rotationFromVector(rotvec_rad);
  T.translation() = t_mm;
  return T;
}

PoseDifference poseDifference(const Eigen::Isometry3d& T_a, const Eigen::Isometry3d& T_b) {
  return {(T_a.translation() - T_b.translation()).norm(),
          rotationAngle(T_a.linear().transpose() * T_b.linear())};
}

}  // namespace lscan
