// The Modbus TCP server read and written by a real libmodbus client (as a PLC simulator would):
// after each part the holding registers hold the part log's values (floats decoded both with
// libmodbus and by hand from the documented word order); the heartbeat counts; the pause coil
// stops the line between parts until the resume coil, the calibrate coil runs an on-site
// calibration between parts; each command acknowledged in registers and logged as an event.
// Clients that leave mid-request (half a request written, then the socket closed) or stall in one
// do not stop the server serving the others, nor the line.
#include <gtest/gtest.h>
#include <modbus.h>

#include <arpa/inet.h>
#include <netinet/in.h>
#include <sys/socket.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "apps/line/modbus_server.hpp"
#include "apps/line/part_log.hpp"
#include "apps/line/part_message.hpp"
#include "outputs_support.hpp"

namespace lscan {
namespace {

namespace fs = std::filesystem;
namespace map = apps::modbus_map;
using apps::PartLog;
using apps::PartRecord;

/// A PLC: a libmodbus TCP client.
class Plc {
 public:
  explicit Plc(int port) : ctx_(modbus_new_tcp("127.0.0.1", port)) {
    modbus_set_slave(ctx_, 1);
    modbus_set_response_timeout(ctx_, 2, 0);
  }
  ~Plc() {
    modbus_close(ctx_);
    modbus_free(ctx_);
  }
  bool connect(double timeout_s) {
    const auto deadline = std::chrono::steady_clock::now() +
                          std::chrono::milliseconds(static_cast<int>(timeout_s * 1e3));
    while (std::chrono::steady_clock::now() < deadline) {
      if (modbus_connect(ctx_) == 0) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(50));
    }
    return false;
  }
  std::vector<std::uint16_t> registers() {
    std::vector<std::uint16_t> r(map::kRegisterCount);
    EXPECT_EQ(modbus_read_registers(ctx_, 0, map::kRegisterCount, r.data()), map::kRegisterCount)
        << modbus_strerror(errno);
    return r;
  }
  void setCoil(int coil) {
    EXPECT_EQ(modbus_write_bit(ctx_, coil, 1), 1) << modbus_strerror(errno);
  }
  int coil(int coil) {
    std::uint8_t v = 9;
    EXPECT_EQ(modbus_read_bits(ctx_, coil, 1, &v), 1);
    return v;
  }
  modbus_t* ctx() { return ctx_; }

 private:
  modbus_t* ctx_;
};

std::uint32_t u32At(const std::vector<std::uint16_t>& r, int a) {
  return (static_cast<std::uint32_t>(r[static_cast<std::size_t>(a)]) << 16) |
         r[static_cast<std::size_t>(a + 1)];
}

/// The documented word order (high word first), decoded by hand and by libmodbus (whose
/// modbus_get_float_abcd reads that order); both must agree.
float floatAt(const std::vector<std::uint16_t>& r, int a) {
  const std::uint32_t bits = u32At(r, a);
  float by_hand = 0;
  std::memcpy(&by_hand, &bits, sizeof by_hand);
  const float by_libmodbus = modbus_get_float_abcd(r.data() + a);
  EXPECT_EQ(std::memcmp(&by_hand, &by_libmodbus, sizeof by_hand), 0);
  return by_hand;
}

/// Waits until the registers satisfy `ready` (polled every 20 ms); the last read.
std::vector<std::uint16_t> waitRegisters(
    Plc& plc, const std::function<bool(const std::vector<std::uint16_t>&)>& ready,
    double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int>(timeout_s * 1e3));
  std::vector<std::uint16_t> r = plc.registers();
  while (!ready(r) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    r = plc.registers();
  }
  return r;
}

