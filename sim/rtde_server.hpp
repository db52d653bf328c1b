#pragma once
/// A UR controller's RTDE interface, emulated on loopback (protocol version 2, UR's RTDE guide):
/// it accepts one client at a time on 127.0.0.1 (a new connection replaces the old one), answers
/// the protocol version, controller version, output setup, start and pause requests, and while
/// started sends a data package for every robot sample as the sample's own time comes (real time,
/// subsampled to the requested output frequency). The outputs it knows: timestamp (DOUBLE),
/// actual_TCP_pose (VECTOR6D, m + rotation vector), actual_digital_output_bits (UINT64),
/// output_int_register_0..47 (INT32); any other name is NOT_FOUND. This is an implementation of
/// the protocol of its own, independent of lscan's client (apps/line/rtde_client), so that the
/// client is tested against the guide, not against itself. Faults for tests: drop the client,
/// stall, one package with time going backwards, one malformed package, a clock that jumps.

#include <Eigen/Geometry>
#include <array>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "sim/live_cell.hpp"

namespace lscan::sim {

/// The controller's state at one sample.
struct RtdeRobotState {
  std::int64_t t_robot_ns = 0;  ///< the robot clock; sent as `timestamp` = controller uptime (s)
  Eigen::Isometry3d T_base_tcp = Eigen::Isometry3d::Identity();  ///< mm
  std::uint64_t digital_output_bits = 0;
  std::array<std::int32_t, 48> output_int_registers{};
};

/// Robot sample j (0, 1, ...): false ends the stream. Called on the server's thread, in order.
using RtdeStateSource = std::function<bool(std::int64_t j, RtdeRobotState& state)>;

struct RtdeServerOptions {
  int port = 0;  ///< 0: a free port (see port())
  /// Controller uptime (s) at the robot clock's zero: `timestamp` = uptime0 + t_robot_ns * 1e-9.
  double uptime0_s = 1000.0;
  bool accept_protocol_version_2 = true;  ///< false: refuse it (a fault for tests)
  /// Pacing: the sample with robot time t is sent at steady time pace_epoch_steady_ns +
  /// (t - pace_t0_robot_ns). pace_epoch_steady_ns 0: from the first sample, now.
  std::int64_t pace_epoch_steady_ns = 0;
  std::int64_t pace_t0_robot_ns = 0;
  /// When set, the epoch instead: 0 until the time line starts (nothing is sent before; the
  /// sockets are served). Must outlive the server.
  const std::atomic<std::int64_t>* pace_deferred_epoch = nullptr;
};

class RtdeServer {
 public:
  /// Binds 127.0.0.1:port and starts serving. Throws std::runtime_error when it cannot bind.
  RtdeServer(RtdeStateSource source, const RtdeServerOptions& options = {});
  ~RtdeServer();
  RtdeServer(const RtdeServer&) = delete;
  RtdeServer& operator=(const RtdeServer&) = delete;

  int port() const;
  /// Data packages sent so far, clients accepted so far.
  long packagesSent() const;
  long clients() const;
  /// Whether the stream of samples has ended (the source returned false).
  bool ended() const;

  /// Faults: close the client's connection now; send nothing for `ms` (the samples of that time
  /// are lost); send the next package with a timestamp 1 s before the previous one; send the next
  /// package one byte short.
  void dropClient();
  void stallFor(int ms);
  void sendBackwardsOnce();
  void sendMalformedOnce();
  /// The controller's clock steps by `ms` (forward > 0, back < 0) from the next package on, for
  /// good (a clock set by hand or by NTP while streaming).
  void jumpClockBy(std::int64_t ms);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The twin cell's robot stream as RTDE state: sample j of `cell` (its robot clock, its reported
/// flange pose), the TCP at T_base_end * T_end_tcp, the scan signal on digital output `scan_bit`
/// (high while a sweep runs) and in output_int_register_<scan_register> (the scan id).
/// `cell` must outlive the source.
RtdeStateSource twinRtdeSource(const LiveCell& cell, const Eigen::Isometry3d& T_end_tcp,
                               int scan_bit, int scan_register);

}  // namespace lscan::sim
