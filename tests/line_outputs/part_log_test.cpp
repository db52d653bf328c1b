// The part log on its own: schema and WAL checked with the sqlite3 command-line shell (an
// independent reader), a part round trip, delivery marks, the migration of a schema 1 database
// written by the shell from the documented schema and of a schema 2 database as the previous lscan
// wrote it (parts and delivery marks kept, the covariance columns added), a newer schema refused
// unchanged, paths that
// cannot be created, and a full database (the size cap) that keeps every committed part.
#include "apps/line/part_log.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <thread>
#include <vector>

#include "apps/line/part_message.hpp"
#include "calib/input_error.hpp"
#include "outputs_support.hpp"

namespace lscan {
namespace {

using apps::PartLog;
using apps::PartRecord;
namespace fs = std::filesystem;

/// Runs the sqlite3 shell on `db` with `sql`; its output.
std::string sqlite(const fs::path& db, const std::string& sql) {
  const fs::path dir = db.parent_path();
  const fs::path script = dir / "script.sql";
  test::writeText(script, sql);
  const int code = test::finishProcess(
      test::startProcess("sh",
                         {"-c", "sqlite3 -batch '" + db.string() + "' < '" + script.string() + "'"},
                         dir / "sqlite.out", dir / "sqlite.err"),
      30);
  EXPECT_EQ(code, 0) << test::readText(dir / "sqlite.err");
  return test::readText(dir / "sqlite.out");
}

PartRecord samplePart(int part, bool ok) {
  PartRecord r;
  r.cell_id = "cell-a";
  r.run = 1;
  r.part = part;
  r.logged_unix_ns = 1'797'000'000'000'000'000 + part;
  r.status = ok ? "ok" : "not_registered";
  r.reason = ok ? "" : "too few points, \"quoted\"";
  r.registration = "early";
  r.t_first_ns = 100 * part;
  r.t_last_ns = 100 * part + 50;
  r.frames = 113;
  r.points = 141'000 + part;
  r.has_pose = ok;
  r.translation_mm = {48.25 + part, -201.5, 240.125};
  r.euler_zyx_deg = {-0.0113, 0.0054, -38.7 + part};
  r.fitness = 0.9875;
  r.rmse_mm = 0.0337;
  r.latency_ms = 14.5;
  r.report_json = "{\"part\": " + std::to_string(part) + "}";
  r.calibration_id = "calib.yaml@2026-12-18T08:00:00Z";
  r.calibration_checksum = "0123456789abcdef";
  r.config_checksum = "fedcba9876543210";
  r.lscan_version = "0.1.0";
  r.cloud_path = ok ? "/clouds/run1_part" + std::to_string(part) + ".ply" : "";
  r.has_covariance = ok;
  if (ok) {
    // A symmetric positive definite matrix with distinct, not short, entries (mm^2, mm rad, rad^2).
    for (std::size_t i = 0; i < 6; ++i) {
      for (std::size_t j = 0; j < 6; ++j) {
        const double scale = (i < 3 ? 1.0 : 1e-3) * (j < 3 ? 1.0 : 1e-3);
        r.covariance[6 * i + j] = scale * (i == j ? 0.01 * (1.0 + static_cast<double>(i)) / 3.0
                                                  : 1e-4 / (1.0 + static_cast<double>(i + j)));
      }
    }
    for (std::size_t a = 0; a < 6; ++a) {
      r.sigma[a] = std::sqrt(r.covariance[7 * a]) * (a < 3 ? 1.0 : 180.0 / 3.141592653589793);
    }
  }
  return r;
}

TEST(PartLog, WritesTheDocumentedSchemaInWalModeAndReadsAPartBack) {
  const fs::path dir = test::freshTempDir("partlog");
  const fs::path db = dir / "sub" / "results.db";  // the directory is created
  PartRecord ok = samplePart(7, true);
  PartRecord bad = samplePart(8, false);
  {
    PartLog log(db);
    EXPECT_EQ(log.openedSchemaVersion(), 0);  // a new file
    EXPECT_EQ(log.beginRun("start", 5), 1);
    EXPECT_EQ(log.addPart(ok), 1);
    EXPECT_EQ(log.addPart(bad), 2);
    EXPECT_EQ(log.beginRun("start again", 6), 2);
  }
  // An independent reader: the shell sees the schema version, WAL and the columns.
  EXPECT_EQ(sqlite(db, "SELECT version FROM schema_version;"), "3\n");
  EXPECT_EQ(sqlite(db, "PRAGMA journal_mode;"), "wal\n");
  // The covariance's columns: the 1-sigma as REALs, the matrix as a JSON array of 36 numbers;
  // NULL for the part without a pose.
  EXPECT_EQ(sqlite(db,
                   "SELECT seq, typeof(sigma_tx_mm), typeof(sigma_rz_deg), "
                   "json_array_length(covariance), abs(json_extract(covariance, '$[7]') - "
                   "sigma_ty_mm * sigma_ty_mm) < 1e-15 FROM parts ORDER BY seq;"),
            "1|real|real|36|1\n2|null|null||\n");
  EXPECT_EQ(sqlite(db,
                   "SELECT seq, cell_id, run, part, status, tx_mm, rz_deg, cloud_path FROM "
                   "parts ORDER BY seq;"),
            "1|cell-a|1|7|ok|55.25|-31.7|/clouds/run1_part7.ply\n"
            "2|cell-a|1|8|not_registered|||\n");
  EXPECT_EQ(sqlite(db, "SELECT run, kind, detail FROM events ORDER BY seq;"),
            // Run 1 has no line_stop: the second start says it ended without stopping.
            "1|line_start|start\n2|line_start|start again, previous_run_ended: killed\n");
  // Every field back as written.
  const PartLog log(db, PartLog::Access::kReadOnly);
  const std::vector<PartRecord> parts = log.parts({});
  ASSERT_EQ(parts.size(), 2u);
  const PartRecord& r = parts[0];
  EXPECT_EQ(r.seq, 1);
  EXPECT_EQ(r.cell_id, ok.cell_id);
  EXPECT_EQ(r.part, 7);
  EXPECT_EQ(r.logged_unix_ns, ok.logged_unix_ns);
  EXPECT_EQ(r.reason, ok.reason);
  EXPECT_EQ(r.t_first_ns, ok.t_first_ns);
  EXPECT_EQ(r.points, ok.points);
  EXPECT_TRUE(r.has_pose);
  for (std::size_t i = 0; i < 3; ++i) {
    EXPECT_EQ(r.translation_mm[i], ok.translation_mm[i]);
    EXPECT_EQ(r.euler_zyx_deg[i], ok.euler_zyx_deg[i]);
  }
  EXPECT_EQ(r.fitness, ok.fitness);
  EXPECT_EQ(r.report_json, ok.report_json);
  EXPECT_EQ(r.calibration_id, ok.calibration_id);
  EXPECT_EQ(r.calibration_checksum, ok.calibration_checksum);
  EXPECT_EQ(r.config_checksum, ok.config_checksum);
  EXPECT_EQ(r.cloud_path, ok.cloud_path);
  ASSERT_TRUE(r.has_covariance);
  EXPECT_EQ(r.covariance, ok.covariance);  // exactly: the text round-trips every double
  EXPECT_EQ(r.sigma, ok.sigma);
  EXPECT_FALSE(parts[1].has_covariance);
  EXPECT_FALSE(parts[1].has_pose);
  EXPECT_EQ(parts[1].reason, bad.reason);
  // Queries: by status, after a seq, newest first with a limit.
  apps::PartQuery q;
  q.status = "not_registered";
  ASSERT_EQ(log.parts(q).size(), 1u);
  EXPECT_EQ(log.parts(q)[0].part, 8);
  q = {};
  q.after_seq = 1;
  ASSERT_EQ(log.parts(q).size(), 1u);
  q = {};
  q.newest_first = true;
  q.limit = 1;
  EXPECT_EQ(log.parts(q).at(0).seq, 2);
  q = {};
  q.since_unix_ns = bad.logged_unix_ns;
  EXPECT_EQ(log.parts(q).size(), 1u);
  // The message carries the key and the record's JSON line as is.
  const std::string m = apps::partMessageJson(r);
  EXPECT_EQ(m.rfind("{\"schema\": \"lscan.part/1\", \"key\": \"cell-a/1/7\", \"seq\": 1,", 0), 0u)
      << m;
  EXPECT_NE(m.find("\"report\": {\"part\": 7}}"), std::string::npos) << m;
  EXPECT_NE(apps::partMessageJson(parts[1]).find("\"cloud_path\": null"), std::string::npos);
  EXPECT_NE(apps::partMessageJson(parts[1]).find("\"sigma\": null"), std::string::npos);
  // The message's sigma: the log's doubles, printed to round-trip.
  const std::size_t at = m.find("\"sigma\": {\"tx_mm\": ");
  ASSERT_NE(at, std::string::npos) << m;
  EXPECT_EQ(std::strtod(m.c_str() + at + 20, nullptr), ok.sigma[0]);
  const std::size_t rz = m.find("\"rz_deg\": ", at);
  ASSERT_NE(rz, std::string::npos) << m;
  EXPECT_EQ(std::strtod(m.c_str() + rz + 10, nullptr), ok.sigma[5]);
  fs::remove_all(dir);
}

TEST(PartLog, TwoLinesOpeningOneNewLogAtOnceCreateItOnce) {
  const fs::path dir = test::freshTempDir("partlog");
  for (int round = 0; round < 8; ++round) {
    const fs::path db = dir / ("r" + std::to_string(round) + ".db");
    std::vector<std::string> errors(4);
    std::vector<std::thread> lines;
    for (std::size_t k = 0; k < errors.size(); ++k) {
      lines.emplace_back([&, k] {
        try {
          PartLog log(db);
          log.beginRun("line " + std::to_string(k), 1);
        } catch (const std::exception& e) {
          errors[k] = e.what();
        }
      });
    }
    for (std::thread& t : lines) t.join();
    for (const std::string& e : errors) EXPECT_EQ(e, "");
    EXPECT_EQ(sqlite(db,
                     "SELECT count(*), max(run) FROM events; SELECT count(*) FROM "
                     "schema_version;"),
              "4|4\n1\n");
  }
  fs::remove_all(dir);
}

TEST(PartLog, DeliveryMarksArePerConsumerAndNeverMoveBack) {
  const fs::path dir = test::freshTempDir("partlog");
  PartLog log(dir / "results.db");
  for (int k = 1; k <= 3; ++k) {
    PartRecord r = samplePart(k, true);
    log.addPart(r);
  }
  EXPECT_EQ(log.deliveredUpTo("mqtt"), 0);
  log.setDeliveredUpTo("mqtt", 2);
  log.setDeliveredUpTo("mes", 1);
  log.setDeliveredUpTo("mqtt", 1);  // an old acknowledgement
  EXPECT_EQ(log.deliveredUpTo("mqtt"), 2);
  EXPECT_EQ(log.deliveredUpTo("mes"), 1);
  apps::PartQuery q;
  q.after_seq = log.deliveredUpTo("mqtt");
  ASSERT_EQ(log.parts(q).size(), 1u);  // what the consumer still needs
  EXPECT_EQ(log.parts(q)[0].part, 3);
  EXPECT_EQ(sqlite(dir / "results.db",
                   "SELECT consumer, delivered_seq FROM deliveries ORDER BY "
                   "consumer;"),
            "mes|1\nmqtt|2\n");
  fs::remove_all(dir);
}

// Schema version 1 as docs/formats.md documents it, written by the sqlite3 shell.
constexpr const char* kSchema1Sql = R"sql(
CREATE TABLE schema_version(version INTEGER NOT NULL);
CREATE TABLE parts(seq INTEGER PRIMARY KEY AUTOINCREMENT, cell_id TEXT NOT NULL,
  run INTEGER NOT NULL, part INTEGER NOT NULL, logged_unix_ns INTEGER NOT NULL,
  status TEXT NOT NULL, reason TEXT NOT NULL, registration TEXT NOT NULL,
  t_first_ns INTEGER NOT NULL, t_last_ns INTEGER NOT NULL, frames INTEGER NOT NULL,
  points INTEGER NOT NULL, tx_mm REAL, ty_mm REAL, tz_mm REAL, rx_deg REAL, ry_deg REAL,
  rz_deg REAL, fitness REAL NOT NULL, rmse_mm REAL NOT NULL, latency_ms REAL NOT NULL,
  report_json TEXT NOT NULL, calibration_id TEXT NOT NULL, calibration_checksum TEXT NOT NULL,
  config_checksum TEXT NOT NULL, lscan_version TEXT NOT NULL, UNIQUE(cell_id, run, part));
CREATE INDEX parts_by_time ON parts(logged_unix_ns);
CREATE TABLE events(seq INTEGER PRIMARY KEY AUTOINCREMENT, unix_ns INTEGER NOT NULL,
  run INTEGER NOT NULL, kind TEXT NOT NULL, detail TEXT NOT NULL);
INSERT INTO schema_version(version) VALUES (1);
INSERT INTO events(unix_ns, run, kind, detail) VALUES (1, 1, 'line_start', 'old lscan');
INSERT INTO parts(cell_id, run, part, logged_unix_ns, status, reason, registration, t_first_ns,
  t_last_ns, frames, points, tx_mm, ty_mm, tz_mm, rx_deg, ry_deg, rz_deg, fitness, rmse_mm,
  latency_ms, report_json, calibration_id, calibration_checksum, config_checksum, lscan_version)
  VALUES ('old', 1, 4, 10, 'ok', '', 'global', 1, 2, 100, 1000, 1.5, 2.5, 3.5, 0.1, 0.2, 0.3,
  0.99, 0.03, 20.0, '{"part": 4}', 'c', '00', '11', '0.0.9');
)sql";

TEST(PartLog, MigratesASchema1DatabaseKeepingItsParts) {
  const fs::path dir = test::freshTempDir("partlog");
  const fs::path db = dir / "old.db";
  sqlite(db, kSchema1Sql);
  // Read-only access (lscan results) does not change it and says what to do.
  try {
    const PartLog reader(db, PartLog::Access::kReadOnly);
    ADD_FAILURE() << "an old schema was read without migration";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("schema version 1 (older)"), std::string::npos)
        << e.what();
  }
  {
    PartLog log(db);
    EXPECT_EQ(log.openedSchemaVersion(), 1);
    const std::vector<PartRecord> parts = log.parts({});
    ASSERT_EQ(parts.size(), 1u);
    EXPECT_EQ(parts[0].cell_id, "old");
    EXPECT_EQ(parts[0].translation_mm[1], 2.5);
    EXPECT_EQ(parts[0].cloud_path, "");  // the new column's default
    // The new parts of version 2 work on it, the run counter goes on.
    EXPECT_EQ(log.beginRun("new lscan", 2), 2);
    PartRecord r = samplePart(1, true);
    EXPECT_EQ(log.addPart(r), 2);
    log.setDeliveredUpTo("mqtt", 2);
  }
  EXPECT_EQ(sqlite(db, "SELECT version FROM schema_version;"), "3\n");
  EXPECT_EQ(sqlite(db, "SELECT seq, cell_id, cloud_path FROM parts ORDER BY seq;"),
            "1|old|\n2|cell-a|/clouds/run1_part1.ply\n");
  EXPECT_EQ(sqlite(db, "PRAGMA integrity_check;"), "ok\n");
  fs::remove_all(dir);
}

