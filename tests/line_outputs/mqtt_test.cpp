// MQTT against a real mosquitto broker the tests start on a free loopback port: the parts,
// status and stats of a run as the part log holds them; the password path (refused, then the
// backlog delivered at the next start); TLS with certificates the test makes with the openssl
// command (a broker whose certificate does not verify against the CA file is a clear error, the
// line goes on, and once the broker has a right one the backlog arrives); a broker that requires
// client certificates (a wrong one is a clear error, the line goes on, the backlog arrives once
// the cell has a right one); a broker outage during a
// run with nothing lost; two cells into one broker; a cell broker bridged to a plant broker as
// docs/formats.md shows; the last will when lscan dies.
#include <gtest/gtest.h>

#include <algorithm>
#include <functional>
#include <initializer_list>
#include <map>
#include <memory>
#include <set>
#include <string>
#include <string_view>
#include <vector>

#include "apps/line/part_log.hpp"
#include "apps/line/part_message.hpp"
#include "outputs_support.hpp"

namespace lscan {
namespace {

namespace fs = std::filesystem;
using apps::PartLog;
using apps::PartRecord;
using test::Subscriber;

std::string mqttResults(int port, const std::string& cell, const std::string& extra = "") {
  return "  database: results.db\n  cell_id: " + cell +
         "\n  mqtt:\n    enabled: true\n    port: " + std::to_string(port) +
         "\n    reconnect_min_s: 1\n    reconnect_max_s: 2\n" + extra;
}

/// The part messages of a part log, as lscan results --json (and the MQTT publisher) write them.
std::vector<std::string> loggedMessages(const fs::path& db) {
  const PartLog log(db, PartLog::Access::kReadOnly);
  std::vector<std::string> out;
  for (const PartRecord& r : log.parts({})) out.push_back(apps::partMessageJson(r));
  return out;
}

std::string keyOf(const std::string& message) { return test::jsonString(message, "key"); }

/// Every logged part arrived, in order, duplicates only as copies of a message already received
/// (the same key and the same bytes).
void expectEveryPartInOrder(const std::vector<std::string>& received,
                            const std::vector<std::string>& logged) {
  std::map<std::string, std::string> by_key;
  std::vector<std::string> first_seen;
  for (const std::string& m : received) {
    const auto [it, fresh] = by_key.emplace(keyOf(m), m);
    if (fresh) {
      first_seen.push_back(m);
    } else {
      EXPECT_EQ(it->second, m) << "a duplicate that differs";
    }
  }
  ASSERT_EQ(first_seen.size(), logged.size());
  for (std::size_t k = 0; k < logged.size(); ++k) EXPECT_EQ(first_seen[k], logged[k]) << k;
}

TEST(Mqtt, PartsStatusAndStatsArriveAsThePartLogHoldsThem) {
  const fs::path dir = test::freshTempDir("mqtt");
  test::Broker broker(dir);
  Subscriber sub(broker.port(), "lscan/cell-m/#", "watcher", true);
  ASSERT_TRUE(sub.waitSubscribed(1, 10));
  const fs::path line = test::writeLine(dir, "  seed: 3\n  parts: 3\n  exchange_s: 0.2\n",
                                        mqttResults(broker.port(), "cell-m"));
  ASSERT_EQ(test::runLscan({"run", "--config", line.string(), "--as-fast-as-possible", "-q"}, dir),
            0)
      << test::readText(dir / "stderr.txt");
  const std::vector<std::string> logged = loggedMessages(dir / "results.db");
  ASSERT_EQ(logged.size(), 3u);
  ASSERT_TRUE(sub.waitFor(
      [](const auto& m) {
        return test::payloadsOn(m, "/part").size() >= 3 &&
               !test::payloadsOn(m, "/status").empty() &&
               test::payloadsOn(m, "/status").back().find("\"stopped\"") != std::string::npos;
      },
      10));
  const std::vector<Subscriber::Message> got = sub.messages();
  EXPECT_EQ(test::payloadsOn(got, "/part"), logged);  // once each, in order, byte for byte
  EXPECT_EQ(test::lscanOutput({"results", (dir / "results.db").string(), "--json"}, dir),
            logged[0] + "\n" + logged[1] + "\n" + logged[2] + "\n");
  for (const std::string& m : test::payloadsOn(got, "/part")) {
    EXPECT_EQ(test::jsonString(m, "schema"), "lscan.part/1");
  }
  // The status went starting -> calibrating -> running -> stopped.
  std::vector<std::string> states;
  for (const std::string& s : test::payloadsOn(got, "/status")) {
    EXPECT_EQ(test::jsonString(s, "schema"), "lscan.status/1");
    states.push_back(test::jsonString(s, "state"));
  }
  EXPECT_NE(std::find(states.begin(), states.end(), "running"), states.end());
  EXPECT_EQ(states.back(), "stopped");
  const std::vector<std::string> stats = test::payloadsOn(got, "/stats");
  ASSERT_FALSE(stats.empty());
  EXPECT_EQ(test::jsonString(stats.back(), "schema"), "lscan.stats/1");
  // The status is retained: a subscriber that comes later sees "stopped".
  Subscriber late(broker.port(), "lscan/cell-m/status", "late", true);
  ASSERT_TRUE(late.waitFor([](const auto& m) { return !m.empty(); }, 10));
  EXPECT_TRUE(late.messages()[0].retained);
  EXPECT_EQ(test::jsonString(late.messages()[0].payload, "state"), "stopped");
  const PartLog log(dir / "results.db", PartLog::Access::kReadOnly);
  EXPECT_EQ(log.deliveredUpTo("mqtt"), 3);
  fs::remove_all(dir);
}

TEST(Mqtt, AWrongPasswordIsRefusedAndTheBacklogGoesAtTheNextStart) {
  const fs::path dir = test::freshTempDir("mqtt");
  test::writeText(dir / "passwd", "");
  ASSERT_EQ(
      test::finishProcess(test::startProcess("mosquitto_passwd",
                                             {"-b", (dir / "passwd").string(), "cell", "s3cret"},
                                             dir / "pw.out", dir / "pw.err"),
                          30),
      0)
      << test::readText(dir / "pw.err");
  test::Broker broker(dir,
                      "allow_anonymous false\npassword_file " + (dir / "passwd").string() + "\n");
  Subscriber sub(broker.port(), "lscan/cell-p/part", "plant", true, "cell", "s3cret");
  ASSERT_TRUE(sub.waitSubscribed(1, 10));
  const std::string auth = "    username: cell\n    password_file: secret.txt\n";
  const fs::path line = test::writeLine(dir, "  seed: 9\n  parts: 2\n  exchange_s: 0.2\n",
                                        mqttResults(broker.port(), "cell-p", auth));
  // The wrong password: the line runs, nothing is delivered, the parts wait in the part log.
  test::writeText(dir / "secret.txt", "wrong\n");
  ASSERT_EQ(test::runLscan(
                {"run", "--config", line.string(), "--as-fast-as-possible", "--drain-s", "1"}, dir),
            0)
      << test::readText(dir / "stderr.txt");
  EXPECT_NE(test::readText(dir / "stderr.txt").find("2 parts not yet delivered to MQTT"),
            std::string::npos)
      << test::readText(dir / "stderr.txt");
  {
    const PartLog log(dir / "results.db", PartLog::Access::kReadOnly);
    EXPECT_EQ(log.deliveredUpTo("mqtt"), 0);
    bool refused = false;
    for (const apps::LineEvent& e : log.events()) {
      refused |= e.kind == "broker_lost" && e.detail.find("not authorised") != std::string::npos;
    }
    EXPECT_TRUE(refused);
  }
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  EXPECT_TRUE(test::payloadsOn(sub.messages(), "/part").empty());
  // The right password: the backlog of the first run goes first, then this run's parts.
  test::writeText(dir / "secret.txt", "s3cret\n");
  ASSERT_EQ(test::runLscan({"run", "--config", line.string(), "--as-fast-as-possible", "-q"}, dir),
            0)
      << test::readText(dir / "stderr.txt");
  const std::vector<std::string> logged = loggedMessages(dir / "results.db");
  ASSERT_EQ(logged.size(), 4u);
  ASSERT_TRUE(
      sub.waitFor([](const auto& m) { return test::payloadsOn(m, "/part").size() >= 4; }, 10));
  EXPECT_EQ(test::payloadsOn(sub.messages(), "/part"), logged);
  EXPECT_EQ(keyOf(logged[0]), "cell-p/1/1");
  EXPECT_EQ(keyOf(logged[3]), "cell-p/2/2");
  fs::remove_all(dir);
}

/// Runs the openssl command in `dir`; true when it exits 0.
bool openssl(const std::vector<std::string>& args, const fs::path& dir) {
  const int code = test::finishProcess(
      test::startProcess("openssl", args, dir / "openssl.out", dir / "openssl.err"), 60);
  EXPECT_EQ(code, 0) << test::readText(dir / "openssl.err");
  return code == 0;
}

/// A self-signed CA: `name`.key and `name`.crt in `dir`.
bool makeCa(const fs::path& dir, const std::string& name) {
  return openssl({"req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1",
                  "-nodes", "-keyout", (dir / (name + ".key")).string(), "-out",
                  (dir / (name + ".crt")).string(), "-days", "2", "-subj", "/CN=" + name},
                 dir);
}

/// A server certificate for 127.0.0.1 (its subjectAltName, which the client checks) signed by
/// the CA `ca`: `name`.key and `name`.crt in `dir`.
bool makeServerCertificate(const fs::path& dir, const std::string& ca, const std::string& name,
                           const std::string& serial) {
  test::writeText(dir / (name + ".ext"), "subjectAltName = IP:127.0.0.1\n");
  return openssl({"req", "-new", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1",
                  "-nodes", "-keyout", (dir / (name + ".key")).string(), "-out",
                  (dir / (name + ".csr")).string(), "-subj", "/CN=127.0.0.1"},
                 dir) &&
         openssl({"x509", "-req", "-in", (dir / (name + ".csr")).string(), "-CA",
                  (dir / (ca + ".crt")).string(), "-CAkey", (dir / (ca + ".key")).string(),
                  "-set_serial", serial, "-days", "2", "-extfile",
                  (dir / (name + ".ext")).string(), "-out", (dir / (name + ".crt")).string()},
                 dir);
}

/// The broker's certificate and key (server.crt, server.key) from `name`.crt and `name`.key,
/// readable by the broker's own user (mosquitto drops root).
/// The part log's `broker_lost` events whose detail holds every one of `words`.
int brokerLostEventsSaying(const fs::path& db, std::initializer_list<std::string_view> words) {
  int n = 0;
  const PartLog log(db, PartLog::Access::kReadOnly);
  for (const apps::LineEvent& e : log.events()) {
    bool all = e.kind == "broker_lost";
    for (std::string_view w : words) all = all && e.detail.find(w) != std::string::npos;
    n += all;
  }
  return n;
}

/// Waits (up to 90 s) until the run in `dir` has reported 2 parts and its log holds 2 refusals,
/// then checks both and that nothing was delivered to MQTT yet: the line went on while refused.
void expectTwoRefusalsAndPartsLoggedNotDelivered(const fs::path& dir,
                                                 const std::function<int()>& refusals) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(90);
  while ((test::textLines(dir / "stdout.txt").size() < 2 || refusals() < 2) &&
         std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(100));
  }
  // Refused at least twice: the client is retried after a failed attempt.
  ASSERT_GE(refusals(), 2) << test::lscanOutput(
      {"results", (dir / "results.db").string(), "--events"}, dir);
  ASSERT_GE(test::textLines(dir / "stdout.txt").size(), 2u);
  const PartLog log(dir / "results.db", PartLog::Access::kReadOnly);
  EXPECT_EQ(log.deliveredUpTo("mqtt"), 0);
}

