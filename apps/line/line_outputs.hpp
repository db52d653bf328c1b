#pragma once
/// Where `lscan run` puts its results (line.yaml's `results:`): every part into the part log
/// first (one transaction, apps/line/part_log.hpp), then the Modbus registers and the MQTT
/// forwarder, which publishes from the log. The line's state (running, paused, calibrating,
/// fault, stopped) goes to the log's events, the retained MQTT status and a Modbus register; the
/// PLC's commands (coils) come back through pendingCommand() and are acted on between parts.

#include <cstdint>
#include <memory>
#include <mutex>
#include <string>
#include <vector>

#include "apps/line/line_config.hpp"
#include "apps/line/line_runner.hpp"
#include "apps/line/modbus_server.hpp"
#include "apps/line/part_log.hpp"
#include "apps/line/part_message.hpp"

namespace lscan::apps {

class MqttForwarder;

/// Per part, from its pose to each output (ms), this run's recent parts (addRecentSample).
struct OutputLatencies {
  std::vector<double> database_commit_ms, modbus_ms, mqtt_acknowledged_ms;
};

class LineOutputs {
 public:
  /// Opens (or creates, or migrates) the part log and logs the line's start, then listens for
  /// Modbus and starts MQTT (in the background: a broker that is down is retried). Throws
  /// InputError naming line.yaml's key: a part log that cannot be created or has a newer schema,
  /// a Modbus port in use, an unreadable password file.
  LineOutputs(const LineConfig& config, const std::string& start_detail);
  ~LineOutputs();
  LineOutputs(const LineOutputs&) = delete;
  LineOutputs& operator=(const LineOutputs&) = delete;

  std::int64_t run() const { return context_.run; }
  const std::filesystem::path& databasePath() const { return log_.path(); }
  /// The calibration the line measures with (its id and checksum go with every part).
  void setCalibration(const std::string& id, const std::string& checksum);
  /// Logs an event (see LineEvent); a failing write is thrown (PartLogError).
  void event(const std::string& kind, const std::string& detail);
  /// A sweep begins that the line will measure: its sweep_start event (the part found
  /// interrupted at the next start if the line is killed before logging it). Throws
  /// PartLogError.
  void sweepStarted(std::int32_t part);
  /// One line for stderr when the run before this one ended without stopping (killed, crashed):
  /// which run, and the part it was scanning. "" when it stopped normally.
  std::string previousRunNote() const;
  /// The line's state: Modbus register, retained MQTT status (with the last error).
  void setState(LineState state, const std::string& last_error = "");
  /// Logs the part, then updates the registers and tells the MQTT forwarder. Throws PartLogError
  /// when the log cannot take it (a full disk): the line must stop.
  void partDone(const PartReport& report);
  /// The PLC's command waiting (kNone without Modbus).
  LineCommand pendingCommand() const;
  void acknowledge(LineCommand command, bool done);
  /// The line stopped (`stopped_by`, or a fault when `error` is set): the line_stop event, the
  /// final state, and up to `drain_s` for MQTT to deliver the backlog. Returns the parts left
  /// undelivered (0 without MQTT).
  std::int64_t finish(const std::string& stopped_by, const std::string& error, double drain_s);
  OutputLatencies latencies() const;
  /// One line for stderr: where the outputs stand (MQTT state, delivered, Modbus port).
  std::string describe() const;

 private:
  std::string statsJson() const;

  LineConfig config_;
  mutable std::mutex mutex_;  // the log (events come from the MQTT thread too) and the counters
  PartLog log_;
  PartContext context_;
  std::unique_ptr<ModbusServer> modbus_;
  std::unique_ptr<MqttForwarder> mqtt_;
  LineState state_ = LineState::kStarting;
  long parts_ = 0, parts_ok_ = 0;
  OutputLatencies latencies_;
  std::vector<double> pose_latencies_ms_;
  std::int64_t last_stats_ns_ = 0;
  bool finished_ = false;
};

}  // namespace lscan::apps
