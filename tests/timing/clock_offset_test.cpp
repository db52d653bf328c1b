// The clock offset estimator (pipeline/clock_offset.hpp) on synthetic sweeps built here from
// geometry alone: a surface of ridges sloping along the motion, a vertical laser sheet, the robot
// stream stamped on a clock `true_offset` behind the camera's. The estimate starts from 0.
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <random>
#include <vector>

#include "calib/scan_recording.hpp"
#include "pipeline/clock_offset.hpp"

namespace lscan::pipeline {
namespace {

enum class Motion { kBackAndForth, kStraight };

struct SyntheticSweep {
  TimedCameraPoints points;
  std::vector<calib::RobotSample> robot;
  Eigen::Isometry3d T_end_cam = Eigen::Isometry3d::Identity();
};

struct SweepSetup {
  Motion motion = Motion::kBackAndForth;
  double speed_mm_s = 50.0;
  double length_mm = 80.0;
  std::int64_t true_offset_ns = 0;
  bool ridges = true;       ///< false: a plane tilted across the motion only (no information)
  double point_noise_mm = 0.0;
  double robot_jitter_mm = 0.0;
  /// The robot's reported position drifts by drift_mm sin(2 pi t / drift_period_s + phase) on
  /// each base axis (t: robot clock, s).
  double drift_mm = 0.0;
  double drift_period_s = 1.0;
  Eigen::Vector3d drift_phase = Eigen::Vector3d::Zero();
  unsigned seed = 1;
};

/// Distance travelled along +y, tau s after the start: forward, a turn at 500 mm/s^2, back.
double travel(const SweepSetup& s, double tau) {
  const double v = s.speed_mm_s, a = 500.0, t1 = s.length_mm / v, turn = 2.0 * v / a;
  if (s.motion == Motion::kStraight || tau <= t1) return v * tau;
  if (tau <= t1 + turn) return s.length_mm + v * (tau - t1) - 0.5 * a * (tau - t1) * (tau - t1);
  return s.length_mm - v * (tau - t1 - turn);
}

double surfaceZ(const SweepSetup& s, double x, double y) {
  const double across = 0.1 * x;
  if (!s.ridges) return across;
  const double phase = std::fmod(std::abs(y) / 20.0, 2.0);  // ridges 20 mm long, 10 mm high
  return across + 10.0 * std::abs(phase - 1.0);
}

SyntheticSweep makeSweep(const SweepSetup& s) {
  SyntheticSweep out;
  // A hand-eye with a rotation, so that flange and camera motions are not the same numbers.
  out.T_end_cam.linear() =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 0.9, 0.1).normalized()).toRotationMatrix();
  out.T_end_cam.translation() = Eigen::Vector3d(12.0, -30.0, 80.0);
  Eigen::Matrix3d R_base_cam;  // looking down, x along base x
  R_base_cam.col(0) = Eigen::Vector3d::UnitX();
  R_base_cam.col(1) = -Eigen::Vector3d::UnitY();
  R_base_cam.col(2) = -Eigen::Vector3d::UnitZ();
  const std::int64_t t_start_ns = 1'000'000'000;
  const auto T_base_cam_at = [&](std::int64_t t_cam_ns) {
    Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
    T.linear() = R_base_cam;
    T.translation() = Eigen::Vector3d(400.0, travel(s, (t_cam_ns - t_start_ns) * 1e-9), 300.0);
    return T;
  };
  const double duration_s =
      s.motion == Motion::kStraight
          ? s.length_mm / s.speed_mm_s
          : 2.0 * s.length_mm / s.speed_mm_s + 2.0 * s.speed_mm_s / 500.0;
  std::mt19937 rng(s.seed);
  std::normal_distribution<double> normal(0.0, 1.0);
  const double frame_period_ns = 1e9 / 93.0;
  for (int f = 0; f * frame_period_ns <= duration_s * 1e9; ++f) {
    const std::int64_t t = t_start_ns + std::llround(f * frame_period_ns);
    out.points.frame_t_ns.push_back(t);
    const Eigen::Isometry3d T_cam_base = T_base_cam_at(t).inverse();
    const double y = T_base_cam_at(t).translation().y() + 5.0;  // the sheet, 5 mm ahead
    for (double x = -40.0; x <= 40.0; x += 0.25) {
      Eigen::Vector3d p(400.0 + x, y, surfaceZ(s, x, y));
      p += s.point_noise_mm * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
      out.points.frame.push_back(static_cast<std::uint32_t>(f));
      out.points.points_cam_mm.push_back(T_cam_base * p);
    }
  }
  // Robot samples every 8 ms on the robot clock: camera time = robot time + true offset.
  const std::int64_t first = t_start_ns - 60'000'000 - s.true_offset_ns;
  const std::int64_t last = out.points.frame_t_ns.back() + 60'000'000 - s.true_offset_ns;
  for (std::int64_t t = first - first % 8'000'000; t <= last; t += 8'000'000) {
    calib::RobotSample r;
    r.t_ns = t;
    r.T_base_end = T_base_cam_at(t + s.true_offset_ns) * out.T_end_cam.inverse();
    r.T_base_end.translation() +=
        s.robot_jitter_mm * Eigen::Vector3d(normal(rng), normal(rng), normal(rng));
    const double wt = 2.0 * 3.14159265358979323846 * (t * 1e-9) / s.drift_period_s;
    r.T_base_end.translation() +=
        s.drift_mm * Eigen::Vector3d(std::sin(wt + s.drift_phase.x()), std::sin(wt + s.drift_phase.y()),
                                     std::sin(wt + s.drift_phase.z()));
    out.robot.push_back(r);
  }
  return out;
}

