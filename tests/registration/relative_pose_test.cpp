// The relative pose of the paper's rotated-platform experiment and its Table III-IV errors, on
// transforms whose answer is known in closed form.

#include "registration/relative_pose.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <random>

#include "test_shapes.hpp"

namespace lscan::registration {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

Eigen::Matrix3d rz(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitZ()).toRotationMatrix(); }
Eigen::Matrix3d ry(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitY()).toRotationMatrix(); }
Eigen::Matrix3d rx(double a) { return Eigen::AngleAxisd(a, Eigen::Vector3d::UnitX()).toRotationMatrix(); }

Eigen::Isometry3d pose(const Eigen::Matrix3d& R, const Eigen::Vector3d& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = t;
  return T;
}

TEST(RelativePose, PlatformTurnAboutTheObjectAxisIsPureRzWhereverThePlatformIs) {
  std::mt19937_64 rng(3);
  for (int trial = 0; trial < 10; ++trial) {
    // The platform anywhere, tilted anyhow; the object turned with it about its own z axis.
    const Eigen::Isometry3d T_base_platform = test::randomPose(rng, 0.3 * trial, 500.0);
    const double a = 7.0 * trial * kDeg;
    const Eigen::Isometry3d A = T_base_platform * pose(rz(a), Eigen::Vector3d::Zero());
    const Eigen::Isometry3d B = T_base_platform * pose(rz(a + 10 * kDeg), Eigen::Vector3d::Zero());
    const Eigen::Isometry3d T_a_b = relativePose(A, B);
    EXPECT_LT((T_a_b.linear() - rz(10 * kDeg)).norm(), 1e-12);
    EXPECT_LT(T_a_b.translation().norm(), 1e-9);
  }
}

TEST(RelativePose, RecoversAKnownMotionBetweenRandomPoses) {
  std::mt19937_64 rng(4);
  for (int trial = 0; trial < 20; ++trial) {
    const Eigen::Isometry3d A = test::randomPose(rng, 3.0, 800.0);
    const Eigen::Isometry3d D = test::randomPose(rng, 1.0, 50.0);  // T_a_b
    const Eigen::Isometry3d T_a_b = relativePose(A, A * D);
    EXPECT_LT((T_a_b.matrix() - D.matrix()).norm(), 1e-9);
  }
}

TEST(RelativePoseError, ZeroForTheTruth) {
  const Eigen::Isometry3d T = pose(rz(10 * kDeg), Eigen::Vector3d(1, 2, 3));
  const RelativePoseError e = relativePoseError(T, T);
  EXPECT_EQ(e.translation_norm_mm, 0.0);
  EXPECT_LT(e.rotation_zyx_rad.norm(), 1e-15);
  EXPECT_LT(e.rotation_angle_rad, 1e-15);
}

TEST(RelativePoseError, EulerErrorsAreTheAngleDifferencesForAPlatformTurn) {
  // True: Rz(10 deg). Measured: Rz(10 deg + dz) Ry(dy) Rx(dx), translated by (tx, ty, tz).
  const std::array<Eigen::Vector3d, 3> deltas = {Eigen::Vector3d(0.3, -0.2, 0.1) * kDeg,
                                                 Eigen::Vector3d(-0.6, 0.25, -0.31) * kDeg,
                                                 Eigen::Vector3d(2.0, 1.0, -3.0) * kDeg};
  const Eigen::Isometry3d truth = pose(rz(10 * kDeg), Eigen::Vector3d::Zero());
  for (const Eigen::Vector3d& d : deltas) {
    const Eigen::Vector3d t(1.334, -0.511, 0.925);
    const Eigen::Isometry3d measured =
        pose(rz(10 * kDeg + d.z()) * ry(d.y()) * rx(d.x()), t);
    const RelativePoseError e = relativePoseError(measured, truth);
    EXPECT_LT((e.rotation_zyx_rad - d).norm(), 1e-12) << d.transpose();
    EXPECT_LT((e.translation_mm - t).norm(), 1e-12);
    EXPECT_NEAR(e.translation_norm_mm, t.norm(), 1e-12);
    // The angle of Rz(dz) Ry(dy) Rx(dx), computed independently.
    const double angle = Eigen::AngleAxisd(rz(d.z()) * ry(d.y()) * rx(d.x())).angle();
    EXPECT_NEAR(e.rotation_angle_rad, angle, 1e-12);
  }
}

TEST(RelativePoseError, SignedErrorsFlipWithTheError) {
  const Eigen::Isometry3d truth = pose(rz(10 * kDeg), Eigen::Vector3d(0, 0, 0));
  const Eigen::Isometry3d plus = pose(rz(10.2 * kDeg), Eigen::Vector3d(0.5, 0, 0));
  const Eigen::Isometry3d minus = pose(rz(9.8 * kDeg), Eigen::Vector3d(-0.5, 0, 0));
  EXPECT_NEAR(relativePoseError(plus, truth).rotation_zyx_rad.z(), 0.2 * kDeg, 1e-12);
  EXPECT_NEAR(relativePoseError(minus, truth).rotation_zyx_rad.z(), -0.2 * kDeg, 1e-12);
  EXPECT_NEAR(relativePoseError(minus, truth).translation_mm.x(), -0.5, 1e-12);
}

TEST(RelativePoseErrorSummary, MeansOfAbsoluteValuesAndMaxima) {
  RelativePoseError a, b;
  a.translation_mm = {1, -2, 3};
  a.translation_norm_mm = a.translation_mm.norm();
  a.rotation_zyx_rad = {0.1, -0.2, 0.3};
  a.rotation_angle_rad = 0.4;
  b.translation_mm = {-3, 2, -1};
  b.translation_norm_mm = b.translation_mm.norm();
  b.rotation_zyx_rad = {-0.3, 0.2, -0.1};
  b.rotation_angle_rad = 0.2;
  const std::array<RelativePoseError, 2> errors = {a, b};
  const RelativePoseErrorSummary s = summarizeRelativePoseErrors(errors);
  EXPECT_EQ(s.trials, 2);
  EXPECT_LT((s.mean_abs_translation_mm - Eigen::Vector3d(2, 2, 2)).norm(), 1e-12);
  EXPECT_NEAR(s.mean_translation_norm_mm, std::sqrt(14.0), 1e-12);
  EXPECT_LT((s.mean_abs_rotation_zyx_rad - Eigen::Vector3d(0.2, 0.2, 0.2)).norm(), 1e-12);
  EXPECT_NEAR(s.mean_rotation_angle_rad, 0.3, 1e-12);
  EXPECT_NEAR(s.max_rotation_angle_rad, 0.4, 1e-12);
  EXPECT_NEAR(s.max_translation_norm_mm, std::sqrt(14.0), 1e-12);
  EXPECT_EQ(summarizeRelativePoseErrors({}).trials, 0);
}

}  // namespace
}  // namespace lscan::registration
