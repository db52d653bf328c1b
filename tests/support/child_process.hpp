#pragma once
// What the tests that run programs share: starting one with its stdout and stderr in files,
// waiting for it with a time limit, a guard that never leaves it running, reading what it wrote,
// and free TCP/UDP ports on 127.0.0.1 for the servers they start.

#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

namespace lscan::test {

inline std::string readText(const std::filesystem::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

/// The file's lines (empty ones too).
inline std::vector<std::string> textLines(const std::filesystem::path& p) {
  std::vector<std::string> out;
  std::ifstream in(p);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

/// The file's non-empty lines.
inline std::vector<std::string> nonEmptyLines(const std::filesystem::path& p) {
  std::vector<std::string> out;
  for (std::string& l : textLines(p)) {
    if (!l.empty()) out.push_back(std::move(l));
  }
  return out;
}

inline void writeText(const std::filesystem::path& p, const std::string& text) {
  std::ofstream(p) << text;
}

/// Starts `program` (looked up in PATH unless it has a slash) with `args`, stdout and stderr to
/// `out` and `err`.
inline pid_t startProcess(const std::string& program, const std::vector<std::string>& args,
                          const std::filesystem::path& out, const std::filesystem::path& err) {
  const pid_t pid = ::fork();
  if (pid == 0) {
    if (std::freopen(out.c_str(), "w", stdout) == nullptr) std::_Exit(126);
    if (std::freopen(err.c_str(), "w", stderr) == nullptr) std::_Exit(126);
    std::vector<char*> argv;
    std::string bin = program;
    argv.push_back(bin.data());
    for (const std::string& a : args) argv.push_back(const_cast<char*>(a.c_str()));
    argv.push_back(nullptr);
    ::execvp(bin.c_str(), argv.data());
    std::_Exit(127);
  }
  return pid;
}

/// Waits for the process (at most timeout_s, then kills it); its exit code, -1 if killed or
/// ended by a signal.
inline int finishProcess(pid_t pid, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int>(timeout_s * 1e3));
  int status = 0;
  while (::waitpid(pid, &status, WNOHANG) == 0) {
    if (std::chrono::steady_clock::now() > deadline) {
      ::kill(pid, SIGKILL);
      ::waitpid(pid, &status, 0);
      return -1;
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

/// A process the test started, killed (SIGKILL) and reaped if the test ends before finish():
/// a failed assertion never leaves it running.
class ChildProcess {
 public:
  explicit ChildProcess(pid_t pid) : pid_(pid) {}
  ~ChildProcess() {
    if (pid_ > 0) {
      ::kill(pid_, SIGKILL);
      int status = 0;
      ::waitpid(pid_, &status, 0);
    }
  }
  ChildProcess(const ChildProcess&) = delete;
  ChildProcess& operator=(const ChildProcess&) = delete;
  void signal(int sig) const { ::kill(pid_, sig); }
  /// finishProcess(); the process is then gone.
  int finish(double timeout_s) {
    const int code = finishProcess(pid_, timeout_s);
    pid_ = -1;
    return code;
  }
  /// SIGKILL and reap; true when it was killed by that signal (not already gone by itself).
  bool kill() {
    ::kill(pid_, SIGKILL);
    int status = 0;
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
    return WIFSIGNALED(status) && WTERMSIG(status) == SIGKILL;
  }

 private:
  pid_t pid_;
};

/// A port on 127.0.0.1 that nothing listens on now (bound to 0 by the kernel, then released).
inline int freeLoopbackPort(int type = SOCK_STREAM) {
  const int fd = ::socket(AF_INET, type, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  if (::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) != 0) {
    ::close(fd);
    throw std::runtime_error("freeLoopbackPort: bind");
  }
  socklen_t n = sizeof a;
  ::getsockname(fd, reinterpret_cast<sockaddr*>(&a), &n);
  ::close(fd);
  return ntohs(a.sin_port);
}

/// True once something accepts TCP connections on 127.0.0.1:port (waits up to timeout_s).
inline bool waitForListener(int port, double timeout_s) {
  const auto deadline = std::chrono::steady_clock::now() +
                        std::chrono::milliseconds(static_cast<int>(timeout_s * 1e3));
  while (std::chrono::steady_clock::now() < deadline) {
    const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
    sockaddr_in a{};
    a.sin_family = AF_INET;
    a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
    a.sin_port = htons(static_cast<std::uint16_t>(port));
    const bool up = ::connect(fd, reinterpret_cast<sockaddr*>(&a), sizeof a) == 0;
    ::close(fd);
    if (up) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

}  // namespace lscan::test
