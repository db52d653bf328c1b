// The robot controller's reported-pose error (sim/robot_stream_error): off when noise-free, a
// drift of the stated amplitude and period plus a jitter of the stated sigma, each sample fixed by
// (seed, index) whatever the order of the calls, and the same model in the live cell.
#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "calib/pose.hpp"
#include "sim/live_cell.hpp"
#include "sim/robot_stream_error.hpp"
#include "sim/scenario.hpp"

namespace lscan::sim {
namespace {

Eigen::Isometry3d someFlangePose() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rotationFromVector(Eigen::Vector3d(2.9, -0.4, 0.2));
  T.translation() = Eigen::Vector3d(-120.0, -480.0, 410.0);
  return T;
}

TEST(RobotStreamError, NoiseFreeReportsTheTruePose) {
  const RobotStreamError e(defaultScenario().scan, 7, false);
  const Eigen::Isometry3d T = someFlangePose();
  EXPECT_TRUE(e.reported(T, 123'456'789, 5).isApprox(T, 0.0));
}

TEST(RobotStreamError, DriftAndJitterHaveTheStatedSizes) {
  ScanSpec scan = defaultScenario().scan;
  const Eigen::Isometry3d T = someFlangePose();
  // Jitter alone: per-axis sample standard deviation of the translation and rotation errors.
  scan.robot_drift_mm = 0.0;
  scan.robot_drift_deg = 0.0;
  const RobotStreamError jitter_only(scan, 3, true);
  const int n = 20000;
  Eigen::Vector3d sum_sq_mm = Eigen::Vector3d::Zero(), sum_sq_rad = Eigen::Vector3d::Zero();
  for (int j = 0; j < n; ++j) {
    const Eigen::Isometry3d R = jitter_only.reported(T, j * 8'000'000LL, j);
    sum_sq_mm += (R.translation() - T.translation()).cwiseAbs2();
    sum_sq_rad += rotationVector(R.linear() * T.linear().transpose()).cwiseAbs2();
  }
  for (int a = 0; a < 3; ++a) {
    // 20000 samples: the sample sigma is within 3 % of the true one (its relative sd is 0.5 %).
    EXPECT_NEAR(std::sqrt(sum_sq_mm[a] / n), scan.robot_jitter_mm, 0.03 * scan.robot_jitter_mm);
    EXPECT_NEAR(std::sqrt(sum_sq_rad[a] / n), degToRad(scan.robot_jitter_deg),
                0.03 * degToRad(scan.robot_jitter_deg));
  }
  // Drift alone: bounded by its amplitude, reaches it, and is slow (8 ms apart it barely moves).
  scan = defaultScenario().scan;
  scan.robot_jitter_mm = 0.0;
  scan.robot_jitter_deg = 0.0;
  const RobotStreamError drift_only(scan, 3, true);
  double max_mm = 0.0, max_step_mm = 0.0;
  Eigen::Vector3d previous = T.translation();
  for (int j = 0; j < 2000; ++j) {  // 16 s: several periods of 2.8-5.2 s
    const Eigen::Vector3d p = drift_only.reported(T, j * 8'000'000LL, j).translation();
    max_mm = std::max(max_mm, (p - T.translation()).cwiseAbs().maxCoeff());
    if (j > 0) max_step_mm = std::max(max_step_mm, (p - previous).cwiseAbs().maxCoeff());
    previous = p;
  }
  EXPECT_LE(max_mm, scan.robot_drift_mm * (1 + 1e-12));
  EXPECT_GT(max_mm, 0.99 * scan.robot_drift_mm);
  // d/dt of A sin(w t) is at most A w, w <= 2 pi / (0.7 * period).
  const double w_max = 6.283185307179586 / (0.7 * scan.robot_drift_period_s);
  EXPECT_LE(max_step_mm, scan.robot_drift_mm * w_max * 0.008 * (1 + 1e-9));
}

TEST(RobotStreamError, EachSampleFollowsFromSeedAndIndexInAnyOrder) {
  const RobotStreamError e(defaultScenario().scan, 11, true);
  const Eigen::Isometry3d T = someFlangePose();
  std::vector<Eigen::Isometry3d> forward, backward(50);
  for (int j = 0; j < 50; ++j) forward.push_back(e.reported(T, j * 8'000'000LL, j));
  for (int j = 49; j >= 0; --j) backward[j] = e.reported(T, j * 8'000'000LL, j);
  for (int j = 0; j < 50; ++j) EXPECT_TRUE(forward[j].isApprox(backward[j], 0.0)) << j;
  const RobotStreamError other(defaultScenario().scan, 12, true);
  EXPECT_FALSE(other.reported(T, 0, 0).isApprox(e.reported(T, 0, 0), 1e-12));
}

TEST(RobotStreamError, TheLiveCellReportsWithTheSameModel) {
  const Scenario s = defaultScenario();
  LiveCellSpec spec;
  spec.part_count = 1;
  const LiveCell cell(s, spec, 4);
  ASSERT_TRUE(cell.valid()) << cell.reason();
  double max_mm = 0.0;
  for (std::int64_t j = 0; j < 300; ++j) {
    const calib::RobotSample r = cell.robotSample(j);
    const Eigen::Isometry3d T = cell.trueTBaseEnd(r.t_ns + cell.robotClockOffsetNs());
    max_mm = std::max(max_mm, (r.T_base_end.translation() - T.translation()).cwiseAbs().maxCoeff());
  }
  // Drift plus jitter: above the jitter alone, below drift + 6 sigma of jitter.
  EXPECT_GT(max_mm, s.scan.robot_jitter_mm);
  EXPECT_LT(max_mm, s.scan.robot_drift_mm + 6 * s.scan.robot_jitter_mm);
}

}  // namespace
}  // namespace lscan::sim