void installServerCertificate(const fs::path& dir, const std::string& name) {
  for (const std::string ext : {".crt", ".key"}) {
    fs::copy_file(dir / (name + ext), dir / ("server" + ext),
                  fs::copy_options::overwrite_existing);
    fs::permissions(dir / ("server" + ext), fs::perms::owner_read | fs::perms::owner_write |
                                                fs::perms::group_read | fs::perms::others_read);
  }
}

TEST(Mqtt, OverTlsAWrongCertificateIsAClearErrorAndTheBacklogGoesOnceItIsRight) {
  const fs::path dir = test::freshTempDir("mqtt");
  ASSERT_TRUE(makeCa(dir, "plant-ca"));
  ASSERT_TRUE(makeCa(dir, "other-ca"));
  ASSERT_TRUE(makeServerCertificate(dir, "plant-ca", "good", "1"));
  ASSERT_TRUE(makeServerCertificate(dir, "other-ca", "bad", "2"));
  // First the broker shows a certificate of another CA than the one lscan trusts.
  installServerCertificate(dir, "bad");
  // lscan on the TLS listener; the test's subscriber on a plain one of the same broker, with a
  // persistent session (it gets what was published while it reconnected after a restart).
  const int plain_port = test::freeLoopbackPort();
  test::Broker broker(dir, "cafile " + (dir / "plant-ca.crt").string() + "\ncertfile " +
                               (dir / "server.crt").string() + "\nkeyfile " +
                               (dir / "server.key").string() + "\nlistener " +
                               std::to_string(plain_port) + " 127.0.0.1\nallow_anonymous true\n");
  ASSERT_TRUE(test::waitForListener(plain_port, 10)) << test::readText(dir / "mosquitto.err");
  auto sub = std::make_unique<Subscriber>(plain_port, "lscan/cell-t/part", "plant-tls", false);
  ASSERT_TRUE(sub->waitSubscribed(1, 10));
  const fs::path line = test::writeLine(
      dir, "  seed: 14\n  exchange_s: 0.05\n",  // endless
      mqttResults(broker.port(), "cell-t", "    tls:\n      ca_file: plant-ca.crt\n"));
  test::ChildProcess lscan(test::startProcess(LSCAN_BIN, {"run", "--config", line.string()},
                                              dir / "stdout.txt", dir / "stderr.txt"));
  // The line goes on: parts are logged, none delivered, the refusal is an event saying why.
  const auto tls_refused = [&] {
    return brokerLostEventsSaying(
        dir / "results.db", {"TLS handshake failed", "certificate verify failed", "plant-ca.crt"});
  };
  expectTwoRefusalsAndPartsLoggedNotDelivered(dir, tls_refused);
  if (HasFatalFailure()) return;
  EXPECT_TRUE(sub->messages().empty());
  // The broker gets a certificate of the trusted CA: without a restart, lscan delivers the
  // backlog, in order, then the parts that follow.
  broker.stop();
  installServerCertificate(dir, "good");
  ASSERT_TRUE(broker.start());
  const std::size_t parts_then = test::textLines(dir / "stdout.txt").size();
  ASSERT_TRUE(sub->waitFor([&](const auto& m) { return m.size() >= parts_then + 1; }, 60))
      << test::readText(dir / "stderr.txt");
  lscan.signal(SIGTERM);
  ASSERT_EQ(lscan.finish(60), 0) << test::readText(dir / "stderr.txt");
  const std::vector<std::string> logged = loggedMessages(dir / "results.db");
  ASSERT_TRUE(sub->waitFor(
      [&](const auto& m) {
        std::set<std::string> keys;
        for (const auto& x : m) keys.insert(keyOf(x.payload));
        return keys.size() >= logged.size();
      },
      20));
  expectEveryPartInOrder(test::payloadsOn(sub->messages(), "/part"), logged);
  const PartLog log(dir / "results.db", PartLog::Access::kReadOnly);
  EXPECT_EQ(log.deliveredUpTo("mqtt"), static_cast<std::int64_t>(logged.size()));
  std::printf("[ mqtt ] TLS: %d refusals logged, then %zu parts delivered\n", tls_refused(),
              logged.size());
  sub.reset();
  fs::remove_all(dir);
}

