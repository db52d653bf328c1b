#include "sim/ur5_kinematics.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

namespace lscan::sim {
namespace {

constexpr double kPi = std::numbers::pi;
constexpr std::array<double, 6> kAlpha{kPi / 2, 0.0, 0.0, kPi / 2, -kPi / 2, 0.0};

Eigen::Isometry3d dhLink(double q, double d, double a, double alpha) {
  const double c = std::cos(q), s = std::sin(q), ca = std::cos(alpha), sa = std::sin(alpha);
  Eigen::Matrix4d A;
  A << c, -s * ca, s * sa, a * c,  //
      s, c * ca, -c * sa, a * s,   //
      0, sa, ca, d,                //
      0, 0, 0, 1;
  Eigen::Isometry3d T;
  T.matrix() = A;
  return T;
}

double wrap(double a) {
  a = std::remainder(a, 2.0 * kPi);
  return a <= -kPi ? a + 2.0 * kPi : a;
}

}  // namespace

Eigen::Isometry3d ur5Forward(const Ur5Dh& dh, const JointAngles& q) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 6; ++i) T = T * dhLink(q[i], dh.d_mm[i], dh.a_mm[i], kAlpha[i]);
  return T;
}

std::vector<JointAngles> ur5Inverse(const Ur5Dh& dh, const Eigen::Isometry3d& T_base_end) {
  const double d1 = dh.d_mm[0], a2 = dh.a_mm[1], a3 = dh.a_mm[2], d4 = dh.d_mm[3], d5 = dh.d_mm[4],
               d6 = dh.d_mm[5];
  const Eigen::Matrix3d R = T_base_end.linear();
  const Eigen::Vector3d p06 = T_base_end.translation();
  std::vector<JointAngles> out;

  // theta1: the wrist centre P05 = P06 - d6 Z6 seen from above (Hawkins eq. for theta1).
  const Eigen::Vector3d p05 = p06 - d6 * R.col(2);
  const double r05 = std::hypot(p05.x(), p05.y());
  if (r05 < std::abs(d4) + 1e-9) return out;
  const double phi1 = std::atan2(p05.y(), p05.x());
  const double phi2 = std::acos(d4 / r05);
  for (int s1 : {1, -1}) {
    const double q1 = wrap(phi1 + s1 * phi2 + kPi / 2);
    const double c1 = std::cos(q1), sn1 = std::sin(q1);
    // theta5 from the flange position along the rotated y axis.
    double c5 = (p06.x() * sn1 - p06.y() * c1 - d4) / d6;
    if (std::abs(c5) > 1.0 + 1e-12) continue;
    c5 = std::clamp(c5, -1.0, 1.0);
    for (int s5 : {1, -1}) {
      const double q5 = wrap(s5 * std::acos(c5));
      const double sn5 = std::sin(q5);
      if (std::abs(sn5) < 1e-9) continue;  // wrist singularity: q6 undetermined
      // theta6 from the rows of R (the axes of T_end_base), Hawkins eq. for theta6.
      const double q6 = wrap(
          std::atan2((-R(0, 1) * sn1 + R(1, 1) * c1) / sn5, (R(0, 0) * sn1 - R(1, 0) * c1) / sn5));
      // Reduce to the planar 3-link problem: T14 = A1^-1 T06 (A5 A6)^-1.
      const Eigen::Isometry3d T14 =
          dhLink(q1, d1, 0.0, kAlpha[0]).inverse() * T_base_end *
          (dhLink(q5, d5, 0.0, kAlpha[4]) * dhLink(q6, d6, 0.0, kAlpha[5])).inverse();
      // A2 A3 move in frame 1's x-y plane: P14 = (a2 c2 + a3 c23, a2 s2 + a3 s23, d4).
      const double px = T14.translation().x(), py = T14.translation().y();
      const double r14 = std::hypot(px, py);
      double c3 = (r14 * r14 - a2 * a2 - a3 * a3) / (2.0 * a2 * a3);
      if (std::abs(c3) > 1.0 + 1e-12) continue;
      c3 = std::clamp(c3, -1.0, 1.0);
      for (int s3 : {1, -1}) {
        const double q3 = wrap(s3 * std::acos(c3));
        const double q2 =
            wrap(std::atan2(py, px) - std::atan2(a3 * std::sin(q3), a2 + a3 * std::cos(q3)));
        const Eigen::Isometry3d T34 =
            (dhLink(q2, 0.0, a2, kAlpha[1]) * dhLink(q3, 0.0, a3, kAlpha[2])).inverse() * T14;
        const double q4 = wrap(std::atan2(T34.linear()(1, 0), T34.linear()(0, 0)));
        const JointAngles q{q1, q2, q3, q4, q5, q6};
        const Eigen::Isometry3d check = ur5Forward(dh, q);
        if ((check.translation() - p06).norm() < 1e-6 && (check.linear() - R).norm() < 1e-9) {
          out.push_back(q);
        }
      }
    }
  }
  return out;
}

std::optional<JointAngles> ur5InverseNearest(const Ur5Dh& dh, const Eigen::Isometry3d& T_base_end,
                                             const JointAngles& reference) {
  std::optional<JointAngles> best;
  double best_dist = std::numeric_limits<double>::infinity();
  for (const JointAngles& q : ur5Inverse(dh, T_base_end)) {
    double dist = 0.0;
    for (int i = 0; i < 6; ++i) {
      const double e = wrap(q[i] - reference[i]);
      dist += e * e;
    }
    if (dist < best_dist) {
      best_dist = dist;
      best = q;
    }
  }
  return best;
}

}  // namespace lscan::sim
