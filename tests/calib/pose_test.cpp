#include "calib/pose.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace lscan {
namespace {

constexpr double kPi = 3.14159265358979323846;

Eigen::Vector3d randomUnit(std::mt19937& rng) {
  std::normal_distribution<double> n(0.0, 1.0);
  return Eigen::Vector3d(n(rng), n(rng), n(rng)).normalized();
}

TEST(Pose, ExpLogRoundTripOverAllAngles) {
  std::mt19937 rng(7);
  // Angles from 0 to pi, including the numerically hard ends.
  const double angles[] = {0.0,        1e-12,      1e-8,       1e-4,       0.3,        1.0, 2.0,
                           3.0,        kPi - 1e-2, kPi - 1e-3, kPi - 1e-4, kPi - 1e-6, kPi - 1e-8,
                           kPi};
  for (double angle : angles) {
    for (int i = 0; i < 50; ++i) {
      const Eigen::Vector3d w = randomUnit(rng) * angle;
      const Eigen::Matrix3d R = rotationFromVector(w);
      EXPECT_NEAR((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-14);
      const Eigen::Vector3d w2 = rotationVector(R);
      // At exactly pi, w and -w are the same rotation.
      if (angle > kPi - 1e-7) {
        EXPECT_NEAR((rotationFromVector(w2) - R).norm(), 0.0, 1e-7) << angle;
        EXPECT_NEAR(w2.norm(), angle, 1e-7);
      } else {
        EXPECT_NEAR((w2 - w).norm(), 0.0, 1e-9) << "angle " << angle;
      }
      EXPECT_NEAR(rotationAngle(R), angle, 1e-9);
    }
  }
}

TEST(Pose, RotationVectorMatchesEigenAngleAxis) {
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> a(0.0, kPi - 1e-3);
  for (int i = 0; i < 200; ++i) {
    const Eigen::AngleAxisd aa(a(rng), randomUnit(rng));
    const Eigen::Vector3d w = rotationVector(aa.toRotationMatrix());
    EXPECT_NEAR((w - aa.axis() * aa.angle()).norm(), 0.0, 1e-10);
  }
}

TEST(Pose, EulerZyxIsRzRyRx) {
  const Eigen::Vector3d rxyz(0.1, -0.4, 2.5);
  const Eigen::Matrix3d Rx = Eigen::AngleAxisd(rxyz.x(), Eigen::Vector3d::UnitX()).toRotationMatrix();
  const Eigen::Matrix3d Ry = Eigen::AngleAxisd(rxyz.y(), Eigen::Vector3d::UnitY()).toRotationMatrix();
  const Eigen::Matrix3d Rz = Eigen::AngleAxisd(rxyz.z(), Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_NEAR((rotationFromEulerZyx(rxyz) - Rz * Ry * Rx).norm(), 0.0, 1e-15);
}

TEST(Pose, EulerZyxRoundTripIncludingGimbalLock) {
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> u(-kPi, kPi), h(-kPi / 2 + 1e-6, kPi / 2 - 1e-6);
  for (int i = 0; i < 500; ++i) {
    const Eigen::Vector3d e(u(rng), h(rng), u(rng));
    const Eigen::Vector3d e2 = eulerZyxFromRotation(rotationFromEulerZyx(e));
    EXPECT_NEAR((e2 - e).norm(), 0.0, 1e-8) << e.transpose();
  }
  for (double ry : {kPi / 2, -kPi / 2}) {
    const Eigen::Matrix3d R = rotationFromEulerZyx({0.7, ry, -0.2});
    const Eigen::Vector3d e2 = eulerZyxFromRotation(R);
    EXPECT_EQ(e2.x(), 0.0);
    EXPECT_NEAR((rotationFromEulerZyx(e2) - R).norm(), 0.0, 1e-12);
  }
}

TEST(Pose, FramesChainAsDocumented) {
  // p_a = T_a_b * p_b, T_a_c = T_a_b * T_b_c.
  const Eigen::Isometry3d T_base_end = isometryFromAxisAngle({55.79, 201.58, 649.27},
                                                             {2.2410, 2.2133, -0.1324});
  const Eigen::Isometry3d T_end_cam = isometryFromAxisAngle({141.9, 75.8, 51.7}, {0, 0, 2.35});
  const Eigen::Vector3d p_cam(1.0, 2.0, 250.0);
  const Eigen::Vector3d p_base = T_base_end * (T_end_cam * p_cam);
  EXPECT_NEAR((p_base - (T_base_end * T_end_cam) * p_cam).norm(), 0.0, 1e-9);
  const PoseDifference same = poseDifference(T_base_end, T_base_end);
  EXPECT_EQ(same.translation_mm, 0.0);
  EXPECT_NEAR(same.rotation_rad, 0.0, 1e-12);
  EXPECT_NEAR(radToDeg(degToRad(12.5)), 12.5, 1e-12);
}

TEST(Pose, PaperTableIPoseIsAProperRotation) {
  // Table I, pose A: rotation vector (2.2410, 2.2133, -0.1324) rad, |w| ~ 3.152 > pi.
  const Eigen::Matrix3d R = rotationFromVector({2.2410, 2.2133, -0.1324});
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  // The logarithm returns the equivalent vector with angle <= pi.
  const Eigen::Vector3d w = rotationVector(R);
  EXPECT_LE(w.norm(), kPi + 1e-12);
  EXPECT_NEAR((rotationFromVector(w) - R).norm(), 0.0, 1e-9);
}

}  // namespace
}  // namespace lscan