/// A client certificate (TLS client authentication) signed by the CA `ca`: `name`.key and
/// `name`.crt in `dir`.
bool makeClientCertificate(const fs::path& dir, const std::string& ca, const std::string& name,
                           const std::string& serial) {
  test::writeText(dir / (name + ".ext"), "extendedKeyUsage = clientAuth\n");
  return openssl({"req", "-new", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1",
                  "-nodes", "-keyout", (dir / (name + ".key")).string(), "-out",
                  (dir / (name + ".csr")).string(), "-subj", "/CN=" + name},
                 dir) &&
         openssl({"x509", "-req", "-in", (dir / (name + ".csr")).string(), "-CA",
                  (dir / (ca + ".crt")).string(), "-CAkey", (dir / (ca + ".key")).string(),
                  "-set_serial", serial, "-days", "2", "-extfile",
                  (dir / (name + ".ext")).string(), "-out", (dir / (name + ".crt")).string()},
                 dir);
}

/// lscan's client certificate and key (client.crt, client.key) from `name`.crt and `name`.key.
void installClientCertificate(const fs::path& dir, const std::string& name) {
  for (const std::string ext : {".crt", ".key"}) {
    fs::copy_file(dir / (name + ext), dir / ("client" + ext), fs::copy_options::overwrite_existing);
  }
}

