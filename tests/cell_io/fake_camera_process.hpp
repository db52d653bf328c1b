#pragma once
// Aravis' fake GigE Vision camera program (arv-fake-gv-camera-0.8) on 127.0.0.1, started and
// stopped by the test. GVCP's port (3956) is one per address and machine: whoever binds it first
// answers every client, so two tests with a fake camera each (in one ctest -j2, or in two build
// trees on one machine) could talk to each other's camera. Every such test therefore holds the
// machine-wide lock GvcpLock while its camera runs (beside the ctest resource lock "gvcp", which
// only orders one ctest's tests), gives its camera a serial of its own (uniqueSerial) and opens
// it by that serial or checks the serial of what it opened.

#include <fcntl.h>
#include <signal.h>
#include <spawn.h>
#include <sys/file.h>
#include <sys/wait.h>
#include <unistd.h>

#include <atomic>
#include <chrono>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "apps/line/genicam_source.hpp"

extern char** environ;

namespace lscan::test {

/// A fake camera serial no other test process has: TAG, this process's id and a counter (at most
/// 15 characters, GigE Vision's limit).
inline std::string uniqueSerial(const std::string& tag) {
  static std::atomic<int> counter{0};
  return "L" + tag.substr(0, 3) + std::to_string(::getpid()) + "-" + std::to_string(counter++);
}

/// GVCP's port on 127.0.0.1 for this process alone, machine-wide: an exclusive flock on a file in
/// /tmp, waited for (up to 10 minutes; another tree's camera test may hold it), released by the
/// destructor or when the process ends in any way.
class GvcpLock {
 public:
  GvcpLock() {
    fd_ = ::open("/tmp/lscan-gvcp-127.0.0.1.lock", O_RDWR | O_CREAT | O_CLOEXEC, 0666);
    if (fd_ < 0) throw std::runtime_error("GvcpLock: cannot open /tmp/lscan-gvcp-127.0.0.1.lock");
    for (int i = 0; i < 6000; ++i) {
      if (::flock(fd_, LOCK_EX | LOCK_NB) == 0) return;
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    ::close(fd_);
    throw std::runtime_error("GvcpLock: another fake camera held GVCP's port for 10 minutes");
  }
  ~GvcpLock() {
    ::flock(fd_, LOCK_UN);
    ::close(fd_);
  }
  GvcpLock(const GvcpLock&) = delete;
  GvcpLock& operator=(const GvcpLock&) = delete;

 private:
  int fd_ = -1;
};

/// The program with the machine's GVCP port to itself (GvcpLock) for its whole life.
class FakeCameraProcess {
 public:
  /// Starts the program; `lost_per_thousand` > 0 drops that share of its GVSP packets.
  explicit FakeCameraProcess(const std::string& serial, int lost_per_thousand = 0)
      : serial_(serial), lost_(lost_per_thousand) {
    start();
  }
  ~FakeCameraProcess() { stop(); }

  void start() {
    std::vector<std::string> args{"arv-fake-gv-camera-0.8", "-i", "127.0.0.1", "-s", serial_};
    if (lost_ > 0) {
      args.push_back("-r");
      args.push_back(std::to_string(lost_));
    }
    std::vector<char*> argv;
    for (std::string& a : args) argv.push_back(a.data());
    argv.push_back(nullptr);
    posix_spawn_file_actions_t actions;
    posix_spawn_file_actions_init(&actions);
    posix_spawn_file_actions_addopen(&actions, 1, "/dev/null", O_WRONLY, 0);
    posix_spawn_file_actions_addopen(&actions, 2, "/dev/null", O_WRONLY, 0);
    if (posix_spawnp(&pid_, argv[0], &actions, nullptr, argv.data(), environ) != 0) pid_ = -1;
    posix_spawn_file_actions_destroy(&actions);
  }

  /// Waits until Aravis' discovery sees the camera (up to 10 s).
  bool waitUntilVisible() const {
    for (int i = 0; i < 100; ++i) {
      for (const apps::CameraInfo& c : apps::listGenicamCameras()) {
        if (c.serial == serial_) return true;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(100));
    }
    return false;
  }

  void stop() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    int status = 0;
    for (int i = 0; i < 200; ++i) {
      if (::waitpid(pid_, &status, WNOHANG) == pid_) {
        pid_ = -1;
        return;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(10));
    }
    ::kill(pid_, SIGKILL);
    ::waitpid(pid_, &status, 0);
    pid_ = -1;
  }

  bool running() const { return pid_ > 0; }
  const std::string& serial() const { return serial_; }

 private:
  GvcpLock gvcp_;  // first: held from before the start to after the stop
  std::string serial_;
  int lost_ = 0;
  pid_t pid_ = -1;
};

}  // namespace lscan::test
