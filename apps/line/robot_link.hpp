#pragma once
/// The robot's pose stream over the network, whatever its protocol (docs/formats.md, "Robot
/// streams"): a RobotProtocol decodes samples on the robot's clock (RTDE: apps/line/rtde_client,
/// a CSV line stream: apps/line/line_stream); a RobotLink owns one on a thread of its own and
/// keeps the connection: connect, and on refusal or loss reconnect with exponential back-off; a
/// stall (no sample for stall_ms) is warned about and counted; a sample whose time is not after
/// the previous one is counted and dropped; a robot clock that jumps while connected (forward, or
/// back with the stream going on from there) is counted and its clock fit starts again; a malformed sample is counted and the first few are
/// logged with their reason. Each sample's robot time is mapped onto the host's steady clock (an
/// online fit of offset and drift, apps/line/clock_fit.hpp, or a configured offset), which is the
/// clock the device cell's frames are on too. The link never invents a sample: while it is
/// reconnecting, the line waits and frames that cannot get a pose are counted by the line.

#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>

#include "calib/scan_recording.hpp"

namespace lscan::apps {

/// One sample as a protocol decodes it.
struct DeviceRobotSample {
  std::int64_t t_robot_ns = 0;  ///< the robot's own clock
  Eigen::Isometry3d T_base_end = Eigen::Isometry3d::Identity();  ///< the flange, mm
  std::int32_t scan_id = calib::kNoScan;
};

/// A protocol that does not go as the specification says (a refused version, an unknown
/// variable, a package that does not parse): the connection is dropped and made again.
struct ProtocolError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum class ReadStatus : std::uint8_t {
  kSample,     ///< `out` holds a sample
  kTimeout,    ///< nothing in timeout_ms
  kClosed,     ///< the peer closed the connection
  kMalformed,  ///< a sample that does not parse (reason set); the stream goes on
};
struct ProtocolRead {
  ReadStatus status = ReadStatus::kTimeout;
  std::string reason;
};

class RobotProtocol {
 public:
  virtual ~RobotProtocol() = default;
  /// e.g. "rtde 127.0.0.1:30004".
  virtual std::string describe() const = 0;
  /// Connects and negotiates. Throws NetError (apps/line/net_socket.hpp) or ProtocolError.
  virtual void open(int timeout_ms) = 0;
  /// The next sample. Throws NetError or ProtocolError when the stream cannot go on.
  virtual ProtocolRead read(DeviceRobotSample& out, int timeout_ms) = 0;
  virtual void close() = 0;
};

enum class RobotClockMode : std::uint8_t {
  kFit,     ///< host = fit of (robot time, arrival time) pairs (offset and drift)
  kOffset,  ///< host = robot + offset_ns (clocks synchronised by other means, e.g. PTP)
};

struct RobotLinkOptions {
  int connect_timeout_ms = 2000;
  int backoff_initial_ms = 100;  ///< first retry after this; doubled per failure
  int backoff_max_ms = 5000;
  int stall_ms = 100;  ///< no sample for this long while connected: a stall
  RobotClockMode clock = RobotClockMode::kFit;
  std::int64_t clock_offset_ns = 0;  ///< kOffset: host steady clock = robot clock + this
  int fit_window = 2000;             ///< kFit: pairs in the fit (16 s at 125 Hz)
  int queue_samples = 4096;          ///< waiting for the line at most; then the oldest is dropped
  int log_malformed = 5;             ///< malformed samples logged with their reason, at most
};

/// A sample as the line receives it.
struct LinkedRobotSample {
  calib::RobotSample sample;  ///< t_ns on the host's steady clock
  std::int64_t t_robot_ns = 0;
  std::int64_t arrival_ns = 0;  ///< steady clock
};

enum class LinkState : std::uint8_t { kConnecting, kConnected, kRetrying, kStopped };
const char* toString(LinkState state);

struct RobotLinkStats {
  LinkState state = LinkState::kConnecting;
  double retry_in_s = 0.0;  ///< kRetrying: the next attempt
  long samples = 0;         ///< delivered to the queue
  long connects = 0;        ///< connections made
  long connect_failures = 0;
  long lost = 0;  ///< connections lost (closed by the peer, a read error, a protocol error)
  long stalls = 0;
  long backwards = 0;  ///< samples dropped: time not after the previous sample's
  long malformed = 0;
  long queue_dropped = 0;
  long clock_restarts = 0;  ///< a reconnected robot whose clock started again (fit reset)
  /// The robot's clock stepped while connected (fit reset): forward, or back with the stream
  /// going on from the earlier time (one sample behind is only out of order: `backwards`).
  long clock_jumps = 0;
  double fit_residual_us = 0.0;
  double drift_ppm = 0.0;
  std::int64_t clock_offset_ns = 0;  ///< host - robot, newest sample
  std::string last_error;
};

class RobotLink {
 public:
  using Log = std::function<void(const std::string& line)>;
  /// Starts the link's thread, which connects at once. `log` (may be empty) gets state changes,
  /// stall warnings and the first malformed samples; it is called on the link's thread.
  RobotLink(std::unique_ptr<RobotProtocol> protocol, const RobotLinkOptions& options, Log log = {});
  ~RobotLink();
  RobotLink(const RobotLink&) = delete;
  RobotLink& operator=(const RobotLink&) = delete;

  /// Blocks until a sample is there; false once stopped.
  bool next(LinkedRobotSample& out);
  /// The same with a timeout; false on timeout or once stopped.
  bool next(LinkedRobotSample& out, int timeout_ms);
  void stop();
  RobotLinkStats stats() const;
  std::string describe() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// The stats as one line: "robot rtde 127.0.0.1:30004: connected, 1250 samples, ...".
std::string robotLinkStatsLine(const std::string& what, const RobotLinkStats& stats);

}  // namespace lscan::apps
