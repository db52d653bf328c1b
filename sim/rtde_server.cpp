// An RTDE (protocol version 2) controller on loopback, written from UR's RTDE guide.
#include "sim/rtde_server.hpp"
#include "sim/sample_pacing.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <netinet/tcp.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <bit>
#include <cerrno>
#include <chrono>
#include <cmath>
#include <cstring>
#include <mutex>
#include <stdexcept>
#include <thread>
#include <vector>

#include "calib/pose.hpp"

namespace lscan::sim {
namespace {

/// Big-endian writer of one package: [uint16 size][uint8 type][payload].
class Package {
 public:
  explicit Package(char type) : bytes_{0, 0, static_cast<std::uint8_t>(type)} {}
  Package& u8(std::uint8_t v) {
    bytes_.push_back(v);
    return *this;
  }
  Package& u32(std::uint32_t v) {
    for (int s = 24; s >= 0; s -= 8) bytes_.push_back(static_cast<std::uint8_t>(v >> s));
    return *this;
  }
  Package& u64(std::uint64_t v) {
    for (int s = 56; s >= 0; s -= 8) bytes_.push_back(static_cast<std::uint8_t>(v >> s));
    return *this;
  }
  Package& f64(double x) { return u64(std::bit_cast<std::uint64_t>(x)); }
  Package& text(const std::string& s) {
    bytes_.insert(bytes_.end(), s.begin(), s.end());
    return *this;
  }
  const std::vector<std::uint8_t>& finish() {
    bytes_[0] = static_cast<std::uint8_t>(bytes_.size() >> 8);
    bytes_[1] = static_cast<std::uint8_t>(bytes_.size());
    return bytes_;
  }
  void chop() { bytes_.pop_back(); }

 private:
  std::vector<std::uint8_t> bytes_;
};

enum class Output : std::uint8_t { kTimestamp, kTcpPose, kDigitalOutputs, kIntRegister };
struct OutputField {
  Output kind;
  int index = 0;
};

/// The type name of an output variable, or "NOT_FOUND".
std::string lookUp(const std::string& name, OutputField& field) {
  if (name == "timestamp") {
    field = {Output::kTimestamp};
    return "DOUBLE";
  }
  if (name == "actual_TCP_pose") {
    field = {Output::kTcpPose};
    return "VECTOR6D";
  }
  if (name == "actual_digital_output_bits") {
    field = {Output::kDigitalOutputs};
    return "UINT64";
  }
  const std::string prefix = "output_int_register_";
  if (name.rfind(prefix, 0) == 0 && name.size() > prefix.size() && name.size() <= prefix.size() + 2) {
    int index = 0;
    for (std::size_t i = prefix.size(); i < name.size(); ++i) {
      if (name[i] < '0' || name[i] > '9') return "NOT_FOUND";
      index = index * 10 + (name[i] - '0');
    }
    if (index < 48) {
      field = {Output::kIntRegister, index};
      return "INT32";
    }
  }
  return "NOT_FOUND";
}

}  // namespace

struct RtdeServer::Impl {
  RtdeStateSource source;
  RtdeServerOptions options;
  int listen_fd = -1;
  int port = 0;
  std::thread thread;
  std::atomic<bool> stop{false};
  std::atomic<long> sent{0}, accepted{0};
  std::atomic<bool> ended{false};
  std::atomic<bool> drop{false}, backwards{false}, malformed{false};
  std::atomic<std::int64_t> stall_until_ns{0};
  std::atomic<std::int64_t> clock_jump_ns{0};  // added to every timestamp from now on

  // The client (one at a time).
  int client_fd = -1;
  std::vector<std::uint8_t> in;
  bool started = false;
  std::vector<OutputField> recipe;
  std::uint8_t recipe_id = 0;
  double frequency_hz = 125.0;
  std::int64_t last_sent_t_ns = 0;
  bool sent_any = false;
  double last_timestamp_s = 0.0;

  void closeClient() {
    if (client_fd >= 0) ::close(client_fd);
    client_fd = -1;
    in.clear();
    started = false;
    recipe.clear();
    sent_any = false;
  }

  void write(const std::vector<std::uint8_t>& bytes) {
    if (client_fd < 0) return;
    std::size_t done = 0;
    while (done < bytes.size()) {
      const ssize_t n = ::send(client_fd, bytes.data() + done, bytes.size() - done, MSG_NOSIGNAL);
      if (n < 0 && errno == EINTR) continue;
      if (n <= 0) {
        closeClient();
        return;
      }
      done += static_cast<std::size_t>(n);
    }
  }