TEST(Mqtt, ABrokerRequiringClientCertificatesRefusesAWrongOneClearlyAndTakesTheBacklogOnceRight) {
  const fs::path dir = test::freshTempDir("mqtt");
  ASSERT_TRUE(makeCa(dir, "plant-ca"));
  ASSERT_TRUE(makeCa(dir, "other-ca"));
  ASSERT_TRUE(makeServerCertificate(dir, "plant-ca", "good", "1"));
  ASSERT_TRUE(makeClientCertificate(dir, "plant-ca", "cell-good", "2"));
  ASSERT_TRUE(makeClientCertificate(dir, "other-ca", "cell-bad", "3"));
  installServerCertificate(dir, "good");
  // lscan's certificate is first one of a CA the broker does not trust.
  installClientCertificate(dir, "cell-bad");
  // The TLS listener requires a client certificate signed by plant-ca; the test's subscriber is
  // on a plain listener of the same broker.
  const int plain_port = test::freeLoopbackPort();
  test::Broker broker(dir, "cafile " + (dir / "plant-ca.crt").string() + "\ncertfile " +
                               (dir / "server.crt").string() + "\nkeyfile " +
                               (dir / "server.key").string() +
                               "\nrequire_certificate true\nlistener " +
                               std::to_string(plain_port) + " 127.0.0.1\nallow_anonymous true\n");
  ASSERT_TRUE(test::waitForListener(plain_port, 10)) << test::readText(dir / "mosquitto.err");
  Subscriber sub(plain_port, "lscan/cell-k/part", "plant-mtls", true);
  ASSERT_TRUE(sub.waitSubscribed(1, 10));
  const fs::path line = test::writeLine(
      dir, "  seed: 15\n  exchange_s: 0.05\n",  // endless
      mqttResults(broker.port(), "cell-k",
                  "    tls:\n      ca_file: plant-ca.crt\n      cert_file: client.crt\n"
                  "      key_file: client.key\n"));
  test::ChildProcess lscan(test::startProcess(LSCAN_BIN, {"run", "--config", line.string()},
                                              dir / "stdout.txt", dir / "stderr.txt"));
  // The line goes on: parts are logged, none delivered, each refusal an event saying why.
  const auto refused = [&] {
    return brokerLostEventsSaying(dir / "results.db",
                                  {"before its CONNACK", "unknown ca",
                                   "did not accept the client certificate", "client.crt"});
  };
  expectTwoRefusalsAndPartsLoggedNotDelivered(dir, refused);
  if (HasFatalFailure()) return;
  EXPECT_TRUE(sub.messages().empty());
  // The cell gets a certificate of the plant's CA: at its next attempt (the files are read at
  // each connection) lscan delivers the backlog, in order, then the parts that follow.
  installClientCertificate(dir, "cell-good");
  const std::size_t parts_then = test::textLines(dir / "stdout.txt").size();
  ASSERT_TRUE(sub.waitFor([&](const auto& m) { return m.size() >= parts_then + 1; }, 60))
      << test::readText(dir / "stderr.txt");
  lscan.signal(SIGTERM);
  ASSERT_EQ(lscan.finish(60), 0) << test::readText(dir / "stderr.txt");
  const std::vector<std::string> logged = loggedMessages(dir / "results.db");
  ASSERT_TRUE(sub.waitFor(
      [&](const auto& m) {
        std::set<std::string> keys;
        for (const auto& x : m) keys.insert(keyOf(x.payload));
        return keys.size() >= logged.size();
      },
      20));
  expectEveryPartInOrder(test::payloadsOn(sub.messages(), "/part"), logged);
  const PartLog log(dir / "results.db", PartLog::Access::kReadOnly);
  EXPECT_EQ(log.deliveredUpTo("mqtt"), static_cast<std::int64_t>(logged.size()));
  std::printf("[ mqtt ] client certificates: %d refusals logged, then %zu parts delivered\n",
              refused(), logged.size());
  std::fflush(stdout);
  fs::remove_all(dir);
}

