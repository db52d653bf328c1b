#pragma once
/// A robot controller that prints its pose stream as text lines (docs/formats.md, "Robot streams":
/// the generic line stream), emulated on loopback: one line per sample, `t_ns,<pose columns of
/// pose_format in unit>,scan_id`, each sent when the sample's own time comes (real time, as the
/// RTDE emulator paces, sim/rtde_server.hpp). TCP: it listens on 127.0.0.1 and streams to its
/// newest client (from the sample due then); UDP: it sends each line as one datagram to
/// 127.0.0.1:port, where lscan binds. The lines are written from the documented format with
/// calib's pose fields, independent of lscan's reader (apps/line/line_stream), so that the reader
/// is tested against the format, not against itself.

#include <Eigen/Geometry>
#include <atomic>
#include <cstdint>
#include <functional>
#include <memory>

#include "calib/robot_pose_format.hpp"
#include "sim/live_cell.hpp"

namespace lscan::sim {

/// One robot sample as the controller prints it.
struct LineRobotSample {
  std::int64_t t_robot_ns = 0;
  Eigen::Isometry3d T_base_end = Eigen::Isometry3d::Identity();  ///< mm
  std::int32_t scan_id = 0;  ///< 0 between sweeps (calib::kNoScan)
};

/// Sample j (0, 1, ...): false ends the stream. Called on the server's thread, in order.
using LineSampleSource = std::function<bool(std::int64_t j, LineRobotSample& sample)>;

struct LineStreamServerOptions {
  bool udp = false;
  /// TCP: the port to listen on (0: a free one, see port()); UDP: the port lscan binds (> 0).
  int port = 0;
  PoseFormat pose_format = PoseFormat::kAxisAngle;
  LengthUnit unit = LengthUnit::kMillimetre;
  /// Pacing as RtdeServerOptions: the sample with robot time t goes at steady time
  /// pace_epoch_steady_ns + (t - pace_t0_robot_ns); pace_epoch_steady_ns 0: from now.
  std::int64_t pace_epoch_steady_ns = 0;
  std::int64_t pace_t0_robot_ns = 0;
  const std::atomic<std::int64_t>* pace_deferred_epoch = nullptr;  ///< as RtdeServerOptions'
};

class LineStreamServer {
 public:
  /// Starts streaming. Throws std::runtime_error when it cannot listen (TCP) or has no port (UDP).
  LineStreamServer(LineSampleSource source, const LineStreamServerOptions& options);
  ~LineStreamServer();
  LineStreamServer(const LineStreamServer&) = delete;
  LineStreamServer& operator=(const LineStreamServer&) = delete;

  int port() const;
  long linesSent() const;
  long clients() const;  ///< TCP clients accepted so far
  bool ended() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The twin cell's robot stream (its robot clock, its reported flange poses, the scan id while a
/// sweep runs, 0 between sweeps). `cell` must outlive the source.
LineSampleSource twinLineSource(const LiveCell& cell);

}  // namespace lscan::sim
