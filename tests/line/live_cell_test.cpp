// The live twin cell: its streams against its own truth. Noise-free robot samples are the true
// flange poses; the scan signal is on exactly during each part's sweep; the sweep moves the flange
// linearly at the scenario's speed; parts follow the seed and stay within the configured angle
// range and placement disc; the streams of a finite cell end.
#include "sim/live_cell.hpp"

#include <gtest/gtest.h>

#include <cmath>

#include "calib/pose.hpp"

namespace lscan::sim {
namespace {

LiveCellSpec shortCell() {
  LiveCellSpec spec;
  spec.exchange_s = 0.3;
  spec.part_count = 3;
  spec.angle_min_rad = degToRad(20.0);
  spec.angle_max_rad = degToRad(80.0);
  spec.placement_offset_mm = 4.0;
  return spec;
}

Scenario fastScenario(bool noise_free) {
  Scenario s = defaultScenario();
  s.scan.sweep_speed_mm_s = 100.0;
  s.imaging.noise_free = noise_free;
  return s;
}

TEST(LiveCell, ScanSignalIsOnDuringEachSweepOnly) {
  const LiveCell cell(fastScenario(true), shortCell(), 7);
  ASSERT_TRUE(cell.valid()) << cell.reason();
  const std::int64_t n = cell.robotSampleCount();
  ASSERT_GT(n, 0);
  int sweeps_seen[4] = {0, 0, 0, 0};
  std::int64_t previous_t = 0;
  for (std::int64_t j = 0; j < n; ++j) {
    const calib::RobotSample s = cell.robotSample(j);
    if (j > 0) {
      EXPECT_EQ(s.t_ns - previous_t, 8'000'000);
    }
    previous_t = s.t_ns;
    const std::int64_t t_cam = s.t_ns + cell.robotClockOffsetNs();
    int expected = 0;
    for (int id = 1; id <= 3; ++id) {
      const LivePart p = cell.part(id);
      if (t_cam >= p.sweep_start_ns && t_cam <= p.sweep_end_ns) expected = id;
    }
    ASSERT_EQ(s.scan_id, expected) << "sample " << j;
    if (expected > 0) ++sweeps_seen[expected];
    // Noise-free: the reported pose is the true one.
    const PoseDifference d = poseDifference(s.T_base_end, cell.trueTBaseEnd(t_cam));
    EXPECT_LT(d.translation_mm, 1e-9);
  }
  for (int id = 1; id <= 3; ++id) EXPECT_GT(sweeps_seen[id], 50) << "part " << id;
  // After the last part the robot rests and the signal stays off.
  EXPECT_EQ(cell.scanIdAt(cell.part(3).sweep_end_ns + 100'000'000), calib::kNoScan);
}

TEST(LiveCell, SweepMovesLinearlyAtTheScenarioSpeed) {
  const LiveCell cell(fastScenario(true), shortCell(), 7);
  ASSERT_TRUE(cell.valid());
  const LivePart p = cell.part(2);
  const std::int64_t a = p.sweep_start_ns + 100'000'000, b = a + 500'000'000;
  const Eigen::Vector3d da = (cell.trueTBaseEnd(b) * cell.scenario().T_end_cam).translation() -
                             (cell.trueTBaseEnd(a) * cell.scenario().T_end_cam).translation();
  EXPECT_NEAR(da.norm(), 50.0, 1e-6);  // 100 mm/s for 0.5 s
  // Between sweeps the robot comes back to the same start.
  const PoseDifference start = poseDifference(cell.trueTBaseEnd(cell.part(1).sweep_start_ns),
                                              cell.trueTBaseEnd(cell.part(3).sweep_start_ns));
  EXPECT_LT(start.translation_mm, 1e-9);
}

TEST(LiveCell, PartsFollowTheSeedWithinTheirRanges) {
  const LiveCellSpec spec = shortCell();
  const LiveCell a(fastScenario(false), spec, 11), b(fastScenario(false), spec, 11),
      c(fastScenario(false), spec, 12);
  bool differs = false;
  for (int id = 1; id <= 20; ++id) {
    const LivePart pa = a.part(id);
    EXPECT_TRUE(pa.T_base_object.isApprox(b.part(id).T_base_object, 0.0));
    differs = differs || !pa.T_base_object.isApprox(c.part(id).T_base_object, 1e-9);
    EXPECT_GE(pa.platform_angle_rad, spec.angle_min_rad);
    EXPECT_LT(pa.platform_angle_rad, spec.angle_max_rad);
    EXPECT_LE(pa.offset_platform_mm.norm(), spec.placement_offset_mm);
    // The object stands on the platform: its z axis is the base z axis, its origin on the top.
    EXPECT_NEAR(pa.T_base_object.linear()(2, 2), 1.0, 1e-12);
    EXPECT_NEAR(pa.T_base_object.translation().z(),
                a.scenario().platform.centre_base_mm.z(), 1e-9);
    EXPECT_NEAR(radToDeg(std::atan2(pa.T_base_object.linear()(1, 0),
                                    pa.T_base_object.linear()(0, 0))),
                radToDeg(std::remainder(pa.platform_angle_rad, 6.283185307179586)), 1e-9);
  }
  EXPECT_TRUE(differs);
}

TEST(LiveCell, FramesOnTheCameraClockAndTheStreamsEnd) {
  LiveCell cell(fastScenario(false), shortCell(), 3);
  ASSERT_TRUE(cell.valid());
  const std::int64_t frames = cell.frameCount();
  const double period_ns = 1e9 / 93.0;
  // Three cycles of exchange + sweep, plus a short tail.
  const double expected_s = static_cast<double>(cell.part(3).sweep_end_ns - cell.startNs()) * 1e-9;
  EXPECT_NEAR(static_cast<double>(frames) * period_ns * 1e-9, expected_s, 0.25);
  for (std::int64_t k = 1; k < frames; ++k) {
    const std::int64_t dt = cell.frameTimeNs(k) - cell.frameTimeNs(k - 1);
    ASSERT_GT(dt, period_ns - 200'000);  // jitter 20 us
    ASSERT_LT(dt, period_ns + 200'000);
  }
  // The last robot sample comes after the last frame (the end of the last sweep is seen).
  const calib::RobotSample last = cell.robotSample(cell.robotSampleCount() - 1);
  EXPECT_GT(last.t_ns + cell.robotClockOffsetNs(), cell.frameTimeNs(frames - 1));
  // A frame in the middle of a sweep shows the stripe; rendering is deterministic.
  const LivePart p = cell.part(1);
  const auto mid = static_cast<std::int64_t>(
      static_cast<double>((p.sweep_start_ns + p.sweep_end_ns) / 2 - cell.startNs()) / period_ns);
  GrayImage a, b;
  cell.renderFrame(mid, a);
  cell.renderFrame(mid, b);
  EXPECT_EQ(a.pixels, b.pixels);
  int bright = 0;
  for (std::uint8_t v : a.pixels) bright += v > 100;
  EXPECT_GT(bright, 500);
  // An endless cell has no frame count.
  LiveCellSpec endless = shortCell();
  endless.part_count = 0;
  EXPECT_EQ(LiveCell(fastScenario(false), endless, 3).frameCount(), -1);
}

}  // namespace
}  // namespace lscan::sim
