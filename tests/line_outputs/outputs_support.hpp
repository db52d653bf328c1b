#pragma once
// What the output tests share (beside tests/support/child_process.hpp): running lscan, a real
// mosquitto broker started and stopped by the test, an MQTT subscriber (libmosquitto), and the
// twin line's files.

#include <mosquitto.h>
#include <netinet/in.h>
#include <signal.h>
#include <sys/socket.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "calib/sensor_model_io.hpp"
#include "sim/scenario.hpp"
#include "support/child_process.hpp"
#include "support/temp_dir.hpp"

namespace lscan::test {

namespace fs = std::filesystem;

/// Runs lscan with `args` in `dir` (stdout.txt, stderr.txt there); its exit code.
inline int runLscan(const std::vector<std::string>& args, const fs::path& dir,
                    double timeout_s = 180) {
  return finishProcess(startProcess(LSCAN_BIN, args, dir / "stdout.txt", dir / "stderr.txt"),
                       timeout_s);
}

/// Runs lscan and returns its stdout (for lscan results).
inline std::string lscanOutput(const std::vector<std::string>& args, const fs::path& dir) {
  const fs::path out = dir / "query_stdout.txt";
  const int code = finishProcess(startProcess(LSCAN_BIN, args, out, dir / "query_stderr.txt"), 60);
  return code == 0 ? readText(out)
                   : "exit " + std::to_string(code) + ": " + readText(dir / "query_stderr.txt");
}

/// Debian's mosquitto broker on 127.0.0.1:<free port>, with a config file the test writes;
/// persistent (its sessions survive a restart). Stopped by stop() or the destructor.
class Broker {
 public:
  /// `extra`: more config lines (e.g. password_file).
  explicit Broker(const fs::path& dir, const std::string& extra = "allow_anonymous true\n")
      : dir_(dir), port_(freeLoopbackPort()) {
    // Started as root, mosquitto drops to its own user: its persistence directory must be
    // writable for that user too, else the sessions are lost on a restart.
    const fs::path store = dir_ / "broker_store";
    fs::create_directories(store);
    fs::permissions(store, fs::perms::all);
    writeText(dir_ / "mosquitto.conf",
              "listener " + std::to_string(port_) + " 127.0.0.1\n" + extra +
                  "persistence true\npersistence_location " + store.string() +
                  "/\nautosave_interval 1\nlog_dest stderr\nlog_type error\nlog_type warning\n");
    start();
  }
  ~Broker() { stop(); }
  Broker(const Broker&) = delete;
  Broker& operator=(const Broker&) = delete;

  int port() const { return port_; }
  bool start() {
    pid_ = startProcess("mosquitto", {"-c", (dir_ / "mosquitto.conf").string()},
                        dir_ / "mosquitto.out", dir_ / "mosquitto.err");
    return waitForListener(port_, 10);
  }
  /// SIGTERM (it saves its persistent sessions), then waits.
  void stop() {
    if (pid_ <= 0) return;
    ::kill(pid_, SIGTERM);
    finishProcess(pid_, 10);
    pid_ = -1;
  }

