#pragma once
// Loopback helpers for the device tests (free ports: tests/support/child_process.hpp): a tiny TCP
// server that sends the lines a test gives it (the generic robot line stream's peer).

#include <arpa/inet.h>
#include <netinet/in.h>
#include <poll.h>
#include <sys/socket.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <mutex>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "support/child_process.hpp"

namespace lscan::test {

/// Accepts clients on 127.0.0.1 and writes to the newest one what send() is given.
class LineServer {
 public:
  LineServer() {
    listen_ = ::socket(AF_INET, SOCK_STREAM, 0);
    const int one = 1;
    ::setsockopt(listen_, SOL_SOCKET, SO_REUSEADDR, &one, sizeof one);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    if (::bind(listen_, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0 || ::listen(listen_, 4)) {
      throw std::runtime_error("LineServer: cannot listen");
    }
    socklen_t n = sizeof a;
    ::getsockname(listen_, reinterpret_cast<sockaddr*>(&a), &n);
    port_ = ntohs(a.sin_port);
    thread_ = std::thread([this] {
      while (!stop_) {
        pollfd p{listen_, POLLIN, 0};
        if (::poll(&p, 1, 20) > 0) {
          const int fd = ::accept(listen_, nullptr, nullptr);
          std::lock_guard lock(mutex_);
          if (client_ >= 0) ::close(client_);
          client_ = fd;
          ++clients_;
        }
      }
    });
  }
  ~LineServer() {
    stop_ = true;
    thread_.join();
    if (client_ >= 0) ::close(client_);
    ::close(listen_);
  }
  int port() const { return port_; }
  int clients() {
    std::lock_guard lock(mutex_);
    return clients_;
  }
  /// Waits until a client is connected (up to 5 s).
  bool waitForClient(int n = 1) {
    for (int i = 0; i < 500; ++i) {
      if (clients() >= n) return true;
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    return false;
  }
  void send(const std::string& text) {
    std::lock_guard lock(mutex_);
    if (client_ >= 0) ::send(client_, text.data(), text.size(), MSG_NOSIGNAL);
  }
  void dropClient() {
    std::lock_guard lock(mutex_);
    if (client_ >= 0) ::close(client_);
    client_ = -1;
  }

 private:
  int listen_ = -1;
  int port_ = 0;
  std::mutex mutex_;
  int client_ = -1;
  int clients_ = 0;
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

/// Sends one UDP datagram to 127.0.0.1:port.
inline void sendUdp(int port, const std::string& text) {
  const int fd = ::socket(AF_INET, SOCK_DGRAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  ::sendto(fd, text.data(), text.size(), 0, reinterpret_cast<sockaddr*>(&a), sizeof a);
  ::close(fd);
}

}  // namespace lscan::test
