// Every fault of the robot stream, caused on purpose on loopback: connection refused (then the
// controller comes up), lost (then back), a stall, time going backwards, malformed packages and
// lines, a refused protocol version and an unknown output. The link counts each one, never
// crashes, and delivers only real samples, in strictly increasing time.
#include "apps/line/robot_link.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <functional>
#include <mutex>
#include <thread>
#include <vector>

#include "apps/line/line_stream.hpp"
#include "apps/line/rtde_client.hpp"
#include "loopback.hpp"
#include "sim/line_stream_server.hpp"
#include "sim/rtde_server.hpp"

namespace lscan::apps {
namespace {

/// A 125 Hz controller moving along x at 1 mm per sample, scan id in register 0.
sim::RtdeStateSource rampSource() {
  return [](std::int64_t j, sim::RtdeRobotState& s) {
    s.t_robot_ns = j * 8'000'000;
    s.T_base_tcp.translation() = Eigen::Vector3d(static_cast<double>(j), 0, 0);
    s.output_int_registers[0] = static_cast<std::int32_t>(j / 100);
    return true;
  };
}

RtdeOptions rampClient(int port) {
  RtdeOptions o;
  o.port = port;
  o.scan_signal = RtdeScanSignal::kIntRegister;
  o.scan_index = 0;
  return o;
}

bool waitFor(const std::function<bool()>& condition, int ms = 5000) {
  for (int i = 0; i < ms / 5; ++i) {
    if (condition()) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(5));
  }
  return condition();
}

/// Collects log lines (called on the link's thread).
struct LogLines {
  std::mutex mutex;
  std::vector<std::string> lines;
  RobotLink::Log sink() {
    return [this](const std::string& l) {
      std::lock_guard lock(mutex);
      lines.push_back(l);
    };
  }
  bool has(const std::string& text) {
    std::lock_guard lock(mutex);
    for (const std::string& l : lines) {
      if (l.find(text) != std::string::npos) return true;
    }
    return false;
  }
};

/// Reads `n` samples and checks that robot and host times strictly increase.
void readIncreasing(RobotLink& link, int n, std::int64_t& last_robot, std::int64_t& last_host) {
  for (int i = 0; i < n; ++i) {
    LinkedRobotSample s;
    ASSERT_TRUE(link.next(s, 5000)) << robotLinkStatsLine(link.describe(), link.stats());
    EXPECT_GT(s.t_robot_ns, last_robot);
    EXPECT_GT(s.sample.t_ns, last_host);
    // A ramp sample's pose says which sample it is: never a guessed one.
    EXPECT_NEAR(s.sample.T_base_end.translation().x(),
                static_cast<double>(s.t_robot_ns / 8'000'000 - 125'000), 1e-9);
    last_robot = s.t_robot_ns;
    last_host = s.sample.t_ns;
  }
}

RobotLinkOptions fastRetry() {
  RobotLinkOptions o;
  o.backoff_initial_ms = 20;
  o.backoff_max_ms = 200;
  o.connect_timeout_ms = 1000;
  return o;
}

TEST(RobotLink, ConnectionRefusedIsRetriedUntilTheControllerComesUp) {
  const int port = test::freeLoopbackPort();
  LogLines log;
  RobotLink link(std::make_unique<RtdeClient>(rampClient(port)), fastRetry(), log.sink());
  ASSERT_TRUE(waitFor([&] { return link.stats().connect_failures >= 3; }));
  EXPECT_EQ(link.stats().samples, 0);
  EXPECT_TRUE(log.has("cannot connect"));
  EXPECT_TRUE(log.has("retrying in"));
  EXPECT_NE(link.stats().last_error.find("refused"), std::string::npos) << link.stats().last_error;
  // Back-off doubles up to its maximum: a few attempts per second, not a busy loop.
  std::this_thread::sleep_for(std::chrono::milliseconds(600));
  EXPECT_LT(link.stats().connect_failures, 12);

  sim::RtdeServerOptions so;
  so.port = port;
  so.uptime0_s = 1000.0;
  sim::RtdeServer server(rampSource(), so);
  std::int64_t last_robot = 0, last_host = 0;
  readIncreasing(link, 20, last_robot, last_host);
  EXPECT_EQ(link.stats().connects, 1);
  EXPECT_EQ(link.stats().state, LinkState::kConnected);
}

TEST(RobotLink, LostConnectionReconnectsAndGoesOnInOrder) {
  sim::RtdeServer server(rampSource());
  LogLines log;
  RobotLink link(std::make_unique<RtdeClient>(rampClient(server.port())), fastRetry(), log.sink());
  std::int64_t last_robot = 0, last_host = 0;
  readIncreasing(link, 20, last_robot, last_host);
  server.dropClient();
  ASSERT_TRUE(waitFor([&] { return link.stats().lost == 1; }));
  readIncreasing(link, 20, last_robot, last_host);
  const RobotLinkStats s = link.stats();
  EXPECT_EQ(s.connects, 2);
  EXPECT_EQ(s.lost, 1);
  EXPECT_EQ(s.clock_restarts, 0);
  EXPECT_EQ(server.clients(), 2);
  EXPECT_TRUE(log.has("connection lost"));
}

TEST(RobotLink, StallIsWarnedAndCountedOnce) {
  sim::RtdeServer server(rampSource());
  LogLines log;
  RobotLinkOptions o = fastRetry();
  o.stall_ms = 100;
  RobotLink link(std::make_unique<RtdeClient>(rampClient(server.port())), o, log.sink());
  std::int64_t last_robot = 0, last_host = 0;
  readIncreasing(link, 10, last_robot, last_host);
  server.stallFor(400);
  ASSERT_TRUE(waitFor([&] { return link.stats().stalls == 1; }));
  readIncreasing(link, 60, last_robot, last_host);  // after the stall
  EXPECT_EQ(link.stats().stalls, 1);
  EXPECT_EQ(link.stats().lost, 0);
  EXPECT_TRUE(log.has("stalled: no sample for 100 ms"));
  EXPECT_TRUE(log.has("stream resumed"));
}

TEST(RobotLink, TimeGoingBackwardsIsDroppedAndCounted) {
  sim::RtdeServer server(rampSource());
  LogLines log;
  RobotLink link(std::make_unique<RtdeClient>(rampClient(server.port())), fastRetry(), log.sink());
  std::int64_t last_robot = 0, last_host = 0;
  readIncreasing(link, 10, last_robot, last_host);
  server.sendBackwardsOnce();
  ASSERT_TRUE(waitFor([&] { return link.stats().backwards == 1; }));
  readIncreasing(link, 20, last_robot, last_host);
  EXPECT_EQ(link.stats().backwards, 1);
  EXPECT_TRUE(log.has("time going backwards"));
}

/// Reads `n` samples; each one's host time must be the moment it was sent, i.e. its arrival less
/// the loopback's delay (at most `tolerance_ms`: a loaded machine schedules late), whatever the
/// robot's clock says. The largest difference seen (ms).
double readOnHostTime(RobotLink& link, int n, double tolerance_ms, std::int64_t& last_host) {
  double worst_ms = 0.0;
  for (int i = 0; i < n; ++i) {
    LinkedRobotSample s;
    EXPECT_TRUE(link.next(s, 5000)) << robotLinkStatsLine(link.describe(), link.stats());
    const double ms = static_cast<double>(s.arrival_ns - s.sample.t_ns) * 1e-6;
    EXPECT_LT(std::abs(ms), tolerance_ms) << "sample " << i;
    EXPECT_GT(s.sample.t_ns, last_host);
    last_host = s.sample.t_ns;
    worst_ms = std::max(worst_ms, std::abs(ms));
  }
  return worst_ms;
}

TEST(RobotLink, AClockJumpingForwardOrBackIsCountedAndTheHostTimesStayRight) {
  sim::RtdeServer server(rampSource());
  LogLines log;
  RobotLink link(std::make_unique<RtdeClient>(rampClient(server.port())), fastRetry(), log.sink());
  // 11 s of samples: the fit has passed its offset-only start and fits drift (10 s and more).
  std::int64_t last_host = 0;
  readOnHostTime(link, 11 * 125, 250.0, last_host);
  server.jumpClockBy(1500);
  const double forward_ms = readOnHostTime(link, 250, 250.0, last_host);
  server.jumpClockBy(-3000);  // back behind where it was before the first jump
  const double back_ms = readOnHostTime(link, 250, 250.0, last_host);
  const RobotLinkStats s = link.stats();
  EXPECT_EQ(s.clock_jumps, 2);
  EXPECT_EQ(s.backwards, 1);  // the first sample after the step back, out of order on its own
  EXPECT_EQ(s.lost, 0);
  EXPECT_TRUE(log.has("the robot's clock jumped by +1.5 s (jump 1)"));
  EXPECT_TRUE(log.has("the robot's clock jumped by -3.0 s (jump 2)"));
  std::printf(
      "[ robot ] after a clock jump of +1.5 s: host times within %.2f ms of arrival; "
      "after -3 s: %.2f ms\n",
      forward_ms, back_ms);
}

TEST(RobotLink, TheLineStreamEmulatorOverTcpAndUdpInEveryPoseFormatAndUnit) {
  // sim/line_stream_server writes the documented lines from calib's pose fields; lscan's reader
  // (apps/line/line_stream) must give back every sample: its time, its pose and its scan id.
  struct Case {
    bool udp;
    PoseFormat format;
    LengthUnit unit;
  };
  for (const Case c : {Case{false, PoseFormat::kAxisAngle, LengthUnit::kMillimetre},
                       Case{true, PoseFormat::kQuaternionWxyz, LengthUnit::kMetre},
                       Case{false, PoseFormat::kEulerZyxDeg, LengthUnit::kMetre},
                       Case{true, PoseFormat::kMatrix, LengthUnit::kMillimetre}}) {
    SCOPED_TRACE(std::string(c.udp ? "udp " : "tcp ") + std::string(toString(c.format)));
    const auto sample = [](std::int64_t j, sim::LineRobotSample& s) {
      s.t_robot_ns = 5'000'000'000 + j * 8'000'000;
      s.T_base_end = Eigen::Translation3d(400.0 + 0.5 * static_cast<double>(j), -20.0, 600.0) *
                     Eigen::AngleAxisd(0.3 + 0.001 * static_cast<double>(j),
                                       Eigen::Vector3d(1, 2, 3).normalized());
      s.scan_id = static_cast<std::int32_t>(j / 50);
      return true;
    };
    sim::LineStreamServerOptions so;
    so.udp = c.udp;
    so.port = c.udp ? test::freeLoopbackPort(SOCK_DGRAM) : 0;
    so.pose_format = c.format;
    so.unit = c.unit;
    LineStreamOptions lo;
    lo.transport = c.udp ? LineTransport::kUdp : LineTransport::kTcp;
    lo.format.pose_format = c.format;
    lo.format.unit = c.unit;
    // UDP: lscan binds first (a datagram before that is lost, as on a real network).
    std::unique_ptr<RobotLink> link;
    if (c.udp) {
      lo.port = so.port;
      link = std::make_unique<RobotLink>(std::make_unique<LineStreamClient>(lo), fastRetry());
      ASSERT_TRUE(waitFor([&] { return link->stats().state == LinkState::kConnected; }));
    }
    sim::LineStreamServer server(sample, so);
    if (!c.udp) {
      lo.port = server.port();
      link = std::make_unique<RobotLink>(std::make_unique<LineStreamClient>(lo), fastRetry());
    }
    std::int64_t last_robot = 0;
    for (int i = 0; i < 120; ++i) {
      LinkedRobotSample got;
      ASSERT_TRUE(link->next(got, 5000)) << robotLinkStatsLine(link->describe(), link->stats());
      ASSERT_GT(got.t_robot_ns, last_robot);
      last_robot = got.t_robot_ns;
      const std::int64_t j = (got.t_robot_ns - 5'000'000'000) / 8'000'000;
      sim::LineRobotSample want;
      sample(j, want);
      EXPECT_EQ(got.t_robot_ns, want.t_robot_ns);
      EXPECT_EQ(got.sample.scan_id, want.scan_id);
      // 12 significant digits in the line: ~1e-9 mm at 600 mm; metres lose 3 of them.
      EXPECT_LT((got.sample.T_base_end.translation() - want.T_base_end.translation()).norm(), 1e-6);
      EXPECT_LT(
          Eigen::AngleAxisd(got.sample.T_base_end.linear().transpose() * want.T_base_end.linear())
              .angle(),
          1e-9);
    }
    const RobotLinkStats st = link->stats();
    EXPECT_EQ(st.malformed, 0);
    EXPECT_EQ(st.backwards, 0);
    EXPECT_EQ(st.clock_jumps, 0);
    if (!c.udp) {
      EXPECT_EQ(server.clients(), 1);
    }
    // The server counts a line after sending it: the count may trail the client by one.
    EXPECT_TRUE(waitFor([&] { return server.linesSent() >= 120; })) << server.linesSent();
  }
}

TEST(RobotLink, MalformedPackageIsCountedAndTheStreamGoesOn) {
  sim::RtdeServer server(rampSource());
  LogLines log;
  RobotLink link(std::make_unique<RtdeClient>(rampClient(server.port())), fastRetry(), log.sink());
  std::int64_t last_robot = 0, last_host = 0;
  readIncreasing(link, 10, last_robot, last_host);
  server.sendMalformedOnce();
  ASSERT_TRUE(waitFor([&] { return link.stats().malformed == 1; }));
  readIncreasing(link, 20, last_robot, last_host);
  EXPECT_EQ(link.stats().lost, 0);
  EXPECT_TRUE(log.has("a data package of 60 bytes (expected 61)"));
}

TEST(RobotLink, RefusedProtocolVersionAndUnknownOutputAreClearErrors) {
  {
    sim::RtdeServerOptions so;
    so.accept_protocol_version_2 = false;
    sim::RtdeServer server(rampSource(), so);
    RobotLink link(std::make_unique<RtdeClient>(rampClient(server.port())), fastRetry());
    ASSERT_TRUE(waitFor([&] { return link.stats().connect_failures >= 2; }));
    EXPECT_NE(link.stats().last_error.find("protocol version 2"), std::string::npos);
    EXPECT_EQ(link.stats().samples, 0);
  }
  {
    sim::RtdeServer server(rampSource());
    RtdeOptions o = rampClient(server.port());
    o.scan_index = 60;  // the controller has 48 int output registers
    RobotLink link(std::make_unique<RtdeClient>(o), fastRetry());
    ASSERT_TRUE(waitFor([&] { return link.stats().connect_failures >= 2; }));
    EXPECT_NE(link.stats().last_error.find("no output 'output_int_register_60'"), std::string::npos)
        << link.stats().last_error;
  }
}

std::string rampLine(std::int64_t j, const LineStreamFormat& f) {
  DeviceRobotSample s;
  s.t_robot_ns = (125'000 + j) * 8'000'000;
  s.T_base_end.translation() = Eigen::Vector3d(static_cast<double>(j), 0, 0);
  s.scan_id = static_cast<std::int32_t>(j / 100);
  return formatRobotLine(s, f) + "\n";
}

TEST(RobotLink, LineStreamOverTcpCountsMalformedAndBackwardsLinesAndReconnects) {
  test::LineServer server;
  LineStreamOptions o;
  o.port = server.port();
  LogLines log;
  RobotLink link(std::make_unique<LineStreamClient>(o), fastRetry(), log.sink());
  ASSERT_TRUE(server.waitForClient());
  server.send("t_ns,x,y,z,rx,ry,rz,scan_id\n# from the controller\n");
  for (int j = 0; j < 10; ++j) server.send(rampLine(j, o.format));
  server.send("1000000000000,1,2,3\n");             // too few fields
  server.send("1000080000000,1,2,3,0,0,oops,0\n");  // not a number
  server.send(rampLine(5, o.format));               // back in time
  // A line split over two writes.
  const std::string split = rampLine(10, o.format);
  server.send(split.substr(0, 7));
  std::this_thread::sleep_for(std::chrono::milliseconds(30));
  server.send(split.substr(7));
  std::int64_t last_robot = 0, last_host = 0;
  readIncreasing(link, 11, last_robot, last_host);
  ASSERT_TRUE(waitFor([&] { return link.stats().backwards == 1; }));
  RobotLinkStats s = link.stats();
  EXPECT_EQ(s.malformed, 2);
  EXPECT_EQ(s.samples, 11);
  EXPECT_TRUE(log.has("line 13 '1000000000000,1,2,3': 4 fields (expected 8"));
  EXPECT_TRUE(log.has("column rz 'oops' is not a number"));
  // The controller closes the socket; the link reconnects and goes on.
  server.dropClient();
  ASSERT_TRUE(server.waitForClient(2));
  for (int j = 11; j < 20; ++j) server.send(rampLine(j, o.format));
  readIncreasing(link, 9, last_robot, last_host);
  s = link.stats();
  EXPECT_EQ(s.lost, 1);
  EXPECT_EQ(s.connects, 2);
}

TEST(RobotLink, LineStreamOverUdpTakesDatagramsOfOneOrMoreLines) {
  const int port = test::freeLoopbackPort(SOCK_DGRAM);
  LineStreamOptions o;
  o.transport = LineTransport::kUdp;
  o.port = port;
  o.format = {PoseFormat::kQuaternionWxyz, LengthUnit::kMetre, true};
  RobotLink link(std::make_unique<LineStreamClient>(o), fastRetry());
  ASSERT_TRUE(waitFor([&] { return link.stats().connects == 1; }));
  std::string two;
  for (int j = 0; j < 30; j += 3) {
    test::sendUdp(port, rampLine(j, o.format));  // one line with its newline
    std::string line = rampLine(j + 1, o.format);
    line.pop_back();
    test::sendUdp(port, line);                                               // one without
    test::sendUdp(port, rampLine(j + 2, o.format).substr(0) + "garbage\n");  // two lines, one bad
  }
  std::int64_t last_robot = 0;
  // Metres on the wire: the ramp's x in mm is j, so the line carried j/1000 m.
  for (int i = 0; i < 30; ++i) {
    LinkedRobotSample s;
    ASSERT_TRUE(link.next(s, 5000)) << robotLinkStatsLine(link.describe(), link.stats());
    EXPECT_GT(s.t_robot_ns, last_robot);
    EXPECT_NEAR(s.sample.T_base_end.translation().x(),
                static_cast<double>(s.t_robot_ns / 8'000'000 - 125'000), 1e-9);
    last_robot = s.t_robot_ns;
  }
  // The bad line after the last sample is read just after it.
  EXPECT_TRUE(waitFor([&] { return link.stats().malformed == 10; }))
      << link.stats().malformed;
}

}  // namespace
}  // namespace lscan::apps