// Schema version 2 as the lscan before the covariance wrote it: version 1's tables, then its
// migration to 2 (parts.cloud_path, deliveries), with a part, a killed run's sweep_start and a
// delivery mark as a run of it leaves them.
const std::string kSchema2Sql = std::string(kSchema1Sql) + R"sql(
ALTER TABLE parts ADD COLUMN cloud_path TEXT NOT NULL DEFAULT '';
CREATE TABLE deliveries(consumer TEXT PRIMARY KEY, delivered_seq INTEGER NOT NULL,
  updated_unix_ns INTEGER NOT NULL);
UPDATE schema_version SET version = 2;
INSERT INTO events(unix_ns, run, kind, detail) VALUES (3, 2, 'line_start', 'lscan 2');
INSERT INTO parts(cell_id, run, part, logged_unix_ns, status, reason, registration, t_first_ns,
  t_last_ns, frames, points, tx_mm, ty_mm, tz_mm, rx_deg, ry_deg, rz_deg, fitness, rmse_mm,
  latency_ms, report_json, calibration_id, calibration_checksum, config_checksum, lscan_version,
  cloud_path)
  VALUES ('old', 2, 5, 11, 'ok', '', 'early', 3, 4, 110, 1100, 4.5, 5.5, 6.5, 0.4, 0.5, 0.6,
  0.98, 0.04, 21.0, '{"part": 5}', 'c', '00', '11', '0.1.0', '/clouds/run2_part5.ply');
