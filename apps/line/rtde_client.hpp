#pragma once
/// Universal Robots' Real-Time Data Exchange, protocol version 2 (UR's RTDE guide), as a
/// RobotProtocol: request protocol version 2, read the controller version, set up the outputs
/// `timestamp,actual_TCP_pose,<scan signal>` at output_frequency_hz, start, then receive data
/// packages. Every package is [uint16 size][uint8 type][payload], big-endian.
///   timestamp        DOUBLE    controller uptime (s): the robot clock, t_robot_ns = s * 1e9
///   actual_TCP_pose  VECTOR6D  x, y, z (m) and a rotation vector (rad) of the TCP in the base
///                    frame; converted by calib's pose adapter (docs/conventions.md) to mm, and
///                    to the flange: T_base_end = T_base_tcp * T_end_tcp^-1 (the controller's TCP
///                    offset, configured; identity when the controller's TCP is the flange)
///   scan signal      actual_digital_output_bits (UINT64, bit N high while a sweep runs: each
///                    rising edge starts the next scan id, 1, 2, ...) or output_int_register_N
///                    (INT32, the scan id itself, 0 between sweeps)
/// Text messages of the controller are passed to the log; other packages are skipped.

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "apps/line/net_socket.hpp"
#include "apps/line/robot_link.hpp"

namespace lscan::apps {

enum class RtdeScanSignal : std::uint8_t {
  kDigitalOutputBit,  ///< actual_digital_output_bits, bit `index` (0..63)
  kIntRegister,       ///< output_int_register_<index> (0..47)
};

struct RtdeOptions {
  std::string host = "127.0.0.1";
  int port = 30004;
  double output_frequency_hz = 125.0;  ///< 125 (CB3) or up to 500 (e-Series)
  RtdeScanSignal scan_signal = RtdeScanSignal::kDigitalOutputBit;
  int scan_index = 0;
  /// The controller's TCP offset (flange -> TCP), mm; identity: actual_TCP_pose is the flange.
  Eigen::Isometry3d T_end_tcp = Eigen::Isometry3d::Identity();
  /// Further outputs set up after lscan's three (line.yaml robot.variables, e.g. for a
  /// controller whose recipe must match another client's): received with each package and
  /// skipped. One the controller does not know is a ProtocolError naming it.
  std::vector<std::string> variables;
  /// Their bytes in a data package, from the types the controller answered (set by open()).
  std::size_t variables_bytes = 0;
};

/// The bytes of one RTDE value of type `type` (DOUBLE 8, VECTOR6D 48, ...); 0 for a type name
/// that is not RTDE's.
std::size_t rtdeTypeBytes(const std::string& type);

/// The output variables set up for `options`, in order.
std::vector<std::string> rtdeOutputVariables(const RtdeOptions& options);

// RtdeClient::read's decoder, without the socket (tests and fuzz/fuzz_rtde_packages.cpp).

/// The size of the whole package at the front of `bytes`: 0 while they hold no whole package yet.
/// Throws ProtocolError for a size below the 3-byte header.
std::size_t rtdePackageSize(std::span<const std::uint8_t> bytes);

/// A text message's payload (v2: uint8 length, message, uint8 length, source, uint8 level) as
/// "source: message" (the message alone when the source does not fit); nullopt when the message
/// does not fit.
std::optional<std::string> rtdeTextMessage(std::span<const std::uint8_t> payload);

/// The scan signal's state from data package to data package (digital output bit: its rising
/// edges number the scans).
struct RtdeScanEdges {
  bool bit_was_high = false;
  std::int32_t count = 0;  ///< rising edges so far
};

/// One data package's payload for the outputs of rtdeOutputVariables(options) set up as
/// `recipe_id`: a sample in `out`, or kMalformed with the reason (wrong size or recipe, a
/// timestamp outside [0, 9e9] s, a pose that is not rigid or not finite, a negative scan id).
ProtocolRead rtdeDecodeData(std::span<const std::uint8_t> payload, const RtdeOptions& options,
                            std::uint8_t recipe_id, RtdeScanEdges& edges, DeviceRobotSample& out);

class RtdeClient : public RobotProtocol {
 public:
  explicit RtdeClient(const RtdeOptions& options);
  std::string describe() const override;
  void open(int timeout_ms) override;
  ProtocolRead read(DeviceRobotSample& out, int timeout_ms) override;
  void close() override;

  /// The controller's version read at the last open(): major.minor.bugfix.build.
  const std::string& controllerVersion() const { return controller_version_; }
  /// Text messages received since the last call (the controller's warnings and errors).
  std::vector<std::string> takeMessages();

 private:
  /// Sends one package.
  void send(std::uint8_t type, const std::vector<std::uint8_t>& payload);
  /// Waits for the next package of `type` (others but text messages are protocol errors during
  /// set-up); returns its payload.
  std::vector<std::uint8_t> await(std::uint8_t type, int timeout_ms);
  /// The next whole package from the buffer, if one is there: type and payload span.
  bool takePackage(std::uint8_t& type, std::vector<std::uint8_t>& payload);
  bool fill(int timeout_ms);  ///< reads more bytes; false on timeout; throws when closed
  void textMessage(const std::vector<std::uint8_t>& payload);

  RtdeOptions options_;
  TcpConnection connection_;
  std::vector<std::uint8_t> buffer_;
  std::size_t buffered_ = 0;
  std::vector<std::uint8_t> payload_;
  std::uint8_t recipe_id_ = 0;
  std::string controller_version_;
  std::vector<std::string> messages_;
  RtdeScanEdges edges_;  ///< kept across reconnections
};

}  // namespace lscan::apps
