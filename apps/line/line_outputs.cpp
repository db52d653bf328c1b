#include "apps/line/line_outputs.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <fstream>
#include <system_error>

#include "apps/cli_common.hpp"
#include "apps/line/mqtt_forwarder.hpp"
#include "calib/input_error.hpp"
#include "lscan/version.hpp"

namespace lscan::apps {
namespace {

std::int64_t steadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

double percentile(std::vector<double> v, double p) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const auto rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
  return v[std::clamp<std::size_t>(rank, 1, v.size()) - 1];
}

std::string readPassword(const std::filesystem::path& file) {
  std::ifstream in(file);
  std::string line;
  if (!in || !std::getline(in, line)) {
    throw InputError(file.string(), 0, "", "cannot read the MQTT password (its first line)");
  }
  if (!line.empty() && line.back() == '\r') line.pop_back();
  if (line.empty()) throw InputError(file.string(), 1, "", "the MQTT password is empty");
  return line;
}

}  // namespace

LineOutputs::LineOutputs(const LineConfig& config, const std::string& start_detail)
    : config_(config),
      log_(config.results.database, PartLog::Access::kReadWrite,
           static_cast<std::int64_t>(config.results.database_max_mb * 1024.0 * 1024.0),
           config.results.database_sync_full ? PartLog::Sync::kFull : PartLog::Sync::kNormal) {
  const ResultsConfig& r = config.results;
  context_.cell_id = r.cell_id;
  context_.lscan_version = kVersion;
  context_.config_checksum = fileChecksum(config.file);
  if (r.modbus.enabled) {
    try {
      modbus_ = std::make_unique<ModbusServer>(r.modbus.host, r.modbus.port, r.modbus.unit_id);
    } catch (const std::system_error& e) {
      throw InputError(config.file.string(), r.modbus.port_line, "results.modbus.port",
                       std::string(e.what()) +
                           (e.code() == std::errc::address_in_use ? " (the port is in use)" : ""));
    }
    modbus_->setLineState(LineState::kStarting);
  }
  std::string password;
  if (r.mqtt.enabled && !r.mqtt.password_file.empty())
    password = readPassword(r.mqtt.password_file);
  try {
    context_.run = log_.beginRun(start_detail, unixNowNs());
  } catch (const PartLogError& e) {
    throw InputError(log_.path().string(), 0, "", e.what());
  }
  if (modbus_) modbus_->setRun(context_.run);
  if (r.mqtt.enabled) {
    try {
      mqtt_ = std::make_unique<MqttForwarder>(
          r.mqtt, r.cell_id, r.database, password,
          [this](const std::string& kind, const std::string& detail) {
            try {
              event(kind, detail);
            } catch (const PartLogError&) {
              // The log is full: the line stops on its next part.
            }
          });
    } catch (const std::runtime_error& e) {
      throw InputError(config.file.string(), r.mqtt.line, "results.mqtt", e.what());
    }
    mqtt_->setStatsSource([this] { return statsJson(); }, config.line.stats_interval_s);
  }
  setState(LineState::kStarting);
}

LineOutputs::~LineOutputs() {
  mqtt_.reset();  // before the log and the counters it reads
}

void LineOutputs::setCalibration(const std::string& id, const std::string& checksum) {
  std::lock_guard lock(mutex_);
  context_.calibration_id = id;
  context_.calibration_checksum = checksum;
}

void LineOutputs::event(const std::string& kind, const std::string& detail) {
  std::lock_guard lock(mutex_);
  LineEvent e;
  e.unix_ns = unixNowNs();
  e.run = context_.run;
  e.kind = kind;
  e.detail = detail;
  log_.addEvent(e);
}

void LineOutputs::sweepStarted(std::int32_t part) {
  std::lock_guard lock(mutex_);
  log_.sweepStarted(context_.run, part, unixNowNs());
}

std::string LineOutputs::previousRunNote() const {
  const PartLog::PreviousRun& p = log_.previousRun();
  if (!p.killed) return "";
  return "run " + std::to_string(p.run) + " ended without stopping (killed or crashed)" +
         (p.interrupted_part >= 0 ? "; its part " + std::to_string(p.interrupted_part) +
                                        " was interrupted during its sweep and is not in the log"
                                  : "; every part it began is in the log") +
         " (events: lscan results " + log_.path().string() + " --events)";
}

void LineOutputs::setState(LineState state, const std::string& last_error) {
  {
    std::lock_guard lock(mutex_);
    state_ = state;
  }
  if (modbus_) modbus_->setLineState(state);
  if (mqtt_) mqtt_->setStatus(lineStateName(state), last_error);
}

