// libmosquitto behind MqttPublisher: one client and a network thread that connects, runs
// mosquitto_loop() and reconnects with the configured back-off.
#include "apps/line/mqtt_publisher.hpp"

#include <mosquitto.h>

#include <algorithm>
#include <cerrno>
#include <chrono>
#include <cstring>
#include <mutex>
#include <stdexcept>

namespace lscan::apps {
namespace {

std::once_flag g_library_init;

std::string errorText(int rc) {
  return rc == MOSQ_ERR_ERRNO ? std::string(std::strerror(errno))
                              : std::string(mosquitto_strerror(rc));
}

}  // namespace

const char* mqttStateName(MqttState state) {
  switch (state) {
    case MqttState::kConnecting:
      return "connecting";
    case MqttState::kConnected:
      return "connected";
    case MqttState::kLost:
      return "lost";
  }
  return "?";
}

MqttPublisher::MqttPublisher(const MqttOptions& o, ConnectionCallback on_connection,
                             AcknowledgedCallback on_acknowledged)
    : on_connection_(std::move(on_connection)),
      on_acknowledged_(std::move(on_acknowledged)),
      tls_ca_file_(o.tls_ca_file.string()),
      tls_cert_file_(o.tls_cert_file.string()) {
  std::call_once(g_library_init, [] { mosquitto_lib_init(); });
  // A clean session: what was not acknowledged is sent again from the part log's mark.
  client_ = mosquitto_new(o.client_id.c_str(), true, this);
  if (client_ == nullptr) throw std::runtime_error("MQTT: cannot create the client");
  auto check = [this](int rc, const std::string& what) {
    if (rc != MOSQ_ERR_SUCCESS) {
      mosquitto_destroy(client_);
      client_ = nullptr;
      throw std::runtime_error("MQTT: " + what + ": " + errorText(rc));
    }
  };
  check(mosquitto_int_option(client_, MOSQ_OPT_PROTOCOL_VERSION, MQTT_PROTOCOL_V311),
        "protocol version");
  check(mosquitto_int_option(client_, MOSQ_OPT_TCP_NODELAY, 1), "TCP_NODELAY");
  check(mosquitto_max_inflight_messages_set(client_, static_cast<unsigned>(o.max_inflight)),
        "in-flight limit");
  // publish() comes from other threads than the network thread.
  check(mosquitto_threaded_set(client_, true), "threaded use");
  if (!o.username.empty()) {
    check(mosquitto_username_pw_set(client_, o.username.c_str(),
                                    o.password.empty() ? nullptr : o.password.c_str()),
          "user name and password");
  }
  if (!o.tls_ca_file.empty()) {
    const std::string ca = o.tls_ca_file.string();
    const std::string cert = o.tls_cert_file.string();
    const std::string key = o.tls_key_file.string();
    check(mosquitto_tls_set(client_, ca.c_str(), nullptr, cert.empty() ? nullptr : cert.c_str(),
                            key.empty() ? nullptr : key.c_str(), nullptr),
          "TLS files (" + ca + (cert.empty() ? "" : ", " + cert + ", " + key) + ")");
    check(mosquitto_tls_insecure_set(client_, o.tls_insecure), "TLS host name check");
  }
  if (!o.will_topic.empty()) {
    check(mosquitto_will_set(client_, o.will_topic.c_str(), static_cast<int>(o.will_payload.size()),
                             o.will_payload.data(), o.will_qos, true),
          "last will");
  }
  mosquitto_connect_callback_set(client_, &MqttPublisher::onConnect);
  mosquitto_disconnect_callback_set(client_, &MqttPublisher::onDisconnect);
  mosquitto_publish_callback_set(client_, &MqttPublisher::onPublish);
  mosquitto_log_callback_set(client_, &MqttPublisher::onLog);
  // A broker that is down now is retried by the network thread with the back-off.
  thread_ = std::thread([this, o] { run(o); });
}

MqttPublisher::~MqttPublisher() {
  if (client_ == nullptr) return;
  stop_.store(true);
  if (thread_.joinable()) thread_.join();
  mosquitto_destroy(client_);
}

void MqttPublisher::run(const MqttOptions& o) {
  using Clock = std::chrono::steady_clock;
  const int min_s = std::max(1, o.reconnect_min_s);
  const int max_s = std::max(min_s, o.reconnect_max_s);
  backoff_s_ = min_s;
  bool first = true, need_connect = true;
  auto next_attempt = Clock::now();
  const auto retry_later = [&] {
    next_attempt = Clock::now() + std::chrono::seconds(backoff_s_);
    backoff_s_ = std::min(2 * backoff_s_, max_s);
    need_connect = true;
  };
  while (!stop_.load()) {
    if (need_connect) {
      if (Clock::now() < next_attempt) {
        std::this_thread::sleep_for(std::chrono::milliseconds(50));
        continue;
      }
      {
        std::lock_guard lock(error_mutex_);
        tls_error_.clear();
      }
      const int rc = first ? mosquitto_connect_async(client_, o.host.c_str(), o.port,
                                                     o.keepalive_s)
                           : mosquitto_reconnect_async(client_);
      first = false;
      if (rc != MOSQ_ERR_SUCCESS) {
        std::string tls;
        {
          std::lock_guard lock(error_mutex_);
          tls = tls_error_;
        }
        reportFailure(rc == MOSQ_ERR_TLS && !tls.empty()
                          ? "TLS handshake failed: " + tls +
                                " (the broker's certificate checked against " + tls_ca_file_ + ")"
                          : "cannot connect to " + o.host + ":" + std::to_string(o.port) + ": " +
                                errorText(rc));
        retry_later();
        continue;
      }
      need_connect = false;
    }
    if (state_.load() == MqttState::kConnected) backoff_s_ = min_s;
    // Wakes up at once for a publish() (libmosquitto's socket pair) or after 100 ms.
    const int rc = mosquitto_loop(client_, 100, 1);
    if (rc != MOSQ_ERR_SUCCESS) retry_later();  // the disconnect callback has told why
  }
  // A clean disconnect (the broker keeps the retained status and does not send the will): the
  // DISCONNECT packet goes out within the loop, then the socket closes.
  if (mosquitto_disconnect(client_) == MOSQ_ERR_SUCCESS) {
    const auto deadline = Clock::now() + std::chrono::seconds(1);
    while (Clock::now() < deadline && mosquitto_loop(client_, 50, 1) == MOSQ_ERR_SUCCESS) {
    }
  }
}

void MqttPublisher::reportFailure(const std::string& reason) {
  {
    std::lock_guard lock(error_mutex_);
    last_error_ = reason;
  }
  state_.store(MqttState::kLost);
  if (on_connection_) on_connection_(false, reason);
}

void MqttPublisher::onLog(struct mosquitto*, void* self, int level, const char* text) {
  // OpenSSL's reason for a failed handshake reaches only the log (libmosquitto writes it twice),
  // as does a client key that does not match its certificate.
  if (level != MOSQ_LOG_ERR || text == nullptr ||
      (std::strncmp(text, "OpenSSL Error", 13) != 0 &&
       std::strstr(text, "certificate") == nullptr)) {
    return;
  }
  auto* p = static_cast<MqttPublisher*>(self);
  std::lock_guard lock(p->error_mutex_);
  p->tls_error_ = text;
}

int MqttPublisher::publish(const std::string& topic, const std::string& payload, int qos,
                           bool retain) {
  if (state_.load() != MqttState::kConnected) return 0;
  int mid = 0;
  const int rc = mosquitto_publish(client_, &mid, topic.c_str(), static_cast<int>(payload.size()),
                                   payload.data(), qos, retain);
  if (rc != MOSQ_ERR_SUCCESS) {
    std::lock_guard lock(error_mutex_);
    last_error_ = "publishing on " + topic + ": " + errorText(rc);
    return 0;
  }
  return mid;
}

std::string MqttPublisher::lastError() const {
  std::lock_guard lock(error_mutex_);
  return last_error_;
}

void MqttPublisher::onConnect(struct mosquitto*, void* self, int rc) {
  auto* p = static_cast<MqttPublisher*>(self);
  if (rc != 0) {
    const std::string reason = std::string("broker refused: ") + mosquitto_connack_string(rc);
    {
      std::lock_guard lock(p->error_mutex_);
      p->last_error_ = reason;
    }
    p->state_.store(MqttState::kLost);
    if (p->on_connection_) p->on_connection_(false, reason);
    return;
  }
  p->state_.store(MqttState::kConnected);
  ++p->connects_;
  if (p->on_connection_) p->on_connection_(true, "");
}

void MqttPublisher::onDisconnect(struct mosquitto*, void* self, int rc) {
  auto* p = static_cast<MqttPublisher*>(self);
  const bool was_connected = p->state_.exchange(MqttState::kLost) == MqttState::kConnected;
  if (rc == 0) return;  // our own disconnect
  std::string tls;
  {
    std::lock_guard lock(p->error_mutex_);
    tls = p->tls_error_;
  }
  std::string reason =
      (rc == MOSQ_ERR_TLS || rc == MOSQ_ERR_TLS_HANDSHAKE) && !tls.empty()
          ? "TLS handshake failed: " + tls + " (the broker's certificate checked against " +
                p->tls_ca_file_ + ")"
          : "connection lost: " + errorText(rc);
  if (!was_connected && !p->tls_ca_file_.empty() && rc != MOSQ_ERR_TLS &&
      rc != MOSQ_ERR_TLS_HANDSHAKE) {
    // Over TLS 1.3 the broker checks the client's certificate after the client has finished its
    // handshake: a refusal reaches the client as a closed connection before the CONNACK.
    reason = "the broker closed the connection during the TLS set-up, before its CONNACK" +
             (tls.empty() ? std::string() : " (" + tls + ")") +
             (p->tls_cert_file_.empty()
                  ? ": it may require a client certificate (results.mqtt.tls.cert_file and "
                    "key_file)"
                  : ": it did not accept the client certificate " + p->tls_cert_file_ +
                        " (is it signed by a CA of the broker's cafile, and not expired?)");
  }
  {
    std::lock_guard lock(p->error_mutex_);
    p->last_error_ = reason;
  }
  if (was_connected) ++p->lost_;
  if (p->on_connection_) p->on_connection_(false, reason);
}

void MqttPublisher::onPublish(struct mosquitto*, void* self, int mid) {
  auto* p = static_cast<MqttPublisher*>(self);
  if (p->on_acknowledged_) p->on_acknowledged_(mid);
}

}  // namespace lscan::apps
