// UR5 forward kinematics against the arm's known zero pose, and IK -> FK round trips.
#include "sim/ur5_kinematics.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <numbers>

#include "sim/random.hpp"

namespace lscan::sim {
namespace {

TEST(Ur5Kinematics, ZeroPoseIsTheStretchedArm) {
  // All joints at 0: the arm lies along -x; the flange sits at x = a2 + a3, y = -(d4 + d6),
  // z = d1 - d5, its z axis along -y (UR5 standard DH).
  const Eigen::Isometry3d T = ur5Forward(Ur5Dh{}, JointAngles{});
  EXPECT_NEAR(T.translation().x(), -425.0 - 392.25, 1e-9);
  EXPECT_NEAR(T.translation().y(), -(109.15 + 82.3), 1e-9);
  EXPECT_NEAR(T.translation().z(), 89.159 - 94.65, 1e-9);
  EXPECT_NEAR((T.linear().col(2) - Eigen::Vector3d(0, -1, 0)).norm(), 0.0, 1e-12);
}

TEST(Ur5Kinematics, ShoulderLiftRaisesTheArm) {
  // q2 = -pi/2 points the upper arm straight up: flange z = d1 - a2 - a3 - d5... along +z.
  JointAngles q{};
  q[1] = -std::numbers::pi / 2;
  const Eigen::Isometry3d T = ur5Forward(Ur5Dh{}, q);
  EXPECT_NEAR(T.translation().x(), -94.65, 1e-9);
  EXPECT_NEAR(T.translation().z(), 89.159 + 425.0 + 392.25, 1e-9);
}

TEST(Ur5Kinematics, InverseFindsTheJointsItCameFrom) {
  Rng rng(11);
  const Ur5Dh dh;
  int total_solutions = 0;
  for (int trial = 0; trial < 300; ++trial) {
    JointAngles q;
    for (double& a : q) a = (2.0 * rng.uniform() - 1.0) * 3.1;
    const Eigen::Isometry3d T = ur5Forward(dh, q);
    const std::vector<JointAngles> sols = ur5Inverse(dh, T);
    total_solutions += static_cast<int>(sols.size());
    bool found = false;
    for (const JointAngles& s : sols) {
      const Eigen::Isometry3d Ts = ur5Forward(dh, s);
      EXPECT_LT((Ts.translation() - T.translation()).norm(), 1e-6);
      EXPECT_LT((Ts.linear() - T.linear()).norm(), 1e-9);
      double e = 0;
      for (int i = 0; i < 6; ++i) e += std::abs(std::remainder(s[i] - q[i], 2 * std::numbers::pi));
      found = found || e < 1e-6;
    }
    EXPECT_TRUE(found) << "trial " << trial;
    const auto nearest = ur5InverseNearest(dh, T, q);
    ASSERT_TRUE(nearest);
    for (int i = 0; i < 6; ++i) {
      EXPECT_NEAR(std::remainder((*nearest)[i] - q[i], 2 * std::numbers::pi), 0.0, 1e-6);
    }
  }
  EXPECT_GT(total_solutions, 300 * 4);  // mostly 8 solutions a pose
}

TEST(Ur5Kinematics, OutOfReachHasNoSolution) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(900.0, 300.0, 500.0);
  EXPECT_TRUE(ur5Inverse(Ur5Dh{}, T).empty());
  EXPECT_FALSE(ur5InverseNearest(Ur5Dh{}, T, JointAngles{}));
}

}  // namespace
}  // namespace lscan::sim
