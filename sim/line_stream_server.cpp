// The generic robot line stream served on loopback (TCP or UDP), paced in real time.
#include "sim/line_stream_server.hpp"
#include "sim/sample_pacing.hpp"

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <chrono>
#include <cstdio>
#include <cstring>
#include <stdexcept>
#include <string>
#include <thread>

namespace lscan::sim {
namespace {

sockaddr_in loopback(int port) {
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  return a;
}

}  // namespace

struct LineStreamServer::Impl {
  LineSampleSource source;
  LineStreamServerOptions options;
  int fd = -1;         // TCP: the listening socket; UDP: the sending one
  int client_fd = -1;  // TCP
  int port = 0;
  std::atomic<bool> stop{false}, ended{false};
  std::atomic<long> sent{0}, clients{0};
  std::string line;
  std::thread thread;

  void closeClient() {
    if (client_fd >= 0) ::close(client_fd);
    client_fd = -1;
  }

  /// Accepts clients (TCP) until steady time `until_ns`.
  void waitUntil(std::int64_t until_ns) {
    for (;;) {
      if (stop) return;
      const std::int64_t left = until_ns - steadyClockNs();
      if (left <= 0) return;
      const int timeout_ms = static_cast<int>(std::min<std::int64_t>(left / 1'000'000 + 1, 20));
      if (options.udp) {
        std::this_thread::sleep_for(std::chrono::milliseconds(
            std::min<std::int64_t>(timeout_ms, std::max<std::int64_t>(1, left / 1'000'000))));
        continue;
      }
      pollfd p{fd, POLLIN, 0};
      if (::poll(&p, 1, timeout_ms) > 0 && (p.revents & POLLIN)) {
        const int c = ::accept4(fd, nullptr, nullptr, SOCK_CLOEXEC);
        if (c >= 0) {
          closeClient();  // a new connection replaces the old one
          client_fd = c;
          ++clients;
        }
      }
    }
  }

  void send(const LineRobotSample& s) {
    line = std::to_string(s.t_robot_ns);
    char buf[40];
    for (const double v : fieldsFromPose(s.T_base_end, options.pose_format, options.unit)) {
      std::snprintf(buf, sizeof buf, ",%.12g", v);
      line += buf;
    }
    line += "," + std::to_string(s.scan_id) + "\n";
    if (options.udp) {
      const sockaddr_in to = loopback(options.port);
      if (::sendto(fd, line.data(), line.size(), 0, reinterpret_cast<const sockaddr*>(&to),
                   sizeof to) == static_cast<ssize_t>(line.size())) {
        ++sent;
      }
      return;
    }
    if (client_fd < 0) return;
    if (::send(client_fd, line.data(), line.size(), MSG_NOSIGNAL) !=
        static_cast<ssize_t>(line.size())) {
      closeClient();  // gone (or too slow to keep up): the next client starts afresh
      return;
    }
    ++sent;
  }

  void run() {
    paceSamples<LineRobotSample>(
        source, options.pace_epoch_steady_ns, options.pace_t0_robot_ns, stop, ended,
        [this](std::int64_t until_ns) { waitUntil(until_ns); },
        [this](const LineRobotSample& s) { send(s); }, options.pace_deferred_epoch);
    closeClient();
  }
};

LineStreamServer::LineStreamServer(LineSampleSource source, const LineStreamServerOptions& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->source = std::move(source);
  impl_->options = options;
  if (options.udp) {
    if (options.port <= 0) throw std::runtime_error("line stream server: UDP needs a port");
    impl_->fd = ::socket(AF_INET, SOCK_DGRAM | SOCK_CLOEXEC, 0);
    if (impl_->fd < 0) throw std::runtime_error("line stream server: socket failed");
    impl_->port = options.port;
  } else {
    impl_->fd = ::socket(AF_INET, SOCK_STREAM | SOCK_CLOEXEC, 0);
    if (impl_->fd < 0) throw std::runtime_error("line stream server: socket failed");
    const int one = 1;
    ::setsockopt(impl_->fd, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    const sockaddr_in a = loopback(options.port);
    if (::bind(impl_->fd, reinterpret_cast<const sockaddr*>(&a), sizeof a) != 0 ||
        ::listen(impl_->fd, 4) != 0) {
      const std::string reason = std::strerror(errno);
      ::close(impl_->fd);
      throw std::runtime_error("line stream server: cannot listen on 127.0.0.1:" +
                               std::to_string(options.port) + ": " + reason);
    }
    sockaddr_in bound{};
    socklen_t length = sizeof bound;
    ::getsockname(impl_->fd, reinterpret_cast<sockaddr*>(&bound), &length);
    impl_->port = ntohs(bound.sin_port);
  }
  impl_->thread = std::thread([this] { impl_->run(); });
}

LineStreamServer::~LineStreamServer() {
  impl_->stop = true;
  impl_->thread.join();
  ::close(impl_->fd);
}

int LineStreamServer::port() const { return impl_->port; }
long LineStreamServer::linesSent() const { return impl_->sent; }
long LineStreamServer::clients() const { return impl_->clients; }
bool LineStreamServer::ended() const { return impl_->ended; }

LineSampleSource twinLineSource(const LiveCell& cell) {
  const std::int64_t count = cell.robotSampleCount();
  return [&cell, count](std::int64_t j, LineRobotSample& s) {
    if (count >= 0 && j >= count) return false;
    const calib::RobotSample sample = cell.robotSample(j);
    s.t_robot_ns = sample.t_ns;
    s.T_base_end = sample.T_base_end;
    s.scan_id = sample.scan_id;
    return true;
  };
}

}  // namespace lscan::sim
