#pragma once
/// The part log: every part `lscan run` measures, the line's start and stop, calibration and fault
/// events, in one SQLite database (docs/formats.md, "The part log"). It is written before any
/// network output and is the source of truth: each consumer (MQTT, ...) keeps its own "delivered
/// up to" mark in it, so a consumer that was down gets what it missed, in order (store and
/// forward). WAL mode (readers never block the writer), one transaction per part.
///
/// One PartLog is one connection, used by one thread; open one per thread (the line writes, the
/// MQTT forwarder reads its backlog through its own). This is the only file that includes
/// sqlite3.h.

#include <array>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

namespace lscan::apps {

/// One part as logged. `seq` is the log's order (assigned on insert, strictly increasing).
struct PartRecord {
  std::int64_t seq = 0;
  std::string cell_id;
  std::int64_t run = 0;   ///< the line's start counter in this database (PartLog::beginRun)
  std::int32_t part = 0;  ///< the robot's scan id
  std::int64_t logged_unix_ns = 0;             ///< UTC, when the part was logged
  std::string status;                          ///< "ok" or "not_registered"
  std::string reason;                          ///< why not registered ("" when ok)
  std::string registration;                    ///< global / early / global_after_early
  std::int64_t t_first_ns = 0, t_last_ns = 0;  ///< camera clock
  std::int64_t frames = 0, points = 0;
  bool has_pose = false;                   ///< false: translation and angles are not set
  std::array<double, 3> translation_mm{};  ///< of T_base_object
  std::array<double, 3> euler_zyx_deg{};   ///< rx, ry, rz (R = Rz Ry Rx)
  double fitness = 0.0, rmse_mm = 0.0, latency_ms = 0.0;
  std::string report_json;  ///< the part's JSON line, as `lscan run` prints it
  std::string calibration_id, calibration_checksum, config_checksum, lscan_version;
  std::string cloud_path;  ///< the part's cloud file (--keep-clouds), "" when not kept
  /// The pose's covariance (docs/conventions.md, "Pose covariance"): row-major, [t (mm),
  /// r (rad)] in the base frame, and its per-axis 1-sigma tx, ty, tz (mm), rx, ry, rz (deg).
  /// has_covariance false: not registered, or none was computed (an older log's parts).
  bool has_covariance = false;
  std::array<double, 36> covariance{};
  std::array<double, 6> sigma{};
};

/// A line event: line_start, line_stop, sweep_start, part_interrupted, calibration,
/// calibration_failed, fault, paused, resumed, broker_connected, broker_lost (docs/formats.md).
struct LineEvent {
  std::int64_t seq = 0;
  std::int64_t unix_ns = 0;
  std::int64_t run = 0;
  std::string kind;
  std::string detail;
};

/// Which parts to read, oldest first unless `newest_first`.
struct PartQuery {
  std::int64_t after_seq = 0;  ///< only seq > after_seq
  std::int64_t since_unix_ns = std::numeric_limits<std::int64_t>::min();
  std::string status;       ///< "" any
  std::int64_t limit = -1;  ///< -1 all
  bool newest_first = false;
};

/// A write that failed: `full` when the disk (or the configured size cap) is full. The failed
/// transaction is rolled back; what was committed before stays.
class PartLogError : public std::runtime_error {
 public:
  PartLogError(const std::string& what, bool full) : std::runtime_error(what), full_(full) {}
  bool full() const { return full_; }

 private:
  bool full_;
};

class PartLog {
 public:
  /// The schema this lscan writes. 1: parts, events; 2 adds parts.cloud_path and deliveries;
  /// 3 adds the pose's covariance and 1-sigma columns.
  static constexpr int kSchemaVersion = 3;
  enum class Access : std::uint8_t { kReadWrite, kReadOnly };

  /// How a commit reaches the disk (SQLite's synchronous pragma in WAL mode).
  enum class Sync : std::uint8_t {
    kFull,    ///< every commit is on disk before it returns (an fsync per part)
    kNormal,  ///< consistent after a crash, but a power loss may drop the last commits
  };
  /// Opens (read-write: creates, with its directory, or migrates) the database. `max_bytes` > 0
  /// caps its size (SQLite's max_page_count): a write beyond it fails as a full disk would.
  /// Throws InputError naming the file: cannot be created or opened, not an lscan part log, or a
  /// newer schema than this lscan's (refused, never changed).
  explicit PartLog(const std::filesystem::path& path, Access access = Access::kReadWrite,
                   std::int64_t max_bytes = 0, Sync sync = Sync::kFull);
  ~PartLog();
  PartLog(const PartLog&) = delete;
  PartLog& operator=(const PartLog&) = delete;

  const std::filesystem::path& path() const { return path_; }
  /// The schema version found when opened (before migration).
  int openedSchemaVersion() const { return opened_version_; }

  /// How the run before this one ended, found by beginRun().
  struct PreviousRun {
    std::int64_t run = 0;         ///< 0: none
    bool killed = false;          ///< it has no line_stop: killed, crashed or the power went
    std::int32_t interrupted_part = -1;  ///< >= 0: the part whose sweep it was in (not logged)
  };
  /// Logs a line_start event and returns the new run number (1 + the largest so far). A
  /// previous run without a line_stop ended without stopping (SIGKILL, a crash, a power loss):
  /// the new line_start's detail then ends in ", previous_run_ended: killed", and when that run
  /// had begun a sweep it did not log (a sweep_start without its part), a part_interrupted
  /// event of that run names the part. All in one transaction.
  std::int64_t beginRun(const std::string& detail, std::int64_t unix_ns);
  const PreviousRun& previousRun() const { return previous_run_; }
  /// Logs the sweep_start event of `part` in run `run` (before any of its frames is used), so
  /// that a part in progress when the line is killed is found at the next start.
  void sweepStarted(std::int64_t run, std::int32_t part, std::int64_t unix_ns);
  /// Logs one part in one transaction; sets and returns record.seq. Throws PartLogError.
  std::int64_t addPart(PartRecord& record);
  /// Logs an event in its own transaction. Throws PartLogError.
  void addEvent(LineEvent& event);

  std::vector<PartRecord> parts(const PartQuery& query) const;
  std::vector<LineEvent> events(std::int64_t after_seq = 0) const;
  std::int64_t lastPartSeq() const;

  /// The consumer's mark: every part with seq <= it was delivered (0: none yet).
  std::int64_t deliveredUpTo(const std::string& consumer) const;
  /// Moves the consumer's mark (never backwards). Throws PartLogError.
  void setDeliveredUpTo(const std::string& consumer, std::int64_t seq);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  std::filesystem::path path_;
  int opened_version_ = 0;
  PreviousRun previous_run_;
};

/// The current UTC time in nanoseconds since 1970.
std::int64_t unixNowNs();

/// Adds a latency sample, keeping the most recent 10,000 to 20,000 (bounded memory over a long
/// run; percentiles are of the recent parts).
void addRecentSample(std::vector<double>& samples, double value);

}  // namespace lscan::apps
