#pragma once
/// A Modbus TCP server for the cell's PLC (libmodbus): holding registers with the last part and
/// the line's state, coils the PLC writes to ask for an on-site calibration, a pause or a resume.
/// The line acts on a command between parts and acknowledges it in registers. The register map
/// is docs/formats.md, "Modbus TCP". Its own thread serves any number of clients; this is the
/// only file that includes modbus.h.

#include <cstdint>
#include <limits>
#include <memory>
#include <string>

namespace lscan::apps {

/// Holding registers (0-based addresses). 32-bit values take two registers, the high word first
/// (big-endian word order, "ABCD"); floats are IEEE 754 single precision.
namespace modbus_map {
inline constexpr int kMapVersion = 0;      ///< this map's version: kMapVersionValue
inline constexpr int kHeartbeat = 1;       ///< +1 every second while lscan runs (wraps)
inline constexpr int kLineState = 2;       ///< LineState
inline constexpr int kPartSeq = 3;         ///< u32: the part log's seq of the last part
inline constexpr int kPartId = 5;          ///< u32: its part id (the robot's scan id)
inline constexpr int kPartStatus = 7;      ///< 0 none yet, 1 ok, 2 not registered
inline constexpr int kTranslationMm = 8;   ///< 3 floats: x, y, z of T_base_object
inline constexpr int kEulerZyxDeg = 14;    ///< 3 floats: rx, ry, rz (R = Rz Ry Rx)
inline constexpr int kFitness = 20;        ///< float
inline constexpr int kRmseMm = 22;         ///< float
inline constexpr int kLatencyMs = 24;      ///< float: end of sweep -> pose
inline constexpr int kCommandAck = 26;     ///< the last command acted on (Command)
inline constexpr int kCommandCount = 27;   ///< +1 for every command acted on (wraps)
inline constexpr int kCommandResult = 28;  ///< 0 done, 1 failed (e.g. a calibration's limits)
inline constexpr int kRun = 29;            ///< the part log's run number (low 16 bits)
/// 3 floats: the pose's 1-sigma along base x, y, z (mm); NaN without a covariance.
inline constexpr int kSigmaTranslationMm = 32;
/// 3 floats: the pose's 1-sigma about base x, y, z (deg); NaN without a covariance.
inline constexpr int kSigmaRotationDeg = 38;
inline constexpr int kRegisterCount = 44;
/// 1: registers 0-29; 2 adds the pose's 1-sigma (32-43).
inline constexpr std::uint16_t kMapVersionValue = 2;
/// Coils the PLC sets to 1; the line clears it when it acts on it.
inline constexpr int kCoilCalibrate = 0;
inline constexpr int kCoilPause = 1;
inline constexpr int kCoilResume = 2;
inline constexpr int kCoilCount = 8;
}  // namespace modbus_map

enum class LineState : std::uint16_t {
  kStarting = 0,
  kRunning = 1,
  kPaused = 2,
  kCalibrating = 3,
  kFault = 4,
  kStopped = 5,
};
const char* lineStateName(LineState state);

enum class LineCommand : std::uint16_t { kNone = 0, kCalibrate = 1, kPause = 2, kResume = 3 };

/// The last part, as the registers show it.
struct ModbusPart {
  std::uint32_t seq = 0;
  std::uint32_t part = 0;
  bool ok = false;
  float translation_mm[3] = {0, 0, 0};
  float euler_zyx_deg[3] = {0, 0, 0};
  float fitness = 0, rmse_mm = 0, latency_ms = 0;
  /// The pose's per-axis 1-sigma (docs/conventions.md, "Pose covariance"); NaN: none.
  float sigma_translation_mm[3] = {kNoSigma, kNoSigma, kNoSigma};
  float sigma_rotation_deg[3] = {kNoSigma, kNoSigma, kNoSigma};
  static constexpr float kNoSigma = std::numeric_limits<float>::quiet_NaN();
};

class ModbusServer {
 public:
  /// Listens on host:port. Throws std::system_error when it cannot (e.g. the port is in use).
  ModbusServer(const std::string& host, int port, int unit_id);
  ~ModbusServer();
  ModbusServer(const ModbusServer&) = delete;
  ModbusServer& operator=(const ModbusServer&) = delete;

  void setPart(const ModbusPart& part);
  void setLineState(LineState state);
  void setRun(std::int64_t run);
  /// The command the PLC asks for (the first coil set, in the order calibrate, pause, resume),
  /// kNone when none. The coil stays set until acknowledge().
  LineCommand pendingCommand() const;
  /// The line acted on `command`: its coil is cleared, the ack registers set.
  void acknowledge(LineCommand command, bool done);
  int port() const;
  /// Serves one connected stream socket `fd` on the calling thread, with the request handling of
  /// the server's own thread and on the same registers, until the peer closes it or sends bytes
  /// libmodbus cannot frame; `fd` stays open (the caller's). For the fuzz target
  /// (fuzz/fuzz_modbus_request.cpp) and tests that drive the server through a socket pair.
  void serveConnection(int fd);

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lscan::apps
