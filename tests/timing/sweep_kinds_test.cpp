// The twin's sweep kinds and hidden clock offsets (sim/scan_generator.hpp): the travel of each
// kind, and a recording whose robot.csv follows a true offset that sequence.yaml does not know.
#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "calib/scan_recording.hpp"
#include "sim/scan_generator.hpp"
#include "sim/scenario.hpp"
#include "support/temp_dir.hpp"

namespace lscan::sim {
namespace {

TEST(SweepKinds, TravelOfEachKind) {
  const double v = 50.0, L = 100.0;
  // Straight: constant speed.
  EXPECT_DOUBLE_EQ(sweepTravelMm(SweepKind::kStraight, v, L, 1.0), 50.0);
  EXPECT_DOUBLE_EQ(sweepDurationS(SweepKind::kStraight, v, L), 2.0);
  // Ramp: 0.5 v at the start, 1.5 v at the end, the whole length in L / v.
  const double T = sweepDurationS(SweepKind::kRamp, v, L);
  EXPECT_DOUBLE_EQ(T, 2.0);
  EXPECT_NEAR(sweepTravelMm(SweepKind::kRamp, v, L, T), L, 1e-9);
  const double h = 1e-6;
  const auto speed = [&](SweepKind k, double t) {
    return (sweepTravelMm(k, v, L, t + h) - sweepTravelMm(k, v, L, t - h)) / (2 * h);
  };
  EXPECT_NEAR(speed(SweepKind::kRamp, 0.0), 0.5 * v, 1e-3);
  EXPECT_NEAR(speed(SweepKind::kRamp, T), 1.5 * v, 1e-3);
  // Back and forth: forward L at v, a turn (v^2 / 2a beyond L), back to the start at -v.
  const double turn = 2.0 * v / kTurnAccelerationMmS2;
  const double D = sweepDurationS(SweepKind::kBackAndForth, v, L);
  EXPECT_NEAR(D, 2.0 * L / v + turn, 1e-12);
  EXPECT_NEAR(sweepTravelMm(SweepKind::kBackAndForth, v, L, D), 0.0, 1e-9);
  EXPECT_NEAR(sweepTravelMm(SweepKind::kBackAndForth, v, L, L / v + 0.5 * turn),
              L + v * v / (2.0 * kTurnAccelerationMmS2), 1e-9);
  EXPECT_NEAR(speed(SweepKind::kBackAndForth, 0.5), v, 1e-3);
  EXPECT_NEAR(speed(SweepKind::kBackAndForth, L / v + 0.5 * turn), 0.0, 1e-3);
  EXPECT_NEAR(speed(SweepKind::kBackAndForth, D - 0.5), -v, 1e-3);
  // Continuous at the joints.
  for (double t : {L / v, L / v + turn}) {
    EXPECT_NEAR(sweepTravelMm(SweepKind::kBackAndForth, v, L, t - 1e-9),
                sweepTravelMm(SweepKind::kBackAndForth, v, L, t + 1e-9), 1e-6);
  }
  SweepKind k = SweepKind::kStraight;
  EXPECT_TRUE(parseSweepKind("back_and_forth", k));
  EXPECT_EQ(k, SweepKind::kBackAndForth);
  EXPECT_TRUE(parseSweepKind("ramp", k));
  EXPECT_EQ(k, SweepKind::kRamp);
  EXPECT_FALSE(parseSweepKind("zigzag", k));
}

TEST(SweepKinds, BackAndForthPlanCoversBothLegs) {
  const Scenario s = defaultScenario();
  const ScanPlan straight = planScan(s, s.scan, 1);
  const ScanPlan both = planScan(s, s.scan, 1, 0, {}, SweepKind::kBackAndForth);
  ASSERT_TRUE(both.valid) << both.reason;
  // Twice the frames, plus the turn's (0.2 s at 50 mm/s: about 19).
  EXPECT_NEAR(static_cast<double>(both.frame_t_ns.size()),
              2.0 * static_cast<double>(straight.frame_t_ns.size()) + 0.2 * 93.0, 3.0);
  // The last frame is back where the first was.
  const Eigen::Vector3d p0 = both.trueTBaseEnd(both.frame_t_ns.front(), s).translation();
  const Eigen::Vector3d p1 = both.trueTBaseEnd(both.frame_t_ns.back(), s).translation();
  EXPECT_LT((p0 - p1).norm(), s.scan.sweep_speed_mm_s / 93.0 + 1e-6);
}

TEST(SweepKinds, HiddenOffsetRecording) {
  Scenario s = defaultScenario();
  s.imaging.noise_free = true;
  ScanSpec spec = s.scan;
  spec.robot_clock_offset_ns = -8'000'000;  // the truth
  ScanOptions o;
  o.directory = test::freshTempPath("timing_hidden");
  o.max_frames = 6;
  o.sweep = SweepKind::kBackAndForth;
  o.offset_known = false;
  const ScanSummary sum = generateScanRecording(s, spec, o);
  ASSERT_TRUE(sum.valid) << sum.reason;
  const calib::ScanRecording rec = calib::readScanRecording(o.directory);
  EXPECT_EQ(rec.info.robot_clock_offset_ns, 0);  // sequence.yaml does not know it
  // A robot stamp is on the camera clock at stamp + true offset: the recorded pose is the true
  // one then, and a reader taking 0 is wrong by exactly the offset.
  const ScanPlan plan = planScan(s, spec, o.seed, o.max_frames, {}, SweepKind::kBackAndForth);
  for (const auto& r : rec.robot) {
    const Eigen::Vector3d truth = plan.trueTBaseEnd(r.t_ns + spec.robot_clock_offset_ns, s)
                                      .translation();
    EXPECT_LT((r.T_base_end.translation() - truth).norm(), 1e-6);
  }
  std::ifstream in(o.directory / "truth.yaml");
  std::stringstream text;
  text << in.rdbuf();
  const std::string t = text.str();
  const auto truth_at = t.find("\nrobot_clock_offset_ns:");
  ASSERT_NE(truth_at, std::string::npos);
  EXPECT_NE(t.substr(truth_at, 40).find("-8000000"), std::string::npos);
  const auto recorded_at = t.find("\nrecorded_robot_clock_offset_ns:");
  ASSERT_NE(recorded_at, std::string::npos);
  EXPECT_NE(t.substr(recorded_at, 40).find('0'), std::string::npos);
  EXPECT_NE(t.find("sweep: back_and_forth"), std::string::npos);
  std::filesystem::remove_all(o.directory);
}

}  // namespace
}  // namespace lscan::sim