 private:
  fs::path dir_;
  int port_;
  pid_t pid_ = -1;
};

/// An MQTT subscriber (QoS 1, a persistent session unless `clean`), on its own network thread.
class Subscriber {
 public:
  struct Message {
    std::string topic, payload;
    bool retained = false;
  };
  /// `reconnect_s`: the delay before it reconnects after a lost connection.
  Subscriber(int port, const std::string& topic, const std::string& client_id, bool clean = false,
             const std::string& username = "", const std::string& password = "",
             unsigned reconnect_s = 1)
      : topic_(topic) {
    mosquitto_lib_init();
    client_ = mosquitto_new(client_id.c_str(), clean, this);
    if (!username.empty()) mosquitto_username_pw_set(client_, username.c_str(), password.c_str());
    mosquitto_reconnect_delay_set(client_, reconnect_s, reconnect_s, false);
    mosquitto_connect_callback_set(client_, [](mosquitto* m, void* self, int rc) {
      auto* s = static_cast<Subscriber*>(self);
      if (rc == 0) {
        mosquitto_subscribe(m, nullptr, s->topic_.c_str(), 1);
        std::lock_guard lock(s->mutex_);
        ++s->connects_;
      }
    });
    mosquitto_subscribe_callback_set(client_, [](mosquitto*, void* self, int, int, const int*) {
      auto* s = static_cast<Subscriber*>(self);
      std::lock_guard lock(s->mutex_);
      ++s->subscribed_;
      s->changed_.notify_all();
    });
    mosquitto_message_callback_set(client_, [](mosquitto*, void* self, const mosquitto_message* m) {
      auto* s = static_cast<Subscriber*>(self);
      std::lock_guard lock(s->mutex_);
      s->messages_.push_back(Message{m->topic,
                                     std::string(static_cast<const char*>(m->payload),
                                                 static_cast<std::size_t>(m->payloadlen)),
                                     m->retain});
      s->changed_.notify_all();
    });
    mosquitto_loop_start(client_);
    mosquitto_connect_async(client_, "127.0.0.1", port, 10);
  }
  ~Subscriber() {
    mosquitto_disconnect(client_);
    mosquitto_loop_stop(client_, false);
    mosquitto_destroy(client_);
  }
  /// Waits until subscribed (the n-th time, counting reconnects).
  bool waitSubscribed(int n, double timeout_s) {
    std::unique_lock lock(mutex_);
    return changed_.wait_for(lock, std::chrono::milliseconds(static_cast<int>(timeout_s * 1e3)),
                             [&] { return subscribed_ >= n; });
  }
  /// Waits until `ready(messages)` holds.
  bool waitFor(const std::function<bool(const std::vector<Message>&)>& ready, double timeout_s) {
    std::unique_lock lock(mutex_);
    return changed_.wait_for(lock, std::chrono::milliseconds(static_cast<int>(timeout_s * 1e3)),
                             [&] { return ready(messages_); });
  }
  std::vector<Message> messages() const {
    std::lock_guard lock(mutex_);
    return messages_;
  }
  int connects() const {
    std::lock_guard lock(mutex_);
    return connects_;
  }

 private:
  std::string topic_;
  mosquitto* client_ = nullptr;
  mutable std::mutex mutex_;
  std::condition_variable changed_;
  std::vector<Message> messages_;
  int subscribed_ = 0, connects_ = 0;
};

/// The messages on topics ending in `leaf`.
inline std::vector<std::string> payloadsOn(const std::vector<Subscriber::Message>& messages,
                                           const std::string& leaf) {
  std::vector<std::string> out;
  for (const auto& m : messages) {
    if (m.topic.size() >= leaf.size() &&
        m.topic.compare(m.topic.size() - leaf.size(), leaf.size(), leaf) == 0) {
      out.push_back(m.payload);
    }
  }
  return out;
}

/// A faster sweep (100 mm/s: about 115 frames a part) to keep the tests short.
inline std::string fastScenarioYaml() { return "scan:\n  sweep_speed_mm_s: 100\n"; }

/// The twin's true sensor model, written as the line's calib.yaml (mode: file).
inline void writeTwinModel(const fs::path& path) {
  const sim::Scenario s = sim::defaultScenario();
  calib::SensorModel model;
  model.camera = s.camera.model;
  model.laser_plane = s.laser.plane;
  model.T_end_cam = s.T_end_cam;
  calib::writeSensorModel(path, model);
}

/// A line.yaml in `dir` (with scenario.yaml and calib.yaml written there) for the twin cell;
/// `twin` and `results` are the bodies of those sections (indented by two spaces).
inline fs::path writeLine(const fs::path& dir, const std::string& twin,
                          const std::string& results) {
  writeText(dir / "scenario.yaml", fastScenarioYaml());
  if (!fs::exists(dir / "calib.yaml")) writeTwinModel(dir / "calib.yaml");
  const fs::path line = dir / "line.yaml";
  writeText(line, "format_version: 1\nmodel: " + std::string(LSCAN_SOURCE_DIR) +
                      "/models/prism.stl\ncalibration:\n  file: calib.yaml\n"
                      "twin:\n  scenario: scenario.yaml\n" +
                      twin +
                      "line:\n  stats_interval_s: 1\n  early_registration_first_sweep: "
                      "false\nresults:\n" +
                      results);
  return line;
}

/// The value of `"key": <number>` in a JSON text (first occurrence), NaN when absent.
inline double jsonNumber(const std::string& json, const std::string& key) {
  const std::string k = "\"" + key + "\": ";
  const std::size_t at = json.find(k);
  if (at == std::string::npos) return std::nan("");
  return std::strtod(json.c_str() + at + k.size(), nullptr);
}

/// The value of `"key": "<text>"` (first occurrence, no escapes), "" when absent.
inline std::string jsonString(const std::string& json, const std::string& key) {
  const std::string k = "\"" + key + "\": \"";
  const std::size_t at = json.find(k);
  if (at == std::string::npos) return "";
  const std::size_t end = json.find('"', at + k.size());
  return json.substr(at + k.size(), end - at - k.size());
}

}  // namespace lscan::test
