// `lscan run` into its part log, end to end on the twin: every part's JSON line is in the
// database with its context (lscan results --json and --csv show it), the kept clouds are
// named there, the line's events are logged; bad outputs stop the line before any scanning; a
// full part log (its size cap) stops the line with the reason and leaves a consistent database
// holding exactly the parts that were reported.
#include <gtest/gtest.h>
#include <netinet/in.h>
#include <sys/socket.h>

#include <algorithm>
#include <string>
#include <vector>

#include "apps/line/part_log.hpp"
#include "apps/line/part_message.hpp"
#include "outputs_support.hpp"

namespace lscan {
namespace {

namespace fs = std::filesystem;
using apps::PartLog;
using apps::PartRecord;

TEST(RunPartLog, EveryPartIsLoggedWithItsContextAndKeptCloud) {
  const fs::path dir = test::freshTempDir("runlog");
  const fs::path line = test::writeLine(dir, "  seed: 4\n  parts: 3\n  exchange_s: 0.2\n",
                                        "  database: out/results.db\n  cell_id: cell-7\n");
  const std::vector<std::string> args = {"run",           "--config",
                                         line.string(),   "--as-fast-as-possible",
                                         "--out",         (dir / "parts.jsonl").string(),
                                         "--keep-clouds", (dir / "clouds").string()};
  ASSERT_EQ(test::runLscan(args, dir), 0) << test::readText(dir / "stderr.txt");
  const std::vector<std::string> lines = test::textLines(dir / "parts.jsonl");
  ASSERT_EQ(lines.size(), 3u);
  const PartLog log(dir / "out/results.db", PartLog::Access::kReadOnly);
  const std::vector<PartRecord> parts = log.parts({});
  ASSERT_EQ(parts.size(), 3u);
  for (std::size_t k = 0; k < 3; ++k) {
    const PartRecord& r = parts[k];
    EXPECT_EQ(r.report_json, lines[k]);  // the JSON line, byte for byte
    EXPECT_EQ(r.cell_id, "cell-7");
    EXPECT_EQ(r.run, 1);
    EXPECT_EQ(r.part, static_cast<int>(k + 1));
    EXPECT_EQ(r.status, test::jsonString(lines[k], "status"));
    EXPECT_EQ(r.frames, test::jsonNumber(lines[k], "frames"));
    EXPECT_NEAR(r.fitness, test::jsonNumber(lines[k], "fitness"), 1e-4);
    ASSERT_TRUE(r.has_pose);
    // The pose columns are the line's translation and angles.
    const std::size_t t = lines[k].find("\"translation_mm\": [");
    ASSERT_NE(t, std::string::npos);
    EXPECT_NEAR(r.translation_mm[0], std::strtod(lines[k].c_str() + t + 19, nullptr), 1e-4);
    EXPECT_NEAR(r.euler_zyx_deg[2], test::jsonNumber(lines[k], "rz"), 1e-5);
    EXPECT_EQ(r.calibration_checksum, apps::fileChecksum(dir / "calib.yaml"));
    EXPECT_EQ(r.calibration_id.rfind("calib.yaml@", 0), 0u) << r.calibration_id;
    EXPECT_EQ(r.config_checksum, apps::fileChecksum(line));
    EXPECT_FALSE(r.lscan_version.empty());
    EXPECT_EQ(r.cloud_path,
              (dir / "clouds" / ("run1_part" + std::to_string(k + 1) + ".ply")).string());
    EXPECT_GT(fs::file_size(r.cloud_path), static_cast<std::uintmax_t>(r.points) * 12);
  }
  // One sweep_start per part scanned.
  std::vector<std::string> kinds, sweeps;
  for (const apps::LineEvent& e : log.events()) {
    if (e.kind == "sweep_start") {
      sweeps.push_back(e.detail);
    } else {
      kinds.push_back(e.kind);
    }
  }
  EXPECT_EQ(kinds, (std::vector<std::string>{"line_start", "calibration", "line_stop"}));
  ASSERT_EQ(sweeps.size(), parts.size());
  for (std::size_t k = 0; k < parts.size(); ++k) {
    EXPECT_EQ(sweeps[k], "part " + std::to_string(parts[k].part));
  }
  EXPECT_EQ(log.events().back().detail, "stopped by end of stream");

  // lscan results: JSON lines are the part messages; CSV has a header and a row per part; the
  // table shows the keys; --status filters; --stats counts the hour's parts.
  const std::string json =
      test::lscanOutput({"results", (dir / "out/results.db").string(), "--json"}, dir);
  std::vector<std::string> messages;
  std::istringstream in(json);
  for (std::string l; std::getline(in, l);) messages.push_back(l);
  ASSERT_EQ(messages.size(), 3u) << json;
  for (std::size_t k = 0; k < 3; ++k) {
    EXPECT_EQ(messages[k], apps::partMessageJson(parts[k]));
    EXPECT_NE(messages[k].find("\"report\": " + lines[k] + "}"), std::string::npos);
  }
  const std::string csv =
      test::lscanOutput({"results", (dir / "out/results.db").string(), "--csv"}, dir);
  EXPECT_EQ(std::count(csv.begin(), csv.end(), '\n'), 4) << csv;
  EXPECT_EQ(csv.rfind("seq,key,cell_id,run,part,logged_utc,status,", 0), 0u) << csv;
  EXPECT_NE(csv.find("\n3,cell-7/1/3,cell-7,1,3,"), std::string::npos) << csv;
  const std::string table = test::lscanOutput({"results", (dir / "out/results.db").string()}, dir);
  EXPECT_NE(table.find("cell-7/1/2"), std::string::npos) << table;
  EXPECT_EQ(test::lscanOutput({"results", (dir / "out/results.db").string(), "--status",
                               "not_registered", "--json"},
                              dir),
            "");
  EXPECT_EQ(test::lscanOutput({"results", (dir / "out/results.db").string(), "--since",
                               "2999-01-01T00:00:00Z", "--json"},
                              dir),
            "");
  EXPECT_EQ(test::lscanOutput(
                {"results", (dir / "out/results.db").string(), "--since", "1h", "--json"}, dir),
            json);
  const std::string stats =
      test::lscanOutput({"results", (dir / "out/results.db").string(), "--stats", "--json"}, dir);
  EXPECT_EQ(test::jsonNumber(stats, "parts"), 3.0) << stats;
  EXPECT_EQ(test::jsonNumber(stats, "pass_rate"), 1.0) << stats;

  // A second run into the same log: run 2, the keys stay unique.
  ASSERT_EQ(test::runLscan(args, dir), 0) << test::readText(dir / "stderr.txt");
  const PartLog again(dir / "out/results.db", PartLog::Access::kReadOnly);
  const std::vector<PartRecord> all = again.parts({});
  ASSERT_EQ(all.size(), 6u);
  EXPECT_EQ(apps::partKey(all[3]), "cell-7/2/1");
  fs::remove_all(dir);
}

/// One error line on stderr, exit 1, no --out file, nothing scanned.
void expectRefusedAtStart(const fs::path& dir, const fs::path& line, const std::string& what) {
  const fs::path out = dir / "parts.jsonl";
  fs::remove(out);
  EXPECT_EQ(
      test::runLscan(
          {"run", "--config", line.string(), "--as-fast-as-possible", "--out", out.string()}, dir),
      1);
  const std::string err = test::readText(dir / "stderr.txt");
  EXPECT_EQ(err.rfind("lscan: error: ", 0), 0u) << err;
  EXPECT_NE(err.find(what), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_FALSE(fs::exists(out));
}

TEST(RunPartLog, BadOutputsAreOneErrorBeforeAnyScanning) {
  const fs::path dir = test::freshTempDir("runlog");
  const std::string twin = "  seed: 2\n  parts: 1\n";
  test::writeText(dir / "blocker", "a file");
  // A part log that cannot be created (a file where its directory should be).
  expectRefusedAtStart(dir, test::writeLine(dir, twin, "  database: blocker/results.db\n"),
                       "blocker/results.db: cannot create the part log's directory");
  // A newer schema.
  { PartLog log(dir / "newer.db"); }
  test::finishProcess(
      test::startProcess("sqlite3",
                         {(dir / "newer.db").string(), "UPDATE schema_version SET version = 9"},
                         dir / "sq.out", dir / "sq.err"),
      30);
  expectRefusedAtStart(dir, test::writeLine(dir, twin, "  database: newer.db\n"),
                       "newer.db: schema_version: the part log has schema version 9, newer");
  // A broker address that does not parse, a port out of range: line.yaml's line and key.
  expectRefusedAtStart(dir,
                       test::writeLine(dir, twin,
                                       "  database: r.db\n  mqtt:\n    enabled: true\n    host: "
                                       "\"broker one\"\n"),
                       "line.yaml:16: results.mqtt.host: 'broker one' is not a host name or IP");
  expectRefusedAtStart(dir,
                       test::writeLine(dir, twin,
                                       "  database: r.db\n  modbus:\n    enabled: true\n    "
                                       "port: 70000\n"),
                       "line.yaml:16: results.modbus.port: out of range: 70000");
  // A Modbus port in use (the test holds it).
  const int port = test::freeLoopbackPort();
  const int fd = ::socket(AF_INET, SOCK_STREAM, 0);
  sockaddr_in a{};
  a.sin_family = AF_INET;
  a.sin_addr.s_addr = htonl(INADDR_LOOPBACK);
  a.sin_port = htons(static_cast<std::uint16_t>(port));
  ASSERT_EQ(::bind(fd, reinterpret_cast<sockaddr*>(&a), sizeof a), 0);
  ASSERT_EQ(::listen(fd, 1), 0);
  expectRefusedAtStart(dir,
                       test::writeLine(dir, twin,
                                       "  database: r.db\n  modbus:\n    enabled: true\n    "
                                       "port: " +
                                           std::to_string(port) + "\n"),
                       "line.yaml:16: results.modbus.port: cannot listen on 127.0.0.1:" +
                           std::to_string(port) + ": Address already in use (the port is in use)");
  ::close(fd);
  // A password file that cannot be read.
  expectRefusedAtStart(dir,
                       test::writeLine(dir, twin,
                                       "  database: r.db\n  mqtt:\n    enabled: true\n    "
                                       "username: cell\n    password_file: nothere.txt\n"),
                       "nothere.txt: cannot read the MQTT password");
  fs::remove_all(dir);
}

TEST(RunPartLog, AFullPartLogStopsTheLineAndStaysConsistent) {
  const fs::path dir = test::freshTempDir("runlog");
  // 48 KiB: the schema and a few parts (about 1.5 KiB each with their index entries).
  const fs::path line = test::writeLine(dir, "  seed: 6\n  exchange_s: 0.05\n",  // endless cell
                                        "  database: results.db\n  database_max_mb: 0.046875\n");
  const int code = test::runLscan({"run", "--config", line.string(), "--as-fast-as-possible",
                                   "--out", (dir / "parts.jsonl").string()},
                                  dir, 600);
  const std::string err = test::readText(dir / "stderr.txt");
  EXPECT_EQ(code, 1) << err;
  EXPECT_NE(err.find("lscan: error: the line stopped: " + (dir / "results.db").string() +
                     ": logging part "),
            std::string::npos)
      << err;
  EXPECT_NE(err.find("database or disk is full (the disk or the part log's size cap is full)"),
            std::string::npos)
      << err;
  // The parts reported are the parts committed: the failed one is in neither.
  const std::vector<std::string> lines = test::textLines(dir / "parts.jsonl");
  ASSERT_GE(lines.size(), 2u);
  const PartLog log(dir / "results.db", PartLog::Access::kReadOnly);
  const std::vector<PartRecord> parts = log.parts({});
  ASSERT_EQ(parts.size(), lines.size());
  for (std::size_t k = 0; k < parts.size(); ++k) EXPECT_EQ(parts[k].report_json, lines[k]);
  const std::size_t at = err.find("logging part ");
  EXPECT_EQ(std::atoi(err.c_str() + at + 13), parts.back().part + 1) << err;
  test::finishProcess(
      test::startProcess("sqlite3", {(dir / "results.db").string(), "PRAGMA integrity_check"},
                         dir / "sq.out", dir / "sq.err"),
      30);
  EXPECT_EQ(test::readText(dir / "sq.out"), "ok\n");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace lscan