void expectRegistersShow(const std::vector<std::uint16_t>& r, const PartRecord& p) {
  EXPECT_EQ(u32At(r, map::kPartSeq), static_cast<std::uint32_t>(p.seq));
  EXPECT_EQ(u32At(r, map::kPartId), static_cast<std::uint32_t>(p.part));
  EXPECT_EQ(r[map::kPartStatus], p.status == "ok" ? 1 : 2);
  for (int i = 0; i < 3; ++i) {
    const auto k = static_cast<std::size_t>(i);
    EXPECT_EQ(floatAt(r, map::kTranslationMm + 2 * i), static_cast<float>(p.translation_mm[k]));
    EXPECT_EQ(floatAt(r, map::kEulerZyxDeg + 2 * i), static_cast<float>(p.euler_zyx_deg[k]));
  }
  EXPECT_EQ(floatAt(r, map::kFitness), static_cast<float>(p.fitness));
  EXPECT_EQ(floatAt(r, map::kRmseMm), static_cast<float>(p.rmse_mm));
  EXPECT_EQ(floatAt(r, map::kLatencyMs), static_cast<float>(p.latency_ms));
  // The pose's 1-sigma: the log's, rounded to float; positive for a part with a covariance.
  ASSERT_EQ(p.has_covariance, p.has_pose);
  for (int i = 0; i < 3; ++i) {
    const auto k = static_cast<std::size_t>(i);
    const float t = floatAt(r, map::kSigmaTranslationMm + 2 * i);
    const float a = floatAt(r, map::kSigmaRotationDeg + 2 * i);
    if (p.has_covariance) {
      EXPECT_EQ(t, static_cast<float>(p.sigma[k]));
      EXPECT_EQ(a, static_cast<float>(p.sigma[3 + k]));
      EXPECT_GT(t, 0.0f);
      EXPECT_GT(a, 0.0f);
    } else {
      EXPECT_TRUE(std::isnan(t));
      EXPECT_TRUE(std::isnan(a));
    }
  }
}

PartRecord loggedPart(const fs::path& db, std::int64_t seq) {
  const PartLog log(db, PartLog::Access::kReadOnly);
  apps::PartQuery q;
  q.after_seq = seq - 1;
  q.limit = 1;
  const std::vector<PartRecord> parts = log.parts(q);
  return parts.empty() ? PartRecord{} : parts[0];
}