INSERT INTO events(unix_ns, run, kind, detail) VALUES (4, 2, 'sweep_start', 'part 6');
INSERT INTO deliveries(consumer, delivered_seq, updated_unix_ns) VALUES ('mqtt', 2, 12);
)sql";

TEST(PartLog, MigratesASchema2DatabaseAddingTheCovarianceColumns) {
  const fs::path dir = test::freshTempDir("partlog");
  const fs::path db = dir / "v2.db";
  sqlite(db, kSchema2Sql);
  EXPECT_EQ(sqlite(db, "SELECT version FROM schema_version;"), "2\n");
  try {
    const PartLog reader(db, PartLog::Access::kReadOnly);
    ADD_FAILURE() << "schema 2 was read without migration";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("schema version 2 (older): lscan run migrates it to 3"),
              std::string::npos)
        << e.what();
  }
  {
    PartLog log(db);
    EXPECT_EQ(log.openedSchemaVersion(), 2);
    // The killed run 2 is found: its sweep of part 6 was not logged.
    EXPECT_EQ(log.beginRun("lscan 3", 20), 3);
    EXPECT_TRUE(log.previousRun().killed);
    EXPECT_EQ(log.previousRun().interrupted_part, 6);
    EXPECT_EQ(log.deliveredUpTo("mqtt"), 2);  // the mark is kept
    std::vector<PartRecord> parts = log.parts({});
    ASSERT_EQ(parts.size(), 2u);
    EXPECT_EQ(parts[1].cell_id, "old");
    EXPECT_EQ(parts[1].cloud_path, "/clouds/run2_part5.ply");
    EXPECT_TRUE(parts[1].has_pose);
    EXPECT_FALSE(parts[1].has_covariance);  // logged before the covariance: NULL
    EXPECT_NE(apps::partMessageJson(parts[1]).find("\"sigma\": null"), std::string::npos);
    PartRecord r = samplePart(1, true);
    r.run = 3;
    EXPECT_EQ(log.addPart(r), 3);
    parts = log.parts({});
    ASSERT_EQ(parts.size(), 3u);
    ASSERT_TRUE(parts[2].has_covariance);
    EXPECT_EQ(parts[2].covariance, r.covariance);
    EXPECT_EQ(parts[2].sigma, r.sigma);
  }
  EXPECT_EQ(sqlite(db, "SELECT version FROM schema_version;"), "3\n");
  EXPECT_EQ(sqlite(db,
                   "SELECT seq, cell_id, typeof(sigma_tx_mm), json_array_length(covariance) FROM "
                   "parts ORDER BY seq;"),
            "1|old|null|\n2|old|null|\n3|cell-a|real|36\n");
  EXPECT_EQ(sqlite(db, "PRAGMA integrity_check;"), "ok\n");
  // Opened again: nothing to migrate.
  EXPECT_EQ(PartLog(db, PartLog::Access::kReadOnly).openedSchemaVersion(), 3);
  fs::remove_all(dir);
}