TEST(Mqtt, ABrokerOutageDuringARunLosesNothing) {
  const fs::path dir = test::freshTempDir("mqtt");
  test::Broker broker(dir);
  // A persistent session (QoS 1): what the broker takes while this subscriber reconnects is kept
  // for it. It reconnects 4 s after the outage, lscan after 1 s: the backlog goes to the broker
  // while the subscriber is still away.
  auto sub = std::make_unique<Subscriber>(broker.port(), "lscan/cell-o/part", "plant-mes", false,
                                          "", "", 4);
  ASSERT_TRUE(sub->waitSubscribed(1, 10));
  const fs::path line = test::writeLine(dir, "  seed: 12\n  exchange_s: 0.05\n",  // endless
                                        mqttResults(broker.port(), "cell-o"));
  test::ChildProcess lscan(test::startProcess(LSCAN_BIN, {"run", "--config", line.string()},
                                              dir / "stdout.txt", dir / "stderr.txt"));
  ASSERT_TRUE(sub->waitFor([](const auto& m) { return m.size() >= 2; }, 90))
      << test::readText(dir / "stderr.txt");
  broker.stop();  // the outage
  const std::size_t logged_before = test::textLines(dir / "stdout.txt").size();
  const auto outage_end = std::chrono::steady_clock::now() + std::chrono::seconds(30);
  while (test::textLines(dir / "stdout.txt").size() < logged_before + 2 &&
         std::chrono::steady_clock::now() < outage_end) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
  }
  ASSERT_GE(test::textLines(dir / "stdout.txt").size(), logged_before + 2);  // during the outage
  ASSERT_TRUE(broker.start());
  // Until lscan delivered what it logged during the outage, then one part more.
  const std::size_t parts_then = test::textLines(dir / "stdout.txt").size();
  ASSERT_TRUE(sub->waitFor([&](const auto& m) { return m.size() >= parts_then + 1; }, 60))
      << test::readText(dir / "stderr.txt");
  lscan.signal(SIGTERM);
  ASSERT_EQ(lscan.finish(60), 0) << test::readText(dir / "stderr.txt");
  const std::vector<std::string> logged = loggedMessages(dir / "results.db");
  ASSERT_TRUE(sub->waitFor(
      [&](const auto& m) {
        std::set<std::string> keys;
        for (const auto& x : m) keys.insert(keyOf(x.payload));
        return keys.size() >= logged.size();
      },
      20))
      << [&] {
           std::string got;
           for (const auto& x : sub->messages()) got += keyOf(x.payload) + " ";
           return "logged " + std::to_string(logged.size()) + ", received: " + got + "\n" +
                  test::lscanOutput({"results", (dir / "results.db").string(), "--events"}, dir) +
                  test::readText(dir / "stderr.txt");
         }();
  expectEveryPartInOrder(test::payloadsOn(sub->messages(), "/part"), logged);
  // The broker kept the subscriber's session across its restart (its persistence worked).
  EXPECT_EQ(test::readText(dir / "mosquitto.err").find("Error"), std::string::npos)
      << test::readText(dir / "mosquitto.err");
  const PartLog log(dir / "results.db", PartLog::Access::kReadOnly);
  EXPECT_EQ(log.deliveredUpTo("mqtt"), static_cast<std::int64_t>(logged.size()));
  int lost = 0, connected = 0;
  for (const apps::LineEvent& e : log.events()) {
    lost += e.kind == "broker_lost";
    connected += e.kind == "broker_connected";
  }
  EXPECT_GE(lost, 1);
  EXPECT_GE(connected, 2);
  std::printf("[ mqtt ] %zu parts logged, %zu messages received, %d reconnects of the subscriber\n",
              logged.size(), sub->messages().size(), sub->connects());
  sub.reset();
  fs::remove_all(dir);
}