TEST(Modbus, RegistersFollowThePartLogAndTheCoilsPauseResumeAndCalibrate) {
  const fs::path dir = test::freshTempDir("modbus");
  const int port = test::freeLoopbackPort();
  const fs::path db = dir / "results.db";
  const fs::path line = test::writeLine(
      dir, "  seed: 14\n  exchange_s: 0.3\n",  // endless
      "  database: results.db\n  modbus:\n    enabled: true\n    port: " + std::to_string(port) +
          "\n    unit_id: 1\n");
  const std::string calib_before = apps::fileChecksum(dir / "calib.yaml");
  test::ChildProcess lscan(test::startProcess(LSCAN_BIN, {"run", "--config", line.string()},
                                              dir / "stdout.txt", dir / "stderr.txt"));
  Plc plc(port);
  ASSERT_TRUE(plc.connect(60)) << test::readText(dir / "stderr.txt");
  std::vector<std::uint16_t> r = waitRegisters(
      plc, [](const auto& x) { return x[map::kLineState] != 0; }, 60);  // after starting
  EXPECT_EQ(r[map::kMapVersion], map::kMapVersionValue);
  EXPECT_EQ(r[map::kRun], 1);
  // Two parts, each read after it was logged.
  for (std::uint32_t seq = 1; seq <= 2; ++seq) {
    r = waitRegisters(
        plc, [&](const auto& x) { return u32At(x, map::kPartSeq) >= seq; }, 90);
    ASSERT_GE(u32At(r, map::kPartSeq), seq) << test::readText(dir / "stderr.txt");
    const PartRecord p = loggedPart(db, u32At(r, map::kPartSeq));
    ASSERT_EQ(p.status, "ok");
    expectRegistersShow(r, p);
    EXPECT_EQ(r[map::kLineState], static_cast<int>(apps::LineState::kRunning));
  }
  // The heartbeat counts seconds.
  const int beat = r[map::kHeartbeat];
  std::this_thread::sleep_for(std::chrono::milliseconds(2200));
  const int beats = (plc.registers()[map::kHeartbeat] - beat + 65536) % 65536;
  EXPECT_GE(beats, 2);
  EXPECT_LE(beats, 3);
  // Another unit id is answered with an exception.
  modbus_set_slave(plc.ctx(), 7);
  std::uint16_t one = 0;
  EXPECT_EQ(modbus_read_registers(plc.ctx(), 0, 1, &one), -1);
  EXPECT_EQ(errno, EMBXGTAR);
  modbus_set_slave(plc.ctx(), 1);
  // The registers are the line's: a write is refused.
  EXPECT_EQ(modbus_write_register(plc.ctx(), map::kPartStatus, 1), -1);
  EXPECT_EQ(errno, EMBXILFUN);

  // Pause: acted on before the next sweep, acknowledged, the coil cleared; no part while paused.
  plc.setCoil(map::kCoilPause);
  r = waitRegisters(
      plc, [](const auto& x) { return x[map::kCommandCount] >= 1; }, 30);
  ASSERT_EQ(r[map::kCommandCount], 1);
  EXPECT_EQ(r[map::kCommandAck], static_cast<int>(apps::LineCommand::kPause));
  EXPECT_EQ(r[map::kCommandResult], 0);
  EXPECT_EQ(r[map::kLineState], static_cast<int>(apps::LineState::kPaused));
  EXPECT_EQ(plc.coil(map::kCoilPause), 0);
  // A part in progress when the pause came is finished; after it, none for three sweeps' time.
  std::this_thread::sleep_for(std::chrono::milliseconds(1500));
  const std::uint32_t paused_at = u32At(plc.registers(), map::kPartSeq);
  std::this_thread::sleep_for(std::chrono::milliseconds(4500));
  EXPECT_EQ(u32At(plc.registers(), map::kPartSeq), paused_at);
  // Resume.
  plc.setCoil(map::kCoilResume);
  r = waitRegisters(
      plc, [](const auto& x) { return x[map::kCommandCount] >= 2; }, 30);
  EXPECT_EQ(r[map::kCommandAck], static_cast<int>(apps::LineCommand::kResume));
  EXPECT_EQ(r[map::kLineState], static_cast<int>(apps::LineState::kRunning));
  r = waitRegisters(
      plc, [&](const auto& x) { return u32At(x, map::kPartSeq) > paused_at; }, 30);
  ASSERT_GT(u32At(r, map::kPartSeq), paused_at);
  expectRegistersShow(r, loggedPart(db, u32At(r, map::kPartSeq)));

  // Calibrate: an on-site calibration between parts, then parts measured with it.
  plc.setCoil(map::kCoilCalibrate);
  r = waitRegisters(
      plc, [](const auto& x) { return x[map::kCommandCount] >= 3; }, 120);
  ASSERT_EQ(r[map::kCommandCount], 3) << test::readText(dir / "stderr.txt");
  EXPECT_EQ(r[map::kCommandAck], static_cast<int>(apps::LineCommand::kCalibrate));
  EXPECT_EQ(r[map::kCommandResult], 0) << test::readText(dir / "stderr.txt");
  EXPECT_EQ(plc.coil(map::kCoilCalibrate), 0);
  const std::uint32_t calibrated_at = u32At(r, map::kPartSeq);
  r = waitRegisters(
      plc, [&](const auto& x) { return u32At(x, map::kPartSeq) > calibrated_at; }, 60);
  const PartRecord after = loggedPart(db, u32At(r, map::kPartSeq));
  ASSERT_EQ(after.status, "ok") << after.reason;
  expectRegistersShow(r, after);
  EXPECT_NE(after.calibration_checksum, calib_before);  // the new calibration's file
  EXPECT_EQ(after.calibration_checksum, apps::fileChecksum(dir / "calib.yaml"));

  lscan.signal(SIGTERM);
  ASSERT_EQ(lscan.finish(60), 0) << test::readText(dir / "stderr.txt");
  const PartLog log(db, PartLog::Access::kReadOnly);
  std::vector<std::string> kinds;
  for (const apps::LineEvent& e : log.events()) {
    if (e.kind != "sweep_start") kinds.push_back(e.kind);  // one per part scanned
  }
  const std::vector<std::string> expected{"line_start", "calibration",           "paused",
                                          "resumed",    "calibration_requested", "calibration",
                                          "line_stop"};
  EXPECT_EQ(kinds, expected);
  fs::remove_all(dir);
}

