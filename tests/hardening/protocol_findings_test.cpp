// The readers of the cell's bytes and of the twin's verification truth, as their fuzz targets
// drive them (fuzz/fuzz_line_stream.cpp, fuzz_rtde_packages.cpp, fuzz_modbus_request.cpp,
// fuzz_verification_truth.cpp): the robot line parser, RTDE's package decoder without a socket,
// the Modbus server's request handling through a socket pair, and truth.yaml's matrices, whose
// shape is checked before OpenCV allocates them.
#include <gtest/gtest.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <bit>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>
#include <thread>
#include <vector>

#include "apps/line/line_stream.hpp"
#include "apps/line/modbus_server.hpp"
#include "apps/line/rtde_client.hpp"
#include "formats/format_test_util.hpp"
#include "hardening/hardening_util.hpp"
#include "pipeline/verification.hpp"

namespace lscan {
namespace {

using test::expectNames;
using test::inputErrorOf;
using test::Outcome;
using test::runBounded;
using test::TempDir;
using test::writeBytes;

// ------------------------------------------------------------------------ robot line stream

TEST(LineStreamFindings, ValuesThatOverflowInMillimetresAreErrors) {
  apps::LineStreamFormat f;
  f.unit = LengthUnit::kMetre;
  apps::DeviceRobotSample s;
  s.scan_id = 9;
  // 1e306 m is finite; in mm it is not.
  const apps::LineParseResult big = apps::parseRobotLine("5,1e306,0,0,0,0,0,1", f, s);
  EXPECT_EQ(big.kind, apps::LineParse::kError);
  EXPECT_FALSE(big.reason.empty());
  EXPECT_EQ(s.scan_id, 9);  // nothing written on an error
  const apps::LineParseResult ok = apps::parseRobotLine("5,0.4,-0.1,0.6,0,0,0,1", f, s);
  ASSERT_EQ(ok.kind, apps::LineParse::kSample) << ok.reason;
  EXPECT_NEAR(s.T_base_end.translation().x(), 400.0, 1e-12);
  EXPECT_EQ(s.scan_id, 1);
}

TEST(LineStreamFindings, EveryFormatReadsItsOwnLineBack) {
  apps::DeviceRobotSample s;
  s.t_robot_ns = 123456789;
  s.T_base_end = Eigen::Translation3d(400.5, -100.25, 600.0) *
                 Eigen::AngleAxisd(2.5, Eigen::Vector3d(0.2, -0.4, 0.9).normalized());
  s.scan_id = 4;
  for (const PoseFormat pf : {PoseFormat::kAxisAngle, PoseFormat::kEulerZyxDeg,
                              PoseFormat::kQuaternionWxyz, PoseFormat::kMatrix}) {
    for (const LengthUnit unit : {LengthUnit::kMillimetre, LengthUnit::kMetre}) {
      for (const bool scan_id : {true, false}) {
        const apps::LineStreamFormat f{pf, unit, scan_id};
        apps::DeviceRobotSample back;
        const std::string line = apps::formatRobotLine(s, f);
        const apps::LineParseResult r = apps::parseRobotLine(line, f, back);
        ASSERT_EQ(r.kind, apps::LineParse::kSample) << line << ": " << r.reason;
        EXPECT_EQ(back.t_robot_ns, s.t_robot_ns);
        EXPECT_LT((back.T_base_end.matrix() - s.T_base_end.matrix()).cwiseAbs().maxCoeff(), 1e-8)
            << line;
        EXPECT_EQ(back.scan_id, scan_id ? 4 : calib::kNoScan);
      }
    }
  }
}

// ------------------------------------------------------------------------------ RTDE packages

void appendBE(std::vector<std::uint8_t>& out, std::uint64_t v, int bytes) {
  for (int i = bytes - 1; i >= 0; --i) out.push_back(static_cast<std::uint8_t>(v >> (8 * i)));
}

std::vector<std::uint8_t> dataPayload(std::uint8_t recipe, double t_s,
                                      const std::array<double, 6>& pose_m_rad,
                                      std::uint64_t scan, int scan_bytes) {
  std::vector<std::uint8_t> p{recipe};
  appendBE(p, std::bit_cast<std::uint64_t>(t_s), 8);
  for (const double v : pose_m_rad) appendBE(p, std::bit_cast<std::uint64_t>(v), 8);
  appendBE(p, scan, scan_bytes);
  return p;
}

TEST(RtdeDecoder, DataPackageToSampleWithTcpOffsetAndScanEdges) {
  apps::RtdeOptions o;
  o.scan_signal = apps::RtdeScanSignal::kDigitalOutputBit;
  o.scan_index = 2;
  o.T_end_tcp = Eigen::Isometry3d(Eigen::Translation3d(0, 0, 150));
  apps::RtdeScanEdges edges;
  apps::DeviceRobotSample s;
  const std::array<double, 6> pose{0.4, -0.1, 0.6, 0.0, 0.0, M_PI / 2};
  const std::uint64_t high = 1U << 2;
  int id = -1;
  for (const std::uint64_t bits : {std::uint64_t{0}, high, high | 1U, std::uint64_t{1}, high}) {
    const auto p = dataPayload(3, 12.5, pose, bits, 8);
    ASSERT_EQ(apps::rtdeDecodeData(p, o, 3, edges, s).status, apps::ReadStatus::kSample);
    if (id == -1) {
      EXPECT_EQ(s.scan_id, calib::kNoScan);
    }
    id = s.scan_id;
  }
  EXPECT_EQ(id, 2);  // the second rising edge of bit 2 (bit 0 is not the scan signal)
  EXPECT_EQ(edges.count, 2);
  EXPECT_EQ(s.t_robot_ns, 12'500'000'000);
  // T_base_end = T_base_tcp * T_end_tcp^-1: the flange 150 mm behind the TCP along its z.
  EXPECT_NEAR(s.T_base_end.translation().x(), 400.0, 1e-9);
  EXPECT_NEAR(s.T_base_end.translation().z(), 450.0, 1e-9);
  EXPECT_NEAR(s.T_base_end.linear()(1, 0), 1.0, 1e-12);  // 90 deg about z
}

TEST(RtdeDecoder, MalformedDataPackagesAreReportedNotRead) {
  apps::RtdeOptions o;
  o.scan_signal = apps::RtdeScanSignal::kIntRegister;
  o.scan_index = 5;
  apps::RtdeScanEdges edges;
  apps::DeviceRobotSample s;
  const std::array<double, 6> pose{0.4, -0.1, 0.6, 0.0, 3.1, 0.0};
  const auto good = dataPayload(1, 3.0, pose, 7, 4);
  ASSERT_EQ(apps::rtdeDecodeData(good, o, 1, edges, s).status, apps::ReadStatus::kSample);
  EXPECT_EQ(s.scan_id, 7);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  struct Case {
    const char* name;
    std::vector<std::uint8_t> payload;
  };
  std::vector<Case> cases{
      {"recipe", dataPayload(2, 3.0, pose, 7, 4)},
      {"size", dataPayload(1, 3.0, pose, 7, 8)},
      {"empty", {}},
      {"timestamp", dataPayload(1, nan, pose, 7, 4)},
      {"negative time", dataPayload(1, -1.0, pose, 7, 4)},
      {"pose", dataPayload(1, 3.0, {0.4, 1e306, 0.6, 0, 0, 0}, 7, 4)},  // m -> mm overflows
      {"rotation", dataPayload(1, 3.0, {0.4, 0, 0.6, nan, 0, 0}, 7, 4)},
      {"scan id", dataPayload(1, 3.0, pose, 0xFFFFFFFFU, 4)},
  };
  for (const Case& c : cases) {
    s.scan_id = 99;
    const apps::ProtocolRead r = apps::rtdeDecodeData(c.payload, o, 1, edges, s);
    EXPECT_EQ(r.status, apps::ReadStatus::kMalformed) << c.name;
    EXPECT_FALSE(r.reason.empty()) << c.name;
    if (std::string(c.name) != "scan id") {
      EXPECT_EQ(s.scan_id, 99) << c.name;
    }
  }
}

TEST(RtdeDecoder, PackageFramingAndTextMessages) {
  const std::vector<std::uint8_t> two{0, 5, 'M', 1, 'x', 0, 3};
  EXPECT_EQ(apps::rtdePackageSize(std::span(two).first(2)), 0U);  // no header yet
  EXPECT_EQ(apps::rtdePackageSize(std::span(two).first(4)), 0U);  // not whole yet
  EXPECT_EQ(apps::rtdePackageSize(two), 5U);
  EXPECT_THROW(apps::rtdePackageSize(std::vector<std::uint8_t>{0, 2, 'U'}), apps::ProtocolError);
  const std::vector<std::uint8_t> msg{5, 'h', 'e', 'l', 'l', 'o', 3, 'c', 't', 'l', 1};
  EXPECT_EQ(apps::rtdeTextMessage(msg).value_or(""), "ctl: hello");
  const std::vector<std::uint8_t> no_source{2, 'h', 'i', 9, 'c'};  // the source does not fit
  EXPECT_EQ(apps::rtdeTextMessage(no_source).value_or(""), "hi");
  EXPECT_FALSE(apps::rtdeTextMessage(std::vector<std::uint8_t>{6, 'h', 'i'}));
  EXPECT_FALSE(apps::rtdeTextMessage(std::vector<std::uint8_t>{}));
}

// ---------------------------------------------------------------------------- Modbus requests

/// One connection's bytes through ModbusServer::serveConnection; what the server answered.
std::vector<std::uint8_t> modbusConversation(apps::ModbusServer& server, const std::vector<std::uint8_t>& in) {
  int pair[2];
  EXPECT_EQ(::socketpair(AF_UNIX, SOCK_STREAM, 0, pair), 0);
  EXPECT_EQ(::write(pair[1], in.data(), in.size()), static_cast<ssize_t>(in.size()));
  ::shutdown(pair[1], SHUT_WR);
  server.serveConnection(pair[0]);
  ::close(pair[0]);
  std::vector<std::uint8_t> out;
  std::uint8_t buf[512];
  for (ssize_t n; (n = ::read(pair[1], buf, sizeof buf)) > 0;) out.insert(out.end(), buf, buf + n);
  ::close(pair[1]);
  return out;
}

std::vector<std::uint8_t> request(std::uint16_t tid, std::uint8_t unit,
                                  const std::vector<std::uint8_t>& pdu) {
  std::vector<std::uint8_t> r;
  appendBE(r, tid, 2);
  appendBE(r, 0, 2);
  appendBE(r, pdu.size() + 1, 2);
  r.push_back(unit);
  r.insert(r.end(), pdu.begin(), pdu.end());
  return r;
}

TEST(ModbusRequests, AnsweredThroughASocketPairOnTheServersRegisters) {
  apps::ModbusServer server("127.0.0.1", 0, 1);
  server.setLineState(apps::LineState::kRunning);
  // Read holding registers 0..2: the map version, heartbeat, line state running (1).
  const auto read = modbusConversation(server, request(7, 1, {3, 0, 0, 0, 3}));
  ASSERT_EQ(read.size(), 9U + 6U);
  EXPECT_EQ(read[0] << 8 | read[1], 7);  // the transaction id echoed
  EXPECT_EQ(read[7], 3);
  EXPECT_EQ(read[8], 6);
  EXPECT_EQ(read[9] << 8 | read[10], apps::modbus_map::kMapVersionValue);
  EXPECT_EQ(read[13] << 8 | read[14], 1);
  // The registers are the line's: a write is refused (illegal function), the register unchanged.
  const auto write = modbusConversation(server, request(8, 1, {6, 0, 2, 0, 4}));
  ASSERT_EQ(write.size(), 9U);
  EXPECT_EQ(write[7], 0x86);
  EXPECT_EQ(write[8], 1);
  EXPECT_EQ(modbusConversation(server, request(9, 1, {3, 0, 2, 0, 1})).back(), 1);
  // Another unit id: a gateway exception. Then a coil write: the PLC asks for a pause.
  const auto other = modbusConversation(server, request(10, 9, {3, 0, 0, 0, 1}));
  ASSERT_EQ(other.size(), 9U);
  EXPECT_EQ(other[7], 0x83);
  EXPECT_EQ(other[8], 0x0B);
  EXPECT_EQ(server.pendingCommand(), apps::LineCommand::kNone);
  EXPECT_EQ(modbusConversation(server, request(11, 1, {5, 0, 1, 0xFF, 0})).size(), 12U);
  EXPECT_EQ(server.pendingCommand(), apps::LineCommand::kPause);
}

TEST(ModbusRequests, AnAddressOutsideTheMapIsAnsweredWithoutStallingTheServer) {
  // libmodbus' server slept its response timeout (0.5 s by default) before every exception it
  // built itself, holding every other client and the heartbeat (found by fuzz_modbus_request: 6
  // inputs/s). Ten such requests took at least 5 s; now they are answered at once.
  apps::ModbusServer server("127.0.0.1", 0, 1);
  const auto start = std::chrono::steady_clock::now();
  // Two registers from the first address past the map.
  const auto past = static_cast<std::uint8_t>(apps::modbus_map::kRegisterCount);
  for (int i = 0; i < 10; ++i) {
    const auto reply =
        modbusConversation(server, request(static_cast<std::uint16_t>(i), 1, {3, 0, past, 0, 2}));
    ASSERT_EQ(reply.size(), 9U) << i;
    EXPECT_EQ(reply[7], 0x83);
    EXPECT_EQ(reply[8], 2);  // illegal data address
  }
  EXPECT_LT(std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count(), 4.0);
}

TEST(ModbusRequests, GarbageAndHalfRequestsEndTheConnection) {
  apps::ModbusServer server("127.0.0.1", 0, 1);
  struct Case {
    const char* name;
    std::vector<std::uint8_t> bytes;
  };
  const std::vector<Case> cases{
      {"half a header", {0, 1, 0}},
      {"half a request", {0, 1, 0, 0, 0, 6, 1, 3, 0}},
      {"a huge write count", request(1, 1, {15, 0, 0, 0xFF, 0xFF, 0xFF})},
      {"random", std::vector<std::uint8_t>(300, 0xA5)},
  };
  for (const Case& c : cases) {
    // Returns (no hang); whatever came back, the server still answers a good request after it.
    (void)modbusConversation(server, c.bytes);
    EXPECT_EQ(modbusConversation(server, request(2, 1, {3, 0, 0, 0, 1})).size(), 11U) << c.name;
  }
}

// ------------------------------------------------------------------- verification truth file

std::string truthFile(const std::string& T_base_end_block) {
  const std::string eye =
      "!!opencv-matrix\n      rows: 4\n      cols: 4\n      dt: d\n"
      "      data: [ 1., 0., 0., 500., 0., 1., 0., 0., 0., 0., 1., 0., 0., 0., 0., 1. ]\n";
  return "%YAML:1.0\n---\nimage_width: 640\nimage_height: 480\n"
         "camera_matrix: !!opencv-matrix\n   rows: 3\n   cols: 3\n   dt: d\n"
         "   data: [ 500., 0., 320., 0., 500., 240., 0., 0., 1. ]\n"
         "distortion_coefficients: [ 0., 0., 0., 0., 0. ]\n"
         "laser_plane: [ 0., 1.5, 250. ]\n"
         "T_end_cam: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
         "   data: [ 1., 0., 0., 10., 0., 1., 0., 20., 0., 0., 1., 30., 0., 0., 0., 1. ]\n"
         "views:\n  -\n     view: 3\n     T_base_end: " +
         T_base_end_block + "     T_base_target: " + eye;
}

TEST(VerificationTruthFindings, ValidTruthReadsBack) {
  TempDir dir;
  writeBytes(dir / "truth.yaml",
             truthFile("!!opencv-matrix\n      rows: 4\n      cols: 4\n      dt: d\n"
                       "      data: [ 0., -1., 0., 400., 1., 0., 0., -100., 0., 0., 1., 600.,"
                       " 0., 0., 0., 1. ]\n"));
  const auto truth = pipeline::readVerificationTruth(dir.path());
  ASSERT_TRUE(truth);
  ASSERT_EQ(truth->T_base_end.count(3), 1U);
  EXPECT_NEAR(truth->T_base_end.at(3).translation().y(), -100.0, 1e-12);
  EXPECT_NEAR(truth->T_base_end.at(3).linear()(1, 0), 1.0, 1e-12);
  EXPECT_NEAR(truth->T_base_target.at(3).translation().x(), 500.0, 1e-12);
  EXPECT_NEAR(truth->T_end_cam.translation().z(), 30.0, 1e-12);
}

TEST(VerificationTruthFindings, MatrixShapeIsCheckedBeforeOpenCvAllocatesIt) {
  // rows: 100000 x cols: 100000 made OpenCV allocate 80 GB before it read `data`; rows: x too.
  for (const std::string shape :
       {"rows: 100000\n      cols: 100000", "rows: x\n      cols: 4", "rows: 4\n      cols: 3",
        "rows: -4\n      cols: -4"}) {
    TempDir dir;
    writeBytes(dir / "truth.yaml",
               truthFile("!!opencv-matrix\n      " + shape + "\n      dt: d\n      data: [ 1., 0. ]\n"));
    EXPECT_EQ(runBounded([&] { (void)pipeline::readVerificationTruth(dir.path()); }),
              Outcome::kInputError)
        << shape;
    const InputError e = inputErrorOf([&] { (void)pipeline::readVerificationTruth(dir.path()); });
    expectNames(e, "truth.yaml", 0, "views[3].T_base_end");
  }
  TempDir dir;
  writeBytes(dir / "truth.yaml", truthFile("[ 1, 2 ]\n"));
  expectNames(inputErrorOf([&] { (void)pipeline::readVerificationTruth(dir.path()); }),
              "truth.yaml", 0, "views[3].T_base_end");
}

}  // namespace
}  // namespace lscan
