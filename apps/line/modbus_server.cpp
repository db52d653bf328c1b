// libmodbus behind ModbusServer: one listening socket, a select() loop over the clients on the
// server's own thread, one register mapping guarded by a mutex.
#include "apps/line/modbus_server.hpp"

#include <modbus.h>
#include <sys/select.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <mutex>
#include <system_error>
#include <thread>
#include <vector>

namespace lscan::apps {

const char* lineStateName(LineState state) {
  switch (state) {
    case LineState::kStarting:
      return "starting";
    case LineState::kRunning:
      return "running";
    case LineState::kPaused:
      return "paused";
    case LineState::kCalibrating:
      return "calibrating";
    case LineState::kFault:
      return "fault";
    case LineState::kStopped:
      return "stopped";
  }
  return "?";
}

namespace {

/// The timeouts of a server-side context. A client that sends half a request is not waited for
/// longer than a second. The response timeout is a client's setting, but libmodbus' server also
/// sleeps for it before each exception it builds itself (a request for an address outside the
/// map, a bad value): at its default of 0.5 s one such request stalled every client and the
/// heartbeat. 1 us is the least it accepts.
void setServerTimeouts(modbus_t* ctx) {
  modbus_set_indication_timeout(ctx, 1, 0);
  modbus_set_response_timeout(ctx, 0, 1);
}

}  // namespace

struct ModbusServer::Impl {
  modbus_t* ctx = nullptr;
  modbus_mapping_t* map = nullptr;
  int listen_fd = -1;
  int port = 0;
  int unit_id = 1;
  mutable std::mutex mutex;  // the mapping
  std::atomic<bool> stop{false};
  std::thread thread;

  void set32(int address, std::uint32_t v) {
    map->tab_registers[address] = static_cast<std::uint16_t>(v >> 16);
    map->tab_registers[address + 1] = static_cast<std::uint16_t>(v & 0xffff);
  }
  /// IEEE 754 bits, the high word first (by hand: libmodbus 3.1.6's modbus_set_float_abcd swaps
  /// the bytes within each word).
  void setFloat(int address, float v) {
    std::uint32_t bits = 0;
    std::memcpy(&bits, &v, sizeof bits);
    set32(address, bits);
  }

  /// Answers one request that libmodbus framed (`n` bytes in `query`, its MBAP header first) on
  /// the socket of `c`.
  void answer(modbus_t* c, const std::uint8_t* query, int n) {
    const int unit = query[6];  // MBAP header: the unit identifier
    const int function = query[7];
    // The registers are the line's to write: the PLC writes coils only.
    const bool writes_registers = function == MODBUS_FC_WRITE_SINGLE_REGISTER ||
                                  function == MODBUS_FC_WRITE_MULTIPLE_REGISTERS ||
                                  function == MODBUS_FC_WRITE_AND_READ_REGISTERS ||
                                  function == MODBUS_FC_MASK_WRITE_REGISTER;
    std::lock_guard lock(mutex);
    if (unit != unit_id && unit != MODBUS_TCP_SLAVE) {
      modbus_reply_exception(c, query, MODBUS_EXCEPTION_GATEWAY_TARGET);
    } else if (writes_registers) {
      modbus_reply_exception(c, query, MODBUS_EXCEPTION_ILLEGAL_FUNCTION);
    } else {
      modbus_reply(c, query, n, map);
    }
  }