/// A raw TCP connection to 127.0.0.1:port that writes `bytes` (part of a Modbus request); -1
/// when it cannot connect.
int sendRaw(int port, const std::vector<std::uint8_t>& bytes) {
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  if (::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    return -1;
  }
  EXPECT_EQ(::send(fd, bytes.data(), bytes.size(), MSG_NOSIGNAL),
            static_cast<ssize_t>(bytes.size()));
  return fd;
}

TEST(Modbus, ClientsLeavingOrStallingMidRequestDoNotStopTheServerOrTheLine) {
  const fs::path dir = test::freshTempDir("modbus");
  const int port = test::freeLoopbackPort();
  const fs::path line = test::writeLine(
      dir, "  seed: 15\n  exchange_s: 0.05\n",  // endless
      "  database: results.db\n  modbus:\n    enabled: true\n    port: " + std::to_string(port) +
          "\n");
  test::ChildProcess lscan(test::startProcess(LSCAN_BIN, {"run", "--config", line.string()},
                                              dir / "stdout.txt", dir / "stderr.txt"));
  Plc plc(port);
  ASSERT_TRUE(plc.connect(60)) << test::readText(dir / "stderr.txt");
  std::vector<std::uint16_t> r =
      waitRegisters(plc, [](const auto& x) { return u32At(x, map::kPartSeq) >= 1; }, 120);
  ASSERT_GE(u32At(r, map::kPartSeq), 1u) << test::readText(dir / "stderr.txt");
  const std::uint32_t seq_before = u32At(r, map::kPartSeq);
  // "Read 32 holding registers from 0", transaction 7, unit 1: 12 bytes (MBAP header of 7, then
  // the function code and its 4 bytes).
  const std::vector<std::uint8_t> request{0, 7, 0, 0, 0, 6, 1, 3, 0, 0, 0, map::kRegisterCount};
  // 1. Half a request, then the socket closed.
  for (std::size_t cut : {std::size_t{3}, std::size_t{6}, std::size_t{9}}) {
    const int fd = sendRaw(port, std::vector<std::uint8_t>(request.begin(),
                                                           request.begin() + static_cast<long>(cut)));
    ASSERT_GE(fd, 0);
    ::close(fd);
    Plc next(port);  // the next client is served
    ASSERT_TRUE(next.connect(5));
    EXPECT_EQ(next.registers()[map::kMapVersion], map::kMapVersionValue)
        << "after a request cut at byte " << cut;
  }
  // 2. Half a request, and the client stays (stalls): the others are still served (libmodbus
  // waits for the rest of a request at most its byte timeout, then the server drops that client).
  const int stalled = sendRaw(port, std::vector<std::uint8_t>(request.begin(), request.begin() + 9));
  ASSERT_GE(stalled, 0);
  for (int k = 0; k < 3; ++k) {
    Plc next(port);
    ASSERT_TRUE(next.connect(5));
    EXPECT_EQ(next.registers()[map::kMapVersion], map::kMapVersionValue)
        << "beside a stalled client, read " << k;
    std::this_thread::sleep_for(std::chrono::milliseconds(400));
  }
  // The stalled client was dropped: its socket reads the server's close (0 bytes).
  std::uint8_t byte = 0;
  timeval wait{5, 0};
  ::setsockopt(stalled, SOL_SOCKET, SO_RCVTIMEO, &wait, sizeof wait);
  EXPECT_EQ(::recv(stalled, &byte, 1, 0), 0);
  ::close(stalled);
  // The client connected all along still reads, and the line went on with further parts.
  r = waitRegisters(plc, [&](const auto& x) { return u32At(x, map::kPartSeq) > seq_before; }, 60);
  EXPECT_GT(u32At(r, map::kPartSeq), seq_before);
  const PartRecord p = loggedPart(dir / "results.db", u32At(r, map::kPartSeq));
  expectRegistersShow(r, p);
  lscan.signal(SIGTERM);
  ASSERT_EQ(lscan.finish(60), 0) << test::readText(dir / "stderr.txt");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace lscan