  void handle(char type, const std::uint8_t* p, std::size_t n) {
    switch (type) {
      case 'V': {
        const bool ok = n == 2 && ((p[0] << 8) | p[1]) == 2 && options.accept_protocol_version_2;
        write(Package('V').u8(ok ? 1 : 0).finish());
        break;
      }
      case 'v':
        write(Package('v').u32(5).u32(11).u32(0).u32(0).finish());
        break;
      case 'O': {
        // v2: double frequency, then the names.
        if (n < 8) {
          write(Package('O').u8(0).finish());
          break;
        }
        std::uint64_t bits = 0;
        for (int i = 0; i < 8; ++i) bits = (bits << 8) | p[i];
        frequency_hz = std::bit_cast<double>(bits);
        const std::string names(reinterpret_cast<const char*>(p + 8), n - 8);
        std::string types;
        recipe.clear();
        bool all_found = true;
        for (std::size_t at = 0; at <= names.size();) {
          std::size_t comma = names.find(',', at);
          if (comma == std::string::npos) comma = names.size();
          OutputField f{Output::kTimestamp};
          const std::string t = lookUp(names.substr(at, comma - at), f);
          all_found = all_found && t != "NOT_FOUND";
          recipe.push_back(f);
          types += (types.empty() ? "" : ",") + t;
          at = comma + 1;
        }
        const bool ok = all_found && frequency_hz > 0.0 && frequency_hz <= 500.0;
        recipe_id = ok ? 1 : 0;
        write(Package('O').u8(recipe_id).text(types).finish());
        break;
      }
      case 'S':
        started = recipe_id != 0;
        write(Package('S').u8(started ? 1 : 0).finish());
        break;
      case 'P':
        started = false;
        write(Package('P').u8(1).finish());
        break;
      default:
        write(Package('M')
                  .u8(static_cast<std::uint8_t>(std::strlen("unknown package")))
                  .text("unknown package")
                  .u8(4)
                  .text("rtde")
                  .u8(1)
                  .finish());
        break;
    }
  }

  void readClient() {
    std::uint8_t chunk[4096];
    const ssize_t n = ::recv(client_fd, chunk, sizeof chunk, MSG_DONTWAIT);
    if (n == 0 || (n < 0 && errno != EAGAIN && errno != EINTR)) {
      closeClient();
      return;
    }
    if (n < 0) return;
    in.insert(in.end(), chunk, chunk + n);
    while (in.size() >= 3) {
      const std::size_t size = (in[0] << 8) | in[1];
      if (size < 3) {
        closeClient();
        return;
      }
      if (in.size() < size) break;
      const std::vector<std::uint8_t> package(in.begin(), in.begin() + static_cast<long>(size));
      in.erase(in.begin(), in.begin() + static_cast<long>(size));
      handle(static_cast<char>(package[2]), package.data() + 3, size - 3);
      if (client_fd < 0) return;
    }
  }

  void acceptClient() {
    const int fd = ::accept4(listen_fd, nullptr, nullptr, SOCK_CLOEXEC);
    if (fd < 0) return;
    closeClient();  // a new connection replaces the old one
    client_fd = fd;
    const int one = 1;
    ::setsockopt(fd, IPPROTO_TCP, TCP_NODELAY, &one, sizeof one);
    ++accepted;
  }

  /// Serves requests until steady time `until_ns`.
  void serveUntil(std::int64_t until_ns) {
    for (;;) {
      if (stop) return;
      if (drop.exchange(false)) closeClient();
      const std::int64_t left = until_ns - steadyClockNs();
      if (left <= 0) return;
      pollfd fds[2] = {{listen_fd, POLLIN, 0}, {client_fd, POLLIN, 0}};
      const int timeout_ms = static_cast<int>(std::min<std::int64_t>(left / 1'000'000 + 1, 20));
      const int rc = ::poll(fds, client_fd >= 0 ? 2 : 1, timeout_ms);
      if (rc <= 0) continue;
      if (fds[0].revents & POLLIN) acceptClient();
      if (client_fd >= 0 && (fds[1].revents & (POLLIN | POLLHUP | POLLERR))) readClient();
    }
  }

