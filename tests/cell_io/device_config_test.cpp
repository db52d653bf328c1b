// line.yaml's camera: and robot: sections: the shipped config/cell-loopback.yaml parses into the
// device settings, every key reaches its struct, and every bad value is one error naming file,
// line and key.
#include <gtest/gtest.h>

#include <string>

#include "apps/line/line_config.hpp"
#include "calib/input_error.hpp"
#include "calib/pose.hpp"

namespace lscan::apps {
namespace {

const std::string kMinimal =
    "format_version: 1\n"
    "model: m.stl\n"
    "calibration:\n"
    "  file: c.yaml\n";

void expectError(const std::string& text, int line, const std::string& field,
                 const std::string& in_reason) {
  try {
    parseLineConfig(text, "line.yaml", "/base");
    ADD_FAILURE() << "no error for:\n" << text;
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "line.yaml") << e.what();
    EXPECT_EQ(e.line(), line) << e.what();
    EXPECT_EQ(e.field(), field) << e.what();
    EXPECT_NE(e.reason().find(in_reason), std::string::npos) << e.what();
  }
}

TEST(DeviceConfig, TheShippedLoopbackCellParses) {
  const LineConfig c = readLineConfig(std::string(LSCAN_SOURCE_DIR) + "/config/cell-loopback.yaml");
  EXPECT_EQ(c.camera.type, CameraType::kGenicam);
  EXPECT_EQ(c.camera.genicam.id, "Aravis-Fake-LSCAN-TWIN");
  EXPECT_EQ(c.camera.genicam.width, 1280);
  EXPECT_EQ(c.camera.genicam.frame_rate_hz, 93.0);
  EXPECT_EQ(c.camera.genicam.clock, CameraClockMode::kRealtime);
  EXPECT_FALSE(c.camera.genicam.packet_socket);
  EXPECT_EQ(c.robot.type, RobotType::kRtde);
  EXPECT_EQ(c.robot.rtde.port, 30004);
  EXPECT_EQ(c.robot.rtde.scan_signal, RtdeScanSignal::kDigitalOutputBit);
  EXPECT_TRUE(c.robot.rtde.T_end_tcp.isApprox(Eigen::Isometry3d::Identity()));
  // The twin cell it serves runs in process.
  const LineConfig twin = readLineConfig(std::string(LSCAN_SOURCE_DIR) + "/config/cell.yaml");
  EXPECT_EQ(twin.camera.type, CameraType::kTwin);
  EXPECT_EQ(twin.robot.type, RobotType::kTwin);
}

TEST(DeviceConfig, EveryKeyReachesItsStruct) {
  const LineConfig c = parseLineConfig(
      kMinimal +
          "camera:\n  type: genicam\n  id: 10.0.0.7\n  pixel_format: Mono12Packed\n"
          "  roi_x: 8\n  roi_y: 4\n  width: 640\n  height: 480\n  exposure_us: 800\n"
          "  gain: 3.5\n  frame_rate_hz: 200\n  trigger: line\n  trigger_line: Line2\n"
          "  buffers: 8\n  timeout_ms: 300\n  lost_after_ms: 900\n  packet_resend: false\n"
          "  packet_socket: false\n  clock: fit\n  clock_offset_ns: -37000000000\n"
          "  latency_us: 1500\n  stamp: exposure_end\n"
          "robot:\n  type: line_udp\n  host: 0.0.0.0\n  port: 5005\n  pose_format: quaternion_wxyz\n"
          "  pose_unit: m\n  clock: offset\n  clock_offset_ns: 42\n  stall_ms: 50\n"
          "  connect_timeout_ms: 700\n  backoff_max_ms: 900\n  queue_samples: 100\n",
      "line.yaml", "/base");
  const GenicamOptions& g = c.camera.genicam;
  EXPECT_EQ(g.id, "10.0.0.7");
  EXPECT_EQ(g.pixel_format, MonoFormat::kMono12Packed);
  EXPECT_EQ(g.roi_x, 8);
  EXPECT_EQ(g.roi_y, 4);
  EXPECT_EQ(g.width, 640);
  EXPECT_EQ(g.height, 480);
  EXPECT_EQ(g.exposure_us, 800.0);
  EXPECT_EQ(g.gain, 3.5);
  EXPECT_EQ(g.frame_rate_hz, 200.0);
  EXPECT_EQ(g.trigger, TriggerMode::kLine);
  EXPECT_EQ(g.trigger_line, "Line2");
  EXPECT_EQ(g.buffers, 8);
  EXPECT_EQ(g.timeout_ms, 300);
  EXPECT_EQ(g.lost_after_ms, 900);
  EXPECT_FALSE(g.packet_resend);
  EXPECT_FALSE(g.packet_socket);
  EXPECT_EQ(g.clock, CameraClockMode::kFit);
  EXPECT_EQ(g.clock_offset_ns, -37'000'000'000);
  EXPECT_EQ(g.latency_us, 1500.0);
  EXPECT_EQ(g.stamp, StampPoint::kExposureEnd);
  const RobotConfig& r = c.robot;
  EXPECT_EQ(r.type, RobotType::kLineUdp);
  EXPECT_EQ(r.line.transport, LineTransport::kUdp);
  EXPECT_EQ(r.line.host, "0.0.0.0");
  EXPECT_EQ(r.line.port, 5005);
  EXPECT_EQ(r.line.format.pose_format, PoseFormat::kQuaternionWxyz);
  EXPECT_EQ(r.line.format.unit, LengthUnit::kMetre);
  EXPECT_EQ(r.link.clock, RobotClockMode::kOffset);
  EXPECT_EQ(r.link.clock_offset_ns, 42);
  EXPECT_EQ(r.link.stall_ms, 50);
  EXPECT_EQ(r.link.connect_timeout_ms, 700);
  EXPECT_EQ(r.link.backoff_max_ms, 900);
  EXPECT_EQ(r.link.queue_samples, 100);

  const LineConfig u = parseLineConfig(
      kMinimal + "camera:\n  type: genicam\nrobot:\n  type: rtde\n  host: ur5\n"
                 "  frequency_hz: 500\n  scan_signal: int_register\n  scan_index: 47\n"
                 "  tcp_offset_mm: [0, 0, 150]\n  tcp_offset_rotvec_rad: [0, 0, 1.5707963267948966]\n",
      "line.yaml", "/base");
  EXPECT_EQ(u.robot.rtde.host, "ur5");
  EXPECT_EQ(u.robot.rtde.port, 30004);
  EXPECT_EQ(u.robot.rtde.output_frequency_hz, 500.0);
  EXPECT_EQ(u.robot.rtde.scan_signal, RtdeScanSignal::kIntRegister);
  EXPECT_EQ(u.robot.rtde.scan_index, 47);
  EXPECT_NEAR((u.robot.rtde.T_end_tcp.translation() - Eigen::Vector3d(0, 0, 150)).norm(), 0, 1e-12);
  EXPECT_NEAR(u.robot.rtde.T_end_tcp.linear()(0, 1), -1.0, 1e-12);
}

TEST(DeviceConfig, BadValuesNameFileLineAndKey) {
  const std::string cam = kMinimal + "robot:\n  type: rtde\ncamera:\n  type: genicam\n";
  expectError(cam + "  pixel_format: RGB8\n", 9, "camera.pixel_format", "unknown value 'RGB8'");
  expectError(cam + "  width: -4\n", 9, "camera.width", "out of range");
  expectError(cam + "  pixel_format: Mono10Packed\n  width: 641\n", 10, "camera.width",
              "must be even");
  expectError(cam + "  trigger: software\n", 8, "camera.frame_rate_hz", "trigger: software");
  expectError(cam + "  clock: ptp\n", 9, "camera.clock", "unknown value 'ptp'");
  expectError(cam + "  exposure: 100\n", 9, "camera.exposure", "unknown key");
  expectError(cam + "  buffers: 1\n", 9, "camera.buffers", "out of range");
  const std::string rob = kMinimal + "camera:\n  type: genicam\nrobot:\n";
  expectError(rob + "  type: modbus\n", 8, "robot.type", "unknown value 'modbus'");
  expectError(rob + "  type: rtde\n  port: 70000\n", 9, "robot.port", "out of range");
  expectError(rob + "  type: rtde\n  scan_signal: int_register\n  scan_index: 48\n", 10,
              "robot.scan_index", "[0, 47]");
  expectError(rob + "  type: rtde\n  scan_index: 64\n", 9, "robot.scan_index", "[0, 63]");
  expectError(rob + "  type: rtde\n  frequency_hz: 1000\n", 9, "robot.frequency_hz",
              "out of range");
  expectError(rob + "  type: rtde\n  tcp_offset_mm: [0, 0]\n", 9, "robot.tcp_offset_mm",
              "three numbers");
  expectError(rob + "  type: rtde\n  tcp_offset_mm: [0, x, 0]\n", 9, "robot.tcp_offset_mm[1]",
              "");
  expectError(rob + "  type: line_tcp\n", 8, "robot.port", "missing key");
  expectError(rob + "  type: line_tcp\n  port: 9\n  scan_id: false\n", 10, "robot.scan_id",
              "must be true");
  expectError(rob + "  type: line_tcp\n  port: 9\n  pose_unit: inch\n", 10, "robot.pose_unit",
              "unknown value 'inch'");
  expectError(rob + "  type: rtde\n  variables: actual_q\n", 9, "robot.variables",
              "expected a list of RTDE output names");
  expectError(rob + "  type: rtde\n  variables: [actual_q, \"a-b\"]\n", 9, "robot.variables[1]",
              "'a-b' is not an RTDE output name");
  expectError(rob + "  type: rtde\n  variables: [timestamp]\n", 9, "robot.variables[0]",
              "is set up already");
  expectError(rob + "  type: rtde\n  variables: [actual_q, actual_q]\n", 9, "robot.variables[1]",
              "is set up already");
  expectError(rob + "  type: line_tcp\n  port: 9\n  variables: [actual_q]\n", 10,
              "robot.variables", "only for robot.type rtde");
  {
    const LineConfig c = parseLineConfig(
        rob + "  type: rtde\n  variables: [actual_q, output_int_register_3]\n", "line.yaml",
        "/base");
    EXPECT_EQ(c.robot.rtde.variables,
              (std::vector<std::string>{"actual_q", "output_int_register_3"}));
  }
  // One device without the other.
  expectError(kMinimal + "camera:\n  type: genicam\n", 6, "camera.type", "needs a robot stream");
  expectError(kMinimal + "robot:\n  type: rtde\n", 6, "robot.type", "needs camera.type genicam");
}

}  // namespace
}  // namespace lscan::apps