  void serve() {
    std::vector<int> clients;
    std::vector<std::uint8_t> query(MODBUS_TCP_MAX_ADU_LENGTH);
    auto next_beat = std::chrono::steady_clock::now() + std::chrono::seconds(1);
    while (!stop.load()) {
      fd_set read_set;
      FD_ZERO(&read_set);
      FD_SET(listen_fd, &read_set);
      int max_fd = listen_fd;
      for (int fd : clients) {
        FD_SET(fd, &read_set);
        max_fd = std::max(max_fd, fd);
      }
      timeval timeout{0, 100'000};
      const int ready = ::select(max_fd + 1, &read_set, nullptr, nullptr, &timeout);
      const auto now = std::chrono::steady_clock::now();
      if (now >= next_beat) {
        std::lock_guard lock(mutex);
        ++map->tab_registers[modbus_map::kHeartbeat];
        next_beat += std::chrono::seconds(1);
      }
      if (ready <= 0) continue;
      if (FD_ISSET(listen_fd, &read_set)) {
        int fd = listen_fd;
        const int client = modbus_tcp_accept(ctx, &fd);
        if (client >= 0) clients.push_back(client);
        modbus_set_socket(ctx, listen_fd);  // accept() left the client's socket in the context
      }
      for (auto it = clients.begin(); it != clients.end();) {
        if (!FD_ISSET(*it, &read_set)) {
          ++it;
          continue;
        }
        modbus_set_socket(ctx, *it);
        const int n = modbus_receive(ctx, query.data());
        if (n > 0) {
          answer(ctx, query.data(), n);
          ++it;
        } else if (n == 0) {
          ++it;  // a request for another device (ignored by libmodbus)
        } else {
          ::close(*it);  // the client closed (or sent garbage)
          it = clients.erase(it);
        }
      }
      modbus_set_socket(ctx, listen_fd);
    }
    for (int fd : clients) ::close(fd);
  }
};

ModbusServer::ModbusServer(const std::string& host, int port, int unit_id)
    : impl_(std::make_unique<Impl>()) {
  Impl& m = *impl_;
  m.port = port;
  m.unit_id = unit_id;
  m.ctx = modbus_new_tcp(host.c_str(), port);
  if (m.ctx == nullptr) {
    throw std::system_error(errno, std::generic_category(), "Modbus: " + host);
  }
  m.map = modbus_mapping_new(modbus_map::kCoilCount, 0, modbus_map::kRegisterCount, 0);
  if (m.map == nullptr) {
    modbus_free(m.ctx);
    throw std::system_error(errno, std::generic_category(), "Modbus: the register mapping");
  }
  m.listen_fd = modbus_tcp_listen(m.ctx, 8);
  if (m.listen_fd < 0) {
    const int e = errno;
    modbus_mapping_free(m.map);
    modbus_free(m.ctx);
    throw std::system_error(e, std::generic_category(),
                            "cannot listen on " + host + ":" + std::to_string(port));
  }
  setServerTimeouts(m.ctx);
  m.map->tab_registers[modbus_map::kMapVersion] = modbus_map::kMapVersionValue;
  m.thread = std::thread([&m] { m.serve(); });
}

ModbusServer::~ModbusServer() {
  impl_->stop.store(true);
  if (impl_->thread.joinable()) impl_->thread.join();
  ::close(impl_->listen_fd);
  modbus_mapping_free(impl_->map);
  modbus_free(impl_->ctx);
}

void ModbusServer::setPart(const ModbusPart& p) {
  std::lock_guard lock(impl_->mutex);
  Impl& m = *impl_;
  m.set32(modbus_map::kPartSeq, p.seq);
  m.set32(modbus_map::kPartId, p.part);
  m.map->tab_registers[modbus_map::kPartStatus] = p.ok ? 1 : 2;
  for (int i = 0; i < 3; ++i) {
    m.setFloat(modbus_map::kTranslationMm + 2 * i, p.translation_mm[i]);
    m.setFloat(modbus_map::kEulerZyxDeg + 2 * i, p.euler_zyx_deg[i]);
  }
  m.setFloat(modbus_map::kFitness, p.fitness);
  m.setFloat(modbus_map::kRmseMm, p.rmse_mm);
  m.setFloat(modbus_map::kLatencyMs, p.latency_ms);
  for (int i = 0; i < 3; ++i) {
    m.setFloat(modbus_map::kSigmaTranslationMm + 2 * i, p.sigma_translation_mm[i]);
    m.setFloat(modbus_map::kSigmaRotationDeg + 2 * i, p.sigma_rotation_deg[i]);
  }
}

void ModbusServer::setLineState(LineState state) {
  std::lock_guard lock(impl_->mutex);
  impl_->map->tab_registers[modbus_map::kLineState] = static_cast<std::uint16_t>(state);
}

void ModbusServer::setRun(std::int64_t run) {
  std::lock_guard lock(impl_->mutex);
  impl_->map->tab_registers[modbus_map::kRun] = static_cast<std::uint16_t>(run & 0xffff);
}

LineCommand ModbusServer::pendingCommand() const {
  std::lock_guard lock(impl_->mutex);
  const std::uint8_t* coils = impl_->map->tab_bits;
  if (coils[modbus_map::kCoilCalibrate] != 0) return LineCommand::kCalibrate;
  if (coils[modbus_map::kCoilPause] != 0) return LineCommand::kPause;
  if (coils[modbus_map::kCoilResume] != 0) return LineCommand::kResume;
  return LineCommand::kNone;
}

void ModbusServer::acknowledge(LineCommand command, bool done) {
  std::lock_guard lock(impl_->mutex);
  Impl& m = *impl_;
  const int coil = command == LineCommand::kCalibrate ? modbus_map::kCoilCalibrate
                   : command == LineCommand::kPause   ? modbus_map::kCoilPause
                                                      : modbus_map::kCoilResume;
  m.map->tab_bits[coil] = 0;
  m.map->tab_registers[modbus_map::kCommandAck] = static_cast<std::uint16_t>(command);
  ++m.map->tab_registers[modbus_map::kCommandCount];
  m.map->tab_registers[modbus_map::kCommandResult] = done ? 0 : 1;
}

void ModbusServer::serveConnection(int fd) {
  modbus_t* c = modbus_new_tcp("127.0.0.1", impl_->port);
  if (c == nullptr) throw std::system_error(errno, std::generic_category(), "Modbus: a context");
  setServerTimeouts(c);
  modbus_set_socket(c, fd);
  std::vector<std::uint8_t> query(MODBUS_TCP_MAX_ADU_LENGTH);
  for (;;) {
    const int n = modbus_receive(c, query.data());
    if (n < 0) break;  // closed, or bytes libmodbus cannot frame
    if (n > 0) impl_->answer(c, query.data(), n);
  }
  modbus_free(c);  // frees the context only: fd stays the caller's
}

int ModbusServer::port() const { return impl_->port; }

}  // namespace lscan::apps