void LineOutputs::partDone(const PartReport& report) {
  std::unique_lock lock(mutex_);
  PartRecord record = partRecordOf(report, context_, unixNowNs());
  log_.addPart(record);  // throws: nothing else sees the part
  const std::int64_t committed_ns = steadyNowNs();
  addRecentSample(latencies_.database_commit_ms,
                  static_cast<double>(committed_ns - report.pose_steady_ns) * 1e-6);
  ++parts_;
  if (report.pose.registered) ++parts_ok_;
  addRecentSample(pose_latencies_ms_, report.latency_ms);
  lock.unlock();
  if (modbus_) {
    ModbusPart p;
    p.seq = static_cast<std::uint32_t>(record.seq);
    p.part = static_cast<std::uint32_t>(record.part);
    p.ok = record.has_pose;
    for (std::size_t i = 0; i < 3; ++i) {
      p.translation_mm[i] = static_cast<float>(record.translation_mm[i]);
      p.euler_zyx_deg[i] = static_cast<float>(record.euler_zyx_deg[i]);
    }
    p.fitness = static_cast<float>(record.fitness);
    p.rmse_mm = static_cast<float>(record.rmse_mm);
    p.latency_ms = static_cast<float>(record.latency_ms);
    if (record.has_covariance) {
      for (std::size_t i = 0; i < 3; ++i) {
        p.sigma_translation_mm[i] = static_cast<float>(record.sigma[i]);
        p.sigma_rotation_deg[i] = static_cast<float>(record.sigma[3 + i]);
      }
    }
    modbus_->setPart(p);
    const double ms = static_cast<double>(steadyNowNs() - report.pose_steady_ns) * 1e-6;
    lock.lock();
    addRecentSample(latencies_.modbus_ms, ms);
    lock.unlock();
  }
  if (mqtt_) mqtt_->partLogged(record.seq, report.pose_steady_ns);
}

LineCommand LineOutputs::pendingCommand() const {
  return modbus_ ? modbus_->pendingCommand() : LineCommand::kNone;
}

void LineOutputs::acknowledge(LineCommand command, bool done) {
  if (modbus_) modbus_->acknowledge(command, done);
}

std::int64_t LineOutputs::finish(const std::string& stopped_by, const std::string& error,
                                 double drain_s) {
  if (finished_) return 0;
  finished_ = true;
  try {
    event("line_stop", error.empty() ? "stopped by " + stopped_by : "fault: " + error);
  } catch (const PartLogError&) {
    // A full log cannot take the stop either; the parts before it are committed.
  }
  setState(error.empty() ? LineState::kStopped : LineState::kFault, error);
  if (!mqtt_) return 0;
  const std::int64_t left = mqtt_->finish(drain_s);
  std::lock_guard lock(mutex_);
  latencies_.mqtt_acknowledged_ms = mqtt_->acknowledgeLatenciesMs();
  return left;
}

OutputLatencies LineOutputs::latencies() const {
  std::lock_guard lock(mutex_);
  OutputLatencies out = latencies_;
  if (mqtt_ && out.mqtt_acknowledged_ms.empty())
    out.mqtt_acknowledged_ms = mqtt_->acknowledgeLatenciesMs();
  return out;
}

std::string LineOutputs::describe() const {
  std::string s = "part log " + log_.path().string() + " (run " + std::to_string(context_.run) +
                  ", schema " + std::to_string(PartLog::kSchemaVersion) + ")";
  if (mqtt_) {
    s += ", MQTT " + config_.results.mqtt.host + ":" + std::to_string(config_.results.mqtt.port) +
         " " + mqttStateName(mqtt_->state()) + ", delivered up to " +
         std::to_string(mqtt_->deliveredUpTo());
  }
  if (modbus_) s += ", Modbus TCP on port " + std::to_string(modbus_->port());
  return s;
}

std::string LineOutputs::statsJson() const {
  std::lock_guard lock(mutex_);
  std::string s = "{\"schema\": \"lscan.stats/1\", \"cell_id\": \"" + jsonEscape(context_.cell_id) +
                  "\", \"run\": " + std::to_string(context_.run) +
                  ", \"unix_ns\": " + std::to_string(unixNowNs()) + ", \"state\": \"" +
                  lineStateName(state_) + "\"" + ", \"parts\": " + std::to_string(parts_) +
                  ", \"parts_ok\": " + std::to_string(parts_ok_);
  s += ", \"latency_p50_ms\": " + formatFixed(percentile(pose_latencies_ms_, 0.5), 2);
  s += ", \"latency_p99_ms\": " + formatFixed(percentile(pose_latencies_ms_, 0.99), 2);
  s += ", \"database_commit_p99_ms\": " +
       formatFixed(percentile(latencies_.database_commit_ms, 0.99), 3);
  if (mqtt_) {
    s += ", \"mqtt_delivered_seq\": " + std::to_string(mqtt_->deliveredUpTo());
    s += ", \"mqtt_connects\": " + std::to_string(mqtt_->connects());
  }
  return s + "}";
}

}  // namespace lscan::apps
