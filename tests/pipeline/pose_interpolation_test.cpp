// Pose interpolation against analytic motions with known truth, and the rejections.
#include "pipeline/pose_interpolation.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <random>
#include <vector>

namespace lscan::pipeline {
namespace {

using calib::RobotSample;

double rotationErrorRad(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.rotation().transpose() * b.rotation()).angle();
}
double translationErrorMm(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

// Flange origin at constant linear velocity, orientation at constant angular velocity (in the base
// frame): T(t) = (p0 + v t, exp([w] t) R0). Translation is linear and the rotation a geodesic, so
// lerp + slerp reproduce it exactly, up to rounding.
Eigen::Isometry3d constantVelocityPose(double t_s) {
  const Eigen::Vector3d p0(400.0, -150.0, 600.0), v(120.0, 35.0, -20.0);  // mm, mm/s
  const Eigen::Vector3d w(0.3, -0.5, 0.8);                                // rad/s
  const Eigen::Matrix3d R0 =
      Eigen::AngleAxisd(2.5, Eigen::Vector3d(1.0, 2.0, -0.5).normalized()).toRotationMatrix();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = p0 + v * t_s;
  T.linear() = Eigen::AngleAxisd(w.norm() * t_s, w.normalized()).toRotationMatrix() * R0;
  return T;
}

// Samples at ~125 Hz (8 ms +- 1 ms jitter) from t = 0 to about 2 s, robot clock.
std::vector<RobotSample> sampleMotion(Eigen::Isometry3d (*motion)(double), std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_int_distribution<std::int64_t> jitter(-1'000'000, 1'000'000);
  std::vector<RobotSample> samples;
  for (std::int64_t t = 0; t < 2'000'000'000; t += 8'000'000 + jitter(rng))
    samples.push_back({t, motion(t * 1e-9)});
  return samples;
}

TEST(PoseInterpolation, ExactForConstantLinearAndAngularVelocity) {
  const std::vector<RobotSample> samples = sampleMotion(constantVelocityPose, 1);
  const std::int64_t offset = 123'456'789;  // robot stamp + offset = camera stamp
  const RobotTrajectory trajectory(samples, offset);
  RobotTrajectory::Cursor cursor(trajectory);
  std::mt19937 rng(2);
  std::uniform_int_distribution<std::int64_t> step(0, 3'000'000);
  double worst_t = 0.0, worst_r = 0.0;
  int queries = 0;
  for (std::int64_t t_cam = trajectory.startNs(); t_cam <= trajectory.endNs(); t_cam += step(rng)) {
    const Eigen::Isometry3d truth = constantVelocityPose((t_cam - offset) * 1e-9);
    const InterpolatedPose a = trajectory.at(t_cam);
    const InterpolatedPose b = cursor.at(t_cam);
    ASSERT_EQ(a.status, PoseQueryStatus::kOk);
    ASSERT_EQ(b.status, PoseQueryStatus::kOk);
    EXPECT_TRUE(a.T_base_end.isApprox(b.T_base_end, 0.0));  // same arithmetic on both paths
    worst_t = std::max(worst_t, translationErrorMm(a.T_base_end, truth));
    worst_r = std::max(worst_r, rotationErrorRad(a.T_base_end, truth));
    ++queries;
  }
  EXPECT_GT(queries, 1000);
  // Rounding only: coordinates ~1e3 mm in doubles, quaternion slerp ~1e-15.
  EXPECT_LT(worst_t, 1e-9);
  EXPECT_LT(worst_r, 1e-9);
}

// The flange at r = 300 mm from an axis through c, turning at w = 1 rad/s: the flange moves on an
// arc, which linear interpolation replaces by its chord. Between samples dt apart the error is
// largest at the middle: the sagitta r (1 - cos(w dt / 2)).
constexpr double kRadiusMm = 300.0;
constexpr double kOmega = 1.0;
Eigen::Isometry3d arcPose(double t_s) {
  const Eigen::Vector3d c(500.0, 0.0, 400.0);
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(kOmega * t_s, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = c + R * Eigen::Vector3d(kRadiusMm, 0.0, 0.0);
  return T;
}

TEST(PoseInterpolation, ArcMotionErrorIsTheSagitta) {
  const std::vector<RobotSample> samples = sampleMotion(arcPose, 3);
  const RobotTrajectory trajectory(samples, 0);
  for (std::size_t k = 0; k + 1 < samples.size(); ++k) {
    const std::int64_t t0 = samples[k].t_ns, t1 = samples[k + 1].t_ns;
    const double dt_s = (t1 - t0) * 1e-9;
    const double sagitta = kRadiusMm * (1.0 - std::cos(kOmega * dt_s / 2.0));
    for (int j = 1; j < 8; ++j) {
      const std::int64_t t = t0 + (t1 - t0) * j / 8;
      const InterpolatedPose p = trajectory.at(t);
      ASSERT_EQ(p.status, PoseQueryStatus::kOk);
      const Eigen::Isometry3d truth = arcPose(t * 1e-9);
      EXPECT_LE(translationErrorMm(p.T_base_end, truth), sagitta * (1.0 + 1e-6) + 1e-9);
      EXPECT_LT(rotationErrorRad(p.T_base_end, truth), 1e-9);  // rotation is still a geodesic
      if (j == 4) {
        EXPECT_GT(translationErrorMm(p.T_base_end, truth), 0.99 * sagitta);
      }
    }
  }
}

TEST(PoseInterpolation, RejectsOutsideTheSpanAndInGaps) {
  std::vector<RobotSample> samples;
  for (std::int64_t t : {1'000'000'000LL, 1'008'000'000LL, 1'016'000'000LL,  // then a 50 ms gap
                         1'066'000'000LL, 1'074'000'000LL})
    samples.push_back({t, constantVelocityPose(t * 1e-9)});
  const std::int64_t offset = -5'000'000;
  PoseInterpolationOptions options;
  options.max_gap_ns = 20'000'000;
  const RobotTrajectory trajectory(samples, offset, options);
  RobotTrajectory::Cursor cursor(trajectory);
  struct Query {
    std::int64_t t_robot;
    PoseQueryStatus expected;
  };
  const Query queries[] = {
      {999'999'999, PoseQueryStatus::kBeforeStart}, {1'000'000'000, PoseQueryStatus::kOk},
      {1'004'000'000, PoseQueryStatus::kOk},        {1'016'000'000, PoseQueryStatus::kOk},
      {1'016'000'001, PoseQueryStatus::kInGap},     {1'040'000'000, PoseQueryStatus::kInGap},
      {1'065'999'999, PoseQueryStatus::kInGap},     {1'066'000'000, PoseQueryStatus::kOk},
      {1'074'000'000, PoseQueryStatus::kOk},        {1'074'000'001, PoseQueryStatus::kAfterEnd}};
  for (const Query& q : queries) {
    SCOPED_TRACE(q.t_robot);
    EXPECT_EQ(trajectory.at(q.t_robot + offset).status, q.expected);
    EXPECT_EQ(cursor.at(q.t_robot + offset).status, q.expected);
    if (q.expected == PoseQueryStatus::kOk) {
      EXPECT_LT(translationErrorMm(trajectory.at(q.t_robot + offset).T_base_end,
                                   constantVelocityPose(q.t_robot * 1e-9)),
                1e-9);
    }
  }
  // A wider allowed gap accepts the same time.
  options.max_gap_ns = 60'000'000;
  EXPECT_EQ(RobotTrajectory(samples, offset, options).at(1'040'000'000 + offset).status,
            PoseQueryStatus::kOk);
  const RobotTrajectory empty({}, 0);
  EXPECT_EQ(empty.at(0).status, PoseQueryStatus::kEmptyStream);
  EXPECT_EQ(RobotTrajectory::Cursor(empty).at(0).status, PoseQueryStatus::kEmptyStream);
}

TEST(PoseInterpolation, CursorMatchesSearchInAnyQueryOrder) {
  const std::vector<RobotSample> samples = sampleMotion(constantVelocityPose, 4);
  const RobotTrajectory trajectory(samples, 0);
  RobotTrajectory::Cursor cursor(trajectory);
  std::mt19937 rng(5);
  std::uniform_int_distribution<std::int64_t> t(-10'000'000, 2'010'000'000);
  for (int i = 0; i < 2000; ++i) {
    const std::int64_t q = t(rng);
    const InterpolatedPose a = trajectory.at(q), b = cursor.at(q);
    ASSERT_EQ(a.status, b.status);
    ASSERT_TRUE(a.T_base_end.isApprox(b.T_base_end, 0.0));
  }
}

TEST(PoseInterpolation, SlerpTakesTheShortArcAcrossPi) {
  // 170 deg to 190 deg about z: the middle is 180 deg, not 0.
  std::vector<RobotSample> samples(2);
  samples[0].t_ns = 0;
  samples[0].T_base_end.linear() =
      Eigen::AngleAxisd(170.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  samples[1].t_ns = 10'000'000;
  samples[1].T_base_end.linear() =
      Eigen::AngleAxisd(190.0 * M_PI / 180.0, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  const InterpolatedPose mid = RobotTrajectory(samples, 0).at(5'000'000);
  ASSERT_EQ(mid.status, PoseQueryStatus::kOk);
  const Eigen::Matrix3d expected =
      Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  EXPECT_LT((mid.T_base_end.rotation() - expected).norm(), 1e-12);
}

}  // namespace
}  // namespace lscan::pipeline
