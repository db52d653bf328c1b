#pragma once
/// UR5 kinematics with the standard DH parameters (Universal Robots' published table, mm):
///   d = (89.159, 0, 0, 109.15, 94.65, 82.3), a = (0, -425, -392.25, 0, 0, 0),
///   alpha = (pi/2, 0, 0, pi/2, -pi/2, 0);  A_i = Rz(q_i) Tz(d_i) Tx(a_i) Rx(alpha_i).
/// T_base_end = A_1 ... A_6 is the flange in the base frame (what the controller reports).
/// Inverse kinematics is analytic (Hawkins 2013, "Analytic inverse kinematics for the Universal
/// Robots UR-5/UR-10 arms"): up to 8 solutions.

#include <Eigen/Geometry>
#include <array>
#include <optional>
#include <vector>

namespace lscan::sim {

using JointAngles = std::array<double, 6>;  ///< rad

struct Ur5Dh {
  std::array<double, 6> d_mm{89.159, 0.0, 0.0, 109.15, 94.65, 82.3};
  std::array<double, 6> a_mm{0.0, -425.0, -392.25, 0.0, 0.0, 0.0};
};

/// Forward kinematics: the flange pose T_base_end (mm).
Eigen::Isometry3d ur5Forward(const Ur5Dh& dh, const JointAngles& q);

/// Every joint solution (each angle in (-pi, pi]) whose forward kinematics is T_base_end to
/// 1e-6 mm / 1e-9 rad; empty when the pose is out of reach or only reachable at a singularity.
std::vector<JointAngles> ur5Inverse(const Ur5Dh& dh, const Eigen::Isometry3d& T_base_end);

/// The solution nearest to `reference` (joint-space distance, wrapping angles); nullopt when the
/// pose is out of reach.
std::optional<JointAngles> ur5InverseNearest(const Ur5Dh& dh, const Eigen::Isometry3d& T_base_end,
                                             const JointAngles& reference);

}  // namespace lscan::sim
