#pragma once
/// An MQTT client that publishes (libmosquitto, driven by a network thread of its own): connects
/// in the background, reconnects after a lost or refused connection with exponential back-off,
/// and reports each acknowledged message (QoS 1: the broker's PUBACK; QoS 2: PUBCOMP; QoS 0: once
/// sent). The broker's last will is set before connecting. Every failed attempt is reported with
/// its reason: a TLS handshake that fails (e.g. the broker's certificate does not verify against
/// the CA file) with OpenSSL's, which libmosquitto gives only to its log callback. The thread is
/// lscan's own (not mosquitto_loop_start's) because libmosquitto's own loop gives up for good
/// after some errors (a failed TLS handshake among them). This is the only file that includes mosquitto.h; what to publish
/// and when (the part backlog from the part log) is apps/line/mqtt_forwarder.hpp's.

#include <atomic>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

struct mosquitto;  // libmosquitto's client, in mqtt_publisher.cpp only

namespace lscan::apps {

struct MqttOptions {
  std::string host = "127.0.0.1";
  int port = 1883;
  std::string client_id;
  int keepalive_s = 10;
  std::string username;  ///< "": none
  std::string password;
  std::filesystem::path tls_ca_file;  ///< set: TLS
  std::filesystem::path tls_cert_file, tls_key_file;
  bool tls_insecure = false;
  int reconnect_min_s = 1, reconnect_max_s = 30;
  int max_inflight = 20;
  std::string will_topic;  ///< "": no last will
  std::string will_payload;
  int will_qos = 1;
};

/// What a user can see of the connection.
enum class MqttState : std::uint8_t { kConnecting, kConnected, kLost };
const char* mqttStateName(MqttState state);

class MqttPublisher {
 public:
  /// Called on the client's thread: the connection came up (true) or went (false, with why).
  using ConnectionCallback = std::function<void(bool connected, const std::string& reason)>;
  /// Called on the client's thread with the message id of an acknowledged message.
  using AcknowledgedCallback = std::function<void(int message_id)>;

  /// Starts the client's thread and the first connection attempt (never blocks on the broker).
  /// Throws std::runtime_error when the library refuses the options (e.g. an unreadable TLS
  /// file).
  MqttPublisher(const MqttOptions& options, ConnectionCallback on_connection,
                AcknowledgedCallback on_acknowledged);
  /// Disconnects (cleanly: the broker does not send the last will) and stops the thread.
  ~MqttPublisher();
  MqttPublisher(const MqttPublisher&) = delete;
  MqttPublisher& operator=(const MqttPublisher&) = delete;

  /// Queues a message; its message id (> 0), or 0 when not connected or the library refused it.
  int publish(const std::string& topic, const std::string& payload, int qos, bool retain);
  MqttState state() const { return state_.load(); }
  std::string lastError() const;
  long connects() const { return connects_.load(); }
  long connectionsLost() const { return lost_.load(); }

 private:
  static void onConnect(::mosquitto*, void* self, int rc);
  static void onDisconnect(::mosquitto*, void* self, int rc);
  static void onPublish(::mosquitto*, void* self, int mid);
  static void onLog(::mosquitto*, void* self, int level, const char* text);
  /// The network thread: (re)connect with back-off, run libmosquitto's loop, disconnect at the end.
  void run(const MqttOptions& options);
  void reportFailure(const std::string& reason);

  ::mosquitto* client_ = nullptr;
  ConnectionCallback on_connection_;
  AcknowledgedCallback on_acknowledged_;
  std::atomic<MqttState> state_{MqttState::kConnecting};
  std::atomic<long> connects_{0}, lost_{0};
  mutable std::mutex error_mutex_;
  std::string last_error_;
  std::string tls_error_;  ///< OpenSSL's reason from the log callback, for this attempt
  std::string tls_ca_file_;
  std::string tls_cert_file_;  ///< the client's certificate ("" none)
  int backoff_s_ = 1;  ///< the network thread's: the delay before the next attempt
  std::atomic<bool> stop_{false};
  std::thread thread_;
};

}  // namespace lscan::apps