TEST(Mqtt, TwoCellsIntoOneBrokerEveryPartArrives) {
  const fs::path dir = test::freshTempDir("mqtt");
  test::Broker broker(dir);
  Subscriber sub(broker.port(), "lscan/+/part", "central", true);
  ASSERT_TRUE(sub.waitSubscribed(1, 10));
  std::vector<std::unique_ptr<test::ChildProcess>> cells;
  for (const std::string cell : {"cell-a", "cell-b"}) {
    fs::create_directories(dir / cell);
    const fs::path line = test::writeLine(dir / cell,
                                          "  seed: " + std::string(cell == "cell-a" ? "21" : "22") +
                                              "\n  parts: 3\n  exchange_s: 0.2\n",
                                          mqttResults(broker.port(), cell));
    cells.push_back(std::make_unique<test::ChildProcess>(test::startProcess(
        LSCAN_BIN, {"run", "--config", line.string(), "--as-fast-as-possible", "-q"},
        dir / cell / "stdout.txt", dir / cell / "stderr.txt")));
  }
  for (auto& cell : cells) EXPECT_EQ(cell->finish(300), 0);
  ASSERT_TRUE(sub.waitFor([](const auto& m) { return m.size() >= 6; }, 20));
  for (const std::string cell : {"cell-a", "cell-b"}) {
    std::vector<std::string> of_cell;
    for (const auto& m : sub.messages()) {
      if (m.topic == "lscan/" + cell + "/part") of_cell.push_back(m.payload);
    }
    const std::vector<std::string> logged = loggedMessages(dir / cell / "results.db");
    ASSERT_EQ(logged.size(), 3u);
    EXPECT_EQ(of_cell, logged) << cell;
  }
  EXPECT_EQ(sub.messages().size(), 6u);
  fs::remove_all(dir);
}