  void sendSample(const RtdeRobotState& s) {
    if (client_fd < 0 || !started) return;
    if (steadyClockNs() < stall_until_ns.load()) return;
    // Subsampled to the requested frequency (the controller's loop runs at the source's rate).
    const auto period_ns = static_cast<std::int64_t>(1e9 / frequency_hz);
    if (sent_any && s.t_robot_ns - last_sent_t_ns < period_ns - 1'000'000) return;
    double timestamp_s =
        options.uptime0_s + static_cast<double>(s.t_robot_ns + clock_jump_ns.load()) * 1e-9;
    if (backwards.exchange(false)) timestamp_s = last_timestamp_s - 1.0;
    Package p('U');
    p.u8(recipe_id);
    for (const OutputField& f : recipe) {
      switch (f.kind) {
        case Output::kTimestamp: p.f64(timestamp_s); break;
        case Output::kTcpPose: {
          const Eigen::Vector3d t_m = s.T_base_tcp.translation() * 1e-3;
          const Eigen::Vector3d r = rotationVector(s.T_base_tcp.linear());
          p.f64(t_m.x()).f64(t_m.y()).f64(t_m.z()).f64(r.x()).f64(r.y()).f64(r.z());
          break;
        }
        case Output::kDigitalOutputs: p.u64(s.digital_output_bits); break;
        case Output::kIntRegister:
          p.u32(static_cast<std::uint32_t>(s.output_int_registers[static_cast<std::size_t>(f.index)]));
          break;
      }
    }
    p.finish();
    if (malformed.exchange(false)) {
      p.chop();
      write(p.finish());
    } else {
      write(p.finish());
      last_sent_t_ns = s.t_robot_ns;
      last_timestamp_s = timestamp_s;
      sent_any = true;
    }
    ++sent;
  }

  void run() {
    paceSamples<RtdeRobotState>(
        source, options.pace_epoch_steady_ns, options.pace_t0_robot_ns, stop, ended,
        [this](std::int64_t until_ns) { serveUntil(until_ns); }, [this](const RtdeRobotState& s) { sendSample(s); },
        options.pace_deferred_epoch);
    closeClient();
  }
};

RtdeServer::RtdeServer(RtdeStateSource source, const RtdeServerOptions& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->source = std::move(source);
  impl_->options = options;
  impl_->listen_fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
  if (impl_->listen_fd < 0) throw std::runtime_error("rtde server: socket failed");
  const int one = 1;
  ::setsockopt(impl_->listen_fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(options.port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::bind(impl_->listen_fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0 ||
      ::listen(impl_->listen_fd, 4) != 0) {
    const std::string reason = std::strerror(errno);
    ::close(impl_->listen_fd);
    throw std::runtime_error("rtde server: cannot listen on 127.0.0.1:" +
                             std::to_string(options.port) + ": " + reason);
  }
  sockaddr_in bound{};
  socklen_t length = sizeof bound;
  ::getsockname(impl_->listen_fd, reinterpret_cast<sockaddr*>(&bound), &length);
  impl_->port = ntohs(bound.sin_port);
  impl_->thread = std::thread([this] { impl_->run(); });
}

RtdeServer::~RtdeServer() {
  impl_->stop = true;
  impl_->thread.join();
  ::close(impl_->listen_fd);
}

int RtdeServer::port() const { return impl_->port; }
long RtdeServer::packagesSent() const { return impl_->sent; }
long RtdeServer::clients() const { return impl_->accepted; }
bool RtdeServer::ended() const { return impl_->ended; }
void RtdeServer::dropClient() { impl_->drop = true; }
void RtdeServer::stallFor(int ms) {
  impl_->stall_until_ns = steadyClockNs() + std::int64_t{ms} * 1'000'000;
}
void RtdeServer::sendBackwardsOnce() { impl_->backwards = true; }
void RtdeServer::jumpClockBy(std::int64_t ms) { impl_->clock_jump_ns += ms * 1'000'000; }
void RtdeServer::sendMalformedOnce() { impl_->malformed = true; }

RtdeStateSource twinRtdeSource(const LiveCell& cell, const Eigen::Isometry3d& T_end_tcp,
                               int scan_bit, int scan_register) {
  const std::int64_t count = cell.robotSampleCount();
  return [&cell, T_end_tcp, scan_bit, scan_register, count](std::int64_t j, RtdeRobotState& s) {
    if (count >= 0 && j >= count) return false;
    const calib::RobotSample sample = cell.robotSample(j);
    s.t_robot_ns = sample.t_ns;
    s.T_base_tcp = sample.T_base_end * T_end_tcp;
    s.digital_output_bits = sample.scan_id != calib::kNoScan ? (std::uint64_t{1} << scan_bit) : 0;
    s.output_int_registers.fill(0);
    s.output_int_registers[static_cast<std::size_t>(scan_register)] = sample.scan_id;
    return true;
  };
}

}  // namespace lscan::sim