ClockOffsetEstimate estimate(const SyntheticSweep& sweep) {
  return estimateClockOffsetBackAndForth(sweep.points, sweep.robot, sweep.T_end_cam, 0);
}

TEST(ClockOffset, FindsTheReversalAndItsDirection) {
  SweepSetup s;
  const SyntheticSweep sweep = makeSweep(s);
  const SweepReversal r = findSweepReversal(sweep.robot);
  ASSERT_TRUE(r.found) << r.reason;
  EXPECT_GT(r.direction_base.y(), 0.999);  // forward = +y
  // The leg, the turn's overshoot v^2 / 2a and the stream's 60 ms margin before the start.
  EXPECT_NEAR(r.travel_mm, 80.0 + 2.5 + 3.0, 0.5);
  // The turn's far end is 1.6 s + 0.1 s after the start (robot clock = camera clock here).
  EXPECT_NEAR((r.t_robot_ns - 1'000'000'000) * 1e-9, 1.7, 0.008);
}

TEST(ClockOffset, NoiseFreeOffsetsComeBack) {
  for (const std::int64_t offset : {-8'000'000LL, -2'000'000LL, 0LL, 3'200'000LL, 8'000'000LL}) {
    SweepSetup s;
    s.true_offset_ns = offset;
    const ClockOffsetEstimate e = estimate(makeSweep(s));
    ASSERT_TRUE(e.valid) << offset << ": " << e.reason;
    EXPECT_NEAR(static_cast<double>(e.offset_ns), static_cast<double>(offset), 2'000.0)
        << "offset " << offset;
    EXPECT_LT(e.rms_after_mm, 0.01);
    if (offset != 0) {
      EXPECT_GT(e.rms_before_mm, 10.0 * e.rms_after_mm);
    }
    EXPECT_GT(e.conditioning, 0.2);  // ridges of slope 0.5: |n . d| = 0.45 on most points
    EXPECT_GT(e.forward_frames, 100);
    EXPECT_GT(e.back_frames, 100);
  }
}

TEST(ClockOffset, NoisySweepsMatchTheirSigma) {
  // Point noise and robot jitter: the sigma has the size of the errors' spread. Measured on these
  // 6 seeds: errors' RMS 33 us against a mean 1-sigma of 20 us (the frame-correlated sigma is 6x
  // the independent-points one, which would be absurdly small).
  double sum_e2 = 0.0, sum_sigma = 0.0;
  constexpr int kSeeds = 6;
  for (int seed = 1; seed <= kSeeds; ++seed) {
    SweepSetup s;
    s.true_offset_ns = 5'000'000;
    s.point_noise_mm = 0.03;
    s.robot_jitter_mm = 0.01;
    s.seed = static_cast<unsigned>(seed);
    const ClockOffsetEstimate e = estimate(makeSweep(s));
    ASSERT_TRUE(e.valid) << e.reason;
    const double err = static_cast<double>(e.offset_ns - s.true_offset_ns);
    std::printf("seed %d: error %+.1f us, 1-sigma %.1f us (independent %.1f us), %d batches\n",
                seed, err * 1e-3, e.sigma_ns * 1e-3, e.sigma_independent_ns * 1e-3, e.batches);
    EXPECT_GT(e.sigma_ns, 2.0 * e.sigma_independent_ns);  // the correlation is counted
    EXPECT_LT(std::abs(err), 4.0 * e.sigma_ns) << "seed " << seed;
    EXPECT_LT(std::abs(err), 200'000.0);  // 0.2 ms: 0.02 mm of relative shift at 2 v = 100 mm/s
    EXPECT_LT(e.effective_points, static_cast<double>(e.used_points));
    sum_e2 += err * err;
    sum_sigma += e.sigma_ns;
  }
  const double ratio = std::sqrt(sum_e2 / kSeeds) / (sum_sigma / kSeeds);
  EXPECT_GT(ratio, 0.4);
  EXPECT_LT(ratio, 2.5);
}

TEST(ClockOffset, ConfiguredRobotDriftAddsToTheSigma) {
  SweepSetup s;
  s.true_offset_ns = 2'000'000;
  s.point_noise_mm = 0.03;
  const SyntheticSweep sweep = makeSweep(s);
  const ClockOffsetEstimate plain = estimate(sweep);
  ClockOffsetOptions o;
  o.robot_drift_mm = 0.02;
  const ClockOffsetEstimate e =
      estimateClockOffsetBackAndForth(sweep.points, sweep.robot, sweep.T_end_cam, 0, o);
  ASSERT_TRUE(plain.valid && e.valid) << plain.reason << e.reason;
  EXPECT_EQ(plain.sigma_drift_ns, 0.0);
  EXPECT_EQ(e.offset_ns, plain.offset_ns);  // the estimate does not depend on it
  EXPECT_NEAR(e.sigma_ns * e.sigma_ns,
              e.sigma_noise_ns * e.sigma_noise_ns + e.sigma_drift_ns * e.sigma_drift_ns, 1.0);
  // A relative drift along the motion is an offset of drift / 2v: with sqrt(2) x 0.02 mm between
  // the halves and 2v = 100 mm/s, at least 0.28 ms (the other axes add to it).
  EXPECT_GE(e.sigma_drift_ns, 0.999 * std::sqrt(2.0) * 0.02 / 100.0 * 1e9);
  EXPECT_LT(e.sigma_drift_ns, 3.0 * std::sqrt(2.0) * 0.02 / 100.0 * 1e9);
}

// The drift's period sets its correlation between the halves: a drift much slower than the
// sweep is common to both halves, moves nothing between them and adds (almost) nothing to the
// sigma; with period 0 the halves are independent (sqrt(2) x the 1-sigma between them).
TEST(ClockOffset, RobotDriftMuchSlowerThanTheSweepIsCommonToBothHalves) {
  SweepSetup s;
  s.true_offset_ns = 2'000'000;
  s.drift_mm = 0.03;
  s.drift_period_s = 1000.0;
  s.drift_phase = Eigen::Vector3d(0.3, 1.9, 4.0);
  const SyntheticSweep sweep = makeSweep(s);
  ClockOffsetOptions o;
  o.robot_drift_mm = s.drift_mm / std::sqrt(2.0);
  const ClockOffsetEstimate independent =
      estimateClockOffsetBackAndForth(sweep.points, sweep.robot, sweep.T_end_cam, 0, o);
  o.robot_drift_period_s = s.drift_period_s;
  const ClockOffsetEstimate slow =
      estimateClockOffsetBackAndForth(sweep.points, sweep.robot, sweep.T_end_cam, 0, o);
  ASSERT_TRUE(independent.valid && slow.valid) << independent.reason << slow.reason;
  EXPECT_EQ(slow.offset_ns, independent.offset_ns);  // the estimate does not depend on it
  // The drift moved the whole sweep almost rigidly: the estimate is right.
  EXPECT_LT(std::abs(slow.offset_ns - s.true_offset_ns), 20'000);
  // sqrt(2) x 0.021 mm along the motion at 2v = 100 mm/s: at least 0.3 ms when independent.
  EXPECT_GT(independent.sigma_drift_ns, 0.29e6);
  // Over ~3.4 s of a 1000 s period the relative drift is below 2 pi 3.4 / 1000 of its sigma.
  EXPECT_LT(slow.sigma_drift_ns, 0.03 * independent.sigma_drift_ns);
  EXPECT_NEAR(slow.sigma_ns * slow.sigma_ns,
              slow.sigma_noise_ns * slow.sigma_noise_ns + slow.sigma_drift_ns * slow.sigma_drift_ns,
              1.0);
}

TEST(ClockOffset, ASceneWithoutSlopesAlongTheMotionIsRefused) {
  SweepSetup s;
  s.ridges = false;
  s.true_offset_ns = 4'000'000;
  const ClockOffsetEstimate e = estimate(makeSweep(s));
  EXPECT_FALSE(e.valid);
  EXPECT_NE(e.reason.find("not observable"), std::string::npos) << e.reason;
  EXPECT_LT(e.conditioning, 0.05);
}

TEST(ClockOffset, AStraightSweepHasNoReversal) {
  SweepSetup s;
  s.motion = Motion::kStraight;
  const SyntheticSweep sweep = makeSweep(s);
  EXPECT_FALSE(findSweepReversal(sweep.robot).found);
  const ClockOffsetEstimate e = estimate(sweep);
  EXPECT_FALSE(e.valid);
  EXPECT_NE(e.reason.find("does not reverse"), std::string::npos) << e.reason;
  // Constant speed: no spread.
  EXPECT_LT(measureSpeedProfile(sweep.robot).relative_variation, 0.02);
}

TEST(ClockOffset, EmptyInputsAreRefusedNotCrashed) {
  TimedCameraPoints none;
  EXPECT_FALSE(estimateClockOffsetBackAndForth(none, {}, Eigen::Isometry3d::Identity(), 0).valid);
  SweepSetup s;
  SyntheticSweep sweep = makeSweep(s);
  sweep.points.points_cam_mm.clear();
  sweep.points.frame.clear();
  const ClockOffsetEstimate e = estimate(sweep);
  EXPECT_FALSE(e.valid);
  EXPECT_FALSE(e.reason.empty());
}

TEST(ClockOffset, CloudToCameraFrameInvertsTheBaseMapping) {
  SweepSetup s;
  const SyntheticSweep sweep = makeSweep(s);
  const RobotTrajectory trajectory(sweep.robot, 0);
  PointCloud cloud;
  for (std::size_t i = 0; i < sweep.points.points_cam_mm.size(); i += 97) {
    const std::uint32_t f = sweep.points.frame[i];
    const InterpolatedPose pose = trajectory.at(sweep.points.frame_t_ns[f]);
    ASSERT_EQ(pose.status, PoseQueryStatus::kOk);
    cloud.points_base_mm.push_back(pose.T_base_end * sweep.T_end_cam *
                                   sweep.points.points_cam_mm[i]);
    cloud.frame.push_back(f);
    cloud.line.push_back(0);
    cloud.intensity.push_back(0);
    cloud.width_px.push_back(0.0f);
  }
  const TimedCameraPoints back =
      cloudToCameraFrame(cloud, sweep.points.frame_t_ns, trajectory, sweep.T_end_cam);
  ASSERT_EQ(back.points_cam_mm.size(), cloud.size());
  for (std::size_t k = 0; k < cloud.size(); ++k) {
    EXPECT_LT((back.points_cam_mm[k] - sweep.points.points_cam_mm[k * 97]).norm(), 1e-9);
  }
}

}  // namespace
}  // namespace lscan::pipeline