TEST(PartLog, RefusesANewerSchemaAndLeavesItUnchanged) {
  const fs::path dir = test::freshTempDir("partlog");
  const fs::path db = dir / "future.db";
  sqlite(db,
         "CREATE TABLE schema_version(version INTEGER NOT NULL); INSERT INTO "
         "schema_version VALUES (4); CREATE TABLE parts(x); CREATE TABLE gadgets(y);");
  const std::string before = apps::fileChecksum(db);
  for (const auto access : {PartLog::Access::kReadWrite, PartLog::Access::kReadOnly}) {
    try {
      PartLog log(db, access);
      ADD_FAILURE() << "a newer schema was opened";
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), db.string());
      EXPECT_EQ(e.field(), "schema_version");
      EXPECT_NE(e.reason().find("schema version 4, newer than this lscan's (3)"), std::string::npos)
          << e.what();
    }
  }
  EXPECT_EQ(apps::fileChecksum(db), before);
  EXPECT_EQ(sqlite(db,
                   "SELECT version FROM schema_version; SELECT name FROM sqlite_master "
                   "WHERE name = 'deliveries';"),
            "4\n");
  fs::remove_all(dir);
}

TEST(PartLog, BadPathsAndForeignFilesAreOneClearError) {
  const fs::path dir = test::freshTempDir("partlog");
  test::writeText(dir / "a_file", "x");
  auto reason = [](const fs::path& p, PartLog::Access access) -> std::string {
    try {
      PartLog log(p, access);
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), p.string());
      return e.reason();
    }
    return "opened";
  };
  // A directory that cannot be created (a file is in the way).
  EXPECT_NE(reason(dir / "a_file" / "results.db", PartLog::Access::kReadWrite)
                .find("cannot create the part log's directory"),
            std::string::npos);
  // A directory where the file should be.
  EXPECT_NE(reason(dir, PartLog::Access::kReadWrite).find("cannot"), std::string::npos);
  // Not an SQLite file.
  test::writeText(dir / "text.db",
                  "this is not a database, but it is long enough to be read "
                  "as a header by SQLite: 0123456789012345678901234567890123");
  EXPECT_NE(reason(dir / "text.db", PartLog::Access::kReadWrite).find("cannot"), std::string::npos);
  // An SQLite database of something else.
  sqlite(dir / "other.db", "CREATE TABLE things(x);");
  EXPECT_NE(reason(dir / "other.db", PartLog::Access::kReadWrite).find("not an lscan part log"),
            std::string::npos);
  // Reading a log that does not exist.
  EXPECT_NE(reason(dir / "missing.db", PartLog::Access::kReadOnly).find("no such part log"),
            std::string::npos);
  EXPECT_FALSE(fs::exists(dir / "missing.db"));
  fs::remove_all(dir);
}

