// The scan signal: which scan a frame belongs to, from the robot stream alone (both neighbouring
// samples must carry the id), the samples a part's trajectory needs, and the end of a sweep.
#include "apps/line/scan_signal.hpp"

#include <gtest/gtest.h>

#include <vector>

namespace lscan::apps {
namespace {

constexpr std::int64_t kOffset = 3'000;  // camera = robot + 3 us

/// Robot samples every 8 ms from t = 0 (robot clock) with the given ids; arrival = index.
ScanSignal makeSignal(const std::vector<std::int32_t>& ids) {
  ScanSignal s(kOffset);
  for (std::size_t i = 0; i < ids.size(); ++i) {
    calib::RobotSample sample;
    sample.t_ns = static_cast<std::int64_t>(i) * 8'000'000;
    sample.T_base_end.translation().x() = static_cast<double>(i);
    sample.scan_id = ids[i];
    s.add(sample, 1000 + static_cast<std::int64_t>(i));
  }
  return s;
}

std::int64_t camAt(double sample_index) {
  return static_cast<std::int64_t>(sample_index * 8'000'000) + kOffset;
}

TEST(ScanSignal, AFrameBelongsToAScanOnlyBetweenTwoSamplesOfIt) {
  //                        0  1  2  3  4  5  6  7  8  9
  const ScanSignal s = makeSignal({0, 0, 5, 5, 5, 0, 6, 6, 9, 9});
  EXPECT_EQ(s.scanAt(camAt(0.5)), calib::kNoScan);
  EXPECT_EQ(s.scanAt(camAt(1.5)), calib::kNoScan);  // 0 then 5: the sweep starts inside
  EXPECT_EQ(s.scanAt(camAt(2.0)), 5);               // exactly on a sample: it and the next
  EXPECT_EQ(s.scanAt(camAt(2.5)), 5);
  EXPECT_EQ(s.scanAt(camAt(3.99)), 5);
  EXPECT_EQ(s.scanAt(camAt(4.5)), calib::kNoScan);  // 5 then 0: ended inside
  EXPECT_EQ(s.scanAt(camAt(6.5)), 6);
  EXPECT_EQ(s.scanAt(camAt(7.5)), calib::kNoScan);  // 6 then 9: two scans back to back
  EXPECT_EQ(s.scanAt(camAt(8.5)), 9);
  EXPECT_EQ(s.scanAt(camAt(-1.0)), calib::kNoScan);  // before the stream
  EXPECT_EQ(s.scanAt(camAt(9.5)), calib::kNoScan);   // after its last sample: undecided = none
  // The offset moves robot stamps onto the camera clock.
  EXPECT_EQ(s.scanAt(2 * 8'000'000 + kOffset - 1), calib::kNoScan);
  EXPECT_EQ(s.scanAt(2 * 8'000'000 + kOffset), 5);
}

TEST(ScanSignal, CoverageAndEnd) {
  ScanSignal s = makeSignal({0, 1, 1});
  EXPECT_TRUE(s.covers(camAt(2.0)));
  EXPECT_FALSE(s.covers(camAt(2.0) + 1));
  s.end();
  EXPECT_TRUE(s.covers(camAt(100.0)));
  EXPECT_EQ(makeSignal({}).scanAt(0), calib::kNoScan);
}

TEST(ScanSignal, SamplesOfAScanWithTheirNeighboursAndItsEnd) {
  const ScanSignal s = makeSignal({0, 0, 5, 5, 5, 0, 6, 6});
  std::vector<calib::RobotSample> out;
  s.samplesOf(5, out);
  ASSERT_EQ(out.size(), 5u);  // samples 1..5
  EXPECT_EQ(out.front().T_base_end.translation().x(), 1.0);
  EXPECT_EQ(out.back().T_base_end.translation().x(), 5.0);
  EXPECT_EQ(s.endArrivalNs(5), 1005);  // sample 5 (id 0) said the sweep had ended
  s.samplesOf(6, out);
  ASSERT_EQ(out.size(), 3u);  // 5, 6, 7: no sample after the last yet
  EXPECT_EQ(s.endArrivalNs(6), -1);
  s.samplesOf(8, out);
  EXPECT_TRUE(out.empty());
}

TEST(ScanSignal, ForgettingKeepsTheSampleBeforeTheTime) {
  ScanSignal s = makeSignal({0, 0, 0, 0, 3, 3});
  s.forgetBefore(camAt(2.5));
  EXPECT_EQ(s.size(), 4u);  // samples 2..5
  EXPECT_EQ(s.scanAt(camAt(2.5)), calib::kNoScan);
  EXPECT_EQ(s.scanAt(camAt(4.5)), 3);
  s.forgetBefore(camAt(-5.0));
  EXPECT_EQ(s.size(), 4u);
}

}  // namespace
}  // namespace lscan::apps
