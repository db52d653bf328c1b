// UR RTDE (protocol version 2) on loopback: lscan's client against the emulator in sim/, which
// streams the twin cell's UR5 poses through a TCP offset and its scan signal in real time.
#include <gtest/gtest.h>

#include <chrono>
#include <map>
#include <thread>

#include "apps/line/robot_link.hpp"
#include "apps/line/rtde_client.hpp"
#include "calib/pose.hpp"
#include "sim/live_cell.hpp"
#include "sim/rtde_server.hpp"
#include "sim/scenario.hpp"

namespace lscan::apps {
namespace {

Eigen::Isometry3d tcpOffset() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = rotationFromVector(Eigen::Vector3d(degToRad(30.0), 0.0, degToRad(-10.0)));
  T.translation() = Eigen::Vector3d(5.0, -12.0, 140.0);
  return T;
}

TEST(Rtde, TwinPosesAndScanSignalArriveExactlyOnTheHostClock) {
  sim::LiveCellSpec spec;
  spec.exchange_s = 0.3;
  const sim::LiveCell cell(sim::defaultScenario(), spec, 5);
  ASSERT_TRUE(cell.valid()) << cell.reason();
  // The twin's samples by their time stamp.
  std::map<std::int64_t, calib::RobotSample> truth;
  for (std::int64_t j = 0; j < 1000; ++j) {
    const calib::RobotSample s = cell.robotSample(j);
    truth[s.t_ns] = s;
  }
  sim::RtdeServerOptions server_options;
  server_options.uptime0_s = 4321.0;
  sim::RtdeServer server(sim::twinRtdeSource(cell, tcpOffset(), 3, 7), server_options);

  RtdeOptions o;
  o.port = server.port();
  o.scan_signal = RtdeScanSignal::kIntRegister;
  o.scan_index = 7;
  o.T_end_tcp = tcpOffset();
  auto client = std::make_unique<RtdeClient>(o);
  RtdeClient* rtde = client.get();
  RobotLink link(std::move(client), RobotLinkOptions{});

  int received = 0, in_scan = 0;
  std::int64_t last_host = 0;
  double worst_mm = 0.0, worst_rad = 0.0;
  while (received < 150) {
    LinkedRobotSample s;
    ASSERT_TRUE(link.next(s, 3000)) << robotLinkStatsLine(link.describe(), link.stats());
    const std::int64_t t_twin = s.t_robot_ns - 4'321'000'000'000;
    auto it = truth.lower_bound(t_twin - 2);
    ASSERT_TRUE(it != truth.end() && std::llabs(it->first - t_twin) <= 2) << t_twin;
    const calib::RobotSample& want = it->second;
    worst_mm = std::max(worst_mm, (s.sample.T_base_end.translation() -
                                   want.T_base_end.translation()).norm());
    worst_rad = std::max(worst_rad, rotationAngle(s.sample.T_base_end.linear().transpose() *
                                                  want.T_base_end.linear()));
    EXPECT_EQ(s.sample.scan_id, want.scan_id);
    in_scan += s.sample.scan_id != 0;
    // On the host's steady clock: increasing, and never after the sample arrived.
    EXPECT_GT(s.sample.t_ns, last_host);
    EXPECT_LE(s.sample.t_ns, s.arrival_ns + 1000);
    last_host = s.sample.t_ns;
    ++received;
  }
  EXPECT_LT(worst_mm, 1e-9);
  EXPECT_LT(worst_rad, 1e-12);
  EXPECT_GT(in_scan, 0);  // the first sweep starts 0.3 s into the cell
  EXPECT_EQ(rtde->controllerVersion(), "5.11.0.0");
  const RobotLinkStats st = link.stats();
  EXPECT_EQ(st.state, LinkState::kConnected);
  EXPECT_EQ(st.connects, 1);
  EXPECT_EQ(st.malformed + st.backwards + st.lost + st.connect_failures, 0);
  EXPECT_LT(std::abs(st.drift_ppm), 2000.0);  // one machine's clock on both sides
}

TEST(Rtde, OutputFrequencyBelowTheControllerRateSubsamples) {
  // A 500 Hz controller, a client asking for 125 Hz: every fourth sample.
  sim::RtdeServer server([](std::int64_t j, sim::RtdeRobotState& s) {
    s.t_robot_ns = j * 2'000'000;
    s.T_base_tcp.translation() = Eigen::Vector3d(static_cast<double>(j), 0, 0);
    return true;
  });
  RtdeOptions o;
  o.port = server.port();
  o.output_frequency_hz = 125.0;
  RobotLink link(std::make_unique<RtdeClient>(o), RobotLinkOptions{});
  LinkedRobotSample a, b;
  ASSERT_TRUE(link.next(a, 3000));
  for (int i = 0; i < 20; ++i) {
    ASSERT_TRUE(link.next(b, 3000));
    EXPECT_EQ(b.t_robot_ns - a.t_robot_ns, 8'000'000);
    EXPECT_NEAR(b.sample.T_base_end.translation().x() - a.sample.T_base_end.translation().x(),
                4.0, 1e-9);
    a = b;
  }
}

TEST(Rtde, DigitalOutputBitNumbersTheSweepsByTheirRisingEdges) {
  // Bit 5 high for samples 10..29 of every 50, other bits toggling noise.
  sim::RtdeServer server([](std::int64_t j, sim::RtdeRobotState& s) {
    s.t_robot_ns = j * 2'000'000;
    const bool high = j % 50 >= 10 && j % 50 < 30;
    s.digital_output_bits = (high ? (1ULL << 5) : 0) | ((j & 1) ? 1ULL : 0) | (1ULL << 6);
    return true;
  });
  RtdeOptions o;
  o.port = server.port();
  o.output_frequency_hz = 500.0;
  o.scan_signal = RtdeScanSignal::kDigitalOutputBit;
  o.scan_index = 5;
  RobotLink link(std::make_unique<RtdeClient>(o), RobotLinkOptions{});
  std::int32_t last_id = 0, sweeps = 0;
  bool was_high = false;
  for (int i = 0; i < 260; ++i) {
    LinkedRobotSample s;
    ASSERT_TRUE(link.next(s, 3000));
    const std::int64_t j = s.t_robot_ns / 2'000'000 - 500'000;  // uptime0 1000 s
    const bool high = j % 50 >= 10 && j % 50 < 30;
    EXPECT_EQ(s.sample.scan_id != 0, high) << j;
    if (high && !was_high) {
      ++sweeps;
      EXPECT_EQ(s.sample.scan_id, last_id + 1);
      last_id = s.sample.scan_id;
    }
    if (high) {
      EXPECT_EQ(s.sample.scan_id, last_id);
    }
    was_high = high;
  }
  EXPECT_GE(sweeps, 4);
}

TEST(Rtde, ConfiguredVariablesAreSetUpAfterLscansOwnAndSkipped) {
  // robot.variables: two more outputs the emulator knows (UINT64 and INT32) after the three lscan
  // reads; the packages grow by their 12 bytes and the samples are the twin's, exactly.
  sim::LiveCellSpec spec;
  spec.exchange_s = 0.3;
  const sim::LiveCell cell(sim::defaultScenario(), spec, 5);
  std::map<std::int64_t, calib::RobotSample> truth;
  for (std::int64_t j = 0; j < 400; ++j) {
    const calib::RobotSample s = cell.robotSample(j);
    truth[s.t_ns] = s;
  }
  sim::RtdeServerOptions server_options;
  server_options.uptime0_s = 100.0;
  sim::RtdeServer server(sim::twinRtdeSource(cell, Eigen::Isometry3d::Identity(), 3, 7),
                         server_options);
  RtdeOptions o;
  o.port = server.port();
  o.scan_signal = RtdeScanSignal::kIntRegister;
  o.scan_index = 7;
  o.variables = {"actual_digital_output_bits", "output_int_register_2"};
  EXPECT_EQ(rtdeOutputVariables(o),
            (std::vector<std::string>{"timestamp", "actual_TCP_pose", "output_int_register_7",
                                      "actual_digital_output_bits", "output_int_register_2"}));
  RobotLink link(std::make_unique<RtdeClient>(o), RobotLinkOptions{});
  int in_scan = 0;
  for (int i = 0; i < 100; ++i) {
    LinkedRobotSample s;
    ASSERT_TRUE(link.next(s, 3000)) << robotLinkStatsLine(link.describe(), link.stats());
    const std::int64_t t_twin = s.t_robot_ns - 100'000'000'000;
    auto it = truth.lower_bound(t_twin - 2);
    ASSERT_TRUE(it != truth.end() && std::llabs(it->first - t_twin) <= 2) << t_twin;
    EXPECT_LT((s.sample.T_base_end.translation() - it->second.T_base_end.translation()).norm(),
              1e-9);
    EXPECT_EQ(s.sample.scan_id, it->second.scan_id);
    in_scan += s.sample.scan_id != 0;
  }
  EXPECT_GT(in_scan, 0);
  EXPECT_EQ(link.stats().malformed, 0);
}

TEST(Rtde, AVariableTheControllerDoesNotKnowIsAClearError) {
  sim::RtdeServer server([](std::int64_t j, sim::RtdeRobotState& s) {
    s.t_robot_ns = j * 8'000'000;
    return true;
  });
  RtdeOptions o;
  o.port = server.port();
  o.variables = {"output_int_register_1", "actual_q_typo"};
  RtdeClient client(o);
  try {
    client.open(3000);
    FAIL() << "set up an output the controller does not know";
  } catch (const ProtocolError& e) {
    EXPECT_NE(std::string(e.what()).find("the controller has no output 'actual_q_typo'"),
              std::string::npos)
        << e.what();
  }
  client.close();
}

}  // namespace
}  // namespace lscan::apps