TEST(PartLog, AFullDatabaseFailsThePartAndKeepsEveryCommittedOne) {
  const fs::path dir = test::freshTempDir("partlog");
  const fs::path db = dir / "results.db";
  long committed = 0;
  bool full = false;
  {
    PartLog log(db, PartLog::Access::kReadWrite, 64 * 1024);  // 16 pages
    log.beginRun("small", 1);
    for (int k = 1; k <= 10'000 && !full; ++k) {
      PartRecord r = samplePart(k, true);
      r.report_json = std::string(600, 'x');  // a realistic line's size
      try {
        log.addPart(r);
        ++committed;
      } catch (const apps::PartLogError& e) {
        full = true;
        EXPECT_TRUE(e.full()) << e.what();
        EXPECT_NE(std::string(e.what()).find(db.string() + ": logging part " + std::to_string(k)),
                  std::string::npos)
            << e.what();
      }
    }
    ASSERT_TRUE(full);
    EXPECT_GT(committed, 10);
    // Still readable and consistent through the same connection.
    EXPECT_EQ(static_cast<long>(log.parts({}).size()), committed);
  }
  EXPECT_EQ(sqlite(db, "PRAGMA integrity_check;"), "ok\n");
  EXPECT_EQ(sqlite(db, "SELECT count(*), max(part) FROM parts;"),
            std::to_string(committed) + "|" + std::to_string(committed) + "\n");
  fs::remove_all(dir);
}

}  // namespace
}  // namespace lscan