TEST(Mqtt, ACellBrokerBridgedToThePlantBrokerAsDocumented) {
  // docs/formats.md, "Many cells, one plant broker": the cell's broker bridges lscan/<cell>/#
  // out to the plant's (here both on loopback, without TLS).
  const fs::path dir = test::freshTempDir("mqtt");
  fs::create_directories(dir / "plant");
  fs::create_directories(dir / "cell");
  test::Broker plant(dir / "plant");
  test::Broker cell_broker(
      dir / "cell",
      "allow_anonymous true\nconnection plant\naddress 127.0.0.1:" + std::to_string(plant.port()) +
          "\nremote_clientid bridge-cell-7\ncleansession "
          "false\nbridge_protocol_version mqttv311\n"
          "try_private true\ntopic lscan/cell-7/# out 1\n");
  Subscriber central(plant.port(), "lscan/+/part", "plant-mes", true);
  ASSERT_TRUE(central.waitSubscribed(1, 10));
  const fs::path line = test::writeLine(dir / "cell", "  seed: 31\n  parts: 2\n  exchange_s: 0.2\n",
                                        mqttResults(cell_broker.port(), "cell-7"));
  ASSERT_EQ(test::runLscan({"run", "--config", line.string(), "--as-fast-as-possible", "-q"},
                           dir / "cell"),
            0)
      << test::readText(dir / "cell" / "stderr.txt");
  const std::vector<std::string> logged = loggedMessages(dir / "cell" / "results.db");
  ASSERT_EQ(logged.size(), 2u);
  ASSERT_TRUE(central.waitFor([](const auto& m) { return m.size() >= 2; }, 20))
      << test::readText(dir / "cell" / "mosquitto.err");
  EXPECT_EQ(test::payloadsOn(central.messages(), "/part"), logged);
  fs::remove_all(dir);
}

TEST(Mqtt, TheLastWillSaysOfflineWhenLscanDies) {
  const fs::path dir = test::freshTempDir("mqtt");
  test::Broker broker(dir);
  Subscriber sub(broker.port(), "lscan/cell-w/status", "watcher", true);
  ASSERT_TRUE(sub.waitSubscribed(1, 10));
  const fs::path line =
      test::writeLine(dir, "  seed: 5\n  exchange_s: 0.05\n", mqttResults(broker.port(), "cell-w"));
  test::ChildProcess lscan(test::startProcess(LSCAN_BIN, {"run", "--config", line.string(), "-q"},
                                              dir / "stdout.txt", dir / "stderr.txt"));
  ASSERT_TRUE(sub.waitFor(
      [](const auto& m) {
        return !m.empty() && test::jsonString(m.back().payload, "state") == "running";
      },
      60));
  lscan.signal(SIGKILL);
  lscan.finish(10);
  ASSERT_TRUE(sub.waitFor(
      [](const auto& m) { return test::jsonString(m.back().payload, "state") == "offline"; }, 30));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace lscan
