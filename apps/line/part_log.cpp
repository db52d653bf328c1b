// The part log on SQLite: schema, migration, one transaction per part, delivery marks.
#include "apps/line/part_log.hpp"

#include <sqlite3.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <system_error>
#include <thread>

#include "calib/input_error.hpp"

namespace lscan::apps {
namespace {

// Version 1: the parts and events. Version 2 adds the part's cloud file and the consumers'
// delivery marks, version 3 the pose's covariance and per-axis 1-sigma. All are documented in
// docs/formats.md, "The part log".
constexpr const char* kSchema1 = R"sql(
CREATE TABLE schema_version(version INTEGER NOT NULL);
CREATE TABLE parts(
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  cell_id TEXT NOT NULL,
  run INTEGER NOT NULL,
  part INTEGER NOT NULL,
  logged_unix_ns INTEGER NOT NULL,
  status TEXT NOT NULL,
  reason TEXT NOT NULL,
  registration TEXT NOT NULL,
  t_first_ns INTEGER NOT NULL,
  t_last_ns INTEGER NOT NULL,
  frames INTEGER NOT NULL,
  points INTEGER NOT NULL,
  tx_mm REAL, ty_mm REAL, tz_mm REAL,
  rx_deg REAL, ry_deg REAL, rz_deg REAL,
  fitness REAL NOT NULL,
  rmse_mm REAL NOT NULL,
  latency_ms REAL NOT NULL,
  report_json TEXT NOT NULL,
  calibration_id TEXT NOT NULL,
  calibration_checksum TEXT NOT NULL,
  config_checksum TEXT NOT NULL,
  lscan_version TEXT NOT NULL,
  UNIQUE(cell_id, run, part));
CREATE INDEX parts_by_time ON parts(logged_unix_ns);
CREATE TABLE events(
  seq INTEGER PRIMARY KEY AUTOINCREMENT,
  unix_ns INTEGER NOT NULL,
  run INTEGER NOT NULL,
  kind TEXT NOT NULL,
  detail TEXT NOT NULL);
INSERT INTO schema_version(version) VALUES (1);
)sql";

constexpr const char* kMigrate1To2 = R"sql(
ALTER TABLE parts ADD COLUMN cloud_path TEXT NOT NULL DEFAULT '';
CREATE TABLE deliveries(
  consumer TEXT PRIMARY KEY,
  delivered_seq INTEGER NOT NULL,
  updated_unix_ns INTEGER NOT NULL);
UPDATE schema_version SET version = 2;
)sql";

// NULL: no covariance (not registered, or a part logged before version 3).
constexpr const char* kMigrate2To3 = R"sql(
ALTER TABLE parts ADD COLUMN sigma_tx_mm REAL;
ALTER TABLE parts ADD COLUMN sigma_ty_mm REAL;
ALTER TABLE parts ADD COLUMN sigma_tz_mm REAL;
ALTER TABLE parts ADD COLUMN sigma_rx_deg REAL;
ALTER TABLE parts ADD COLUMN sigma_ry_deg REAL;
ALTER TABLE parts ADD COLUMN sigma_rz_deg REAL;
ALTER TABLE parts ADD COLUMN covariance TEXT;
UPDATE schema_version SET version = 3;
)sql";

constexpr const char* kPartColumns =
    "seq, cell_id, run, part, logged_unix_ns, status, reason, registration, t_first_ns, "
    "t_last_ns, frames, points, tx_mm, ty_mm, tz_mm, rx_deg, ry_deg, rz_deg, fitness, rmse_mm, "
    "latency_ms, report_json, calibration_id, calibration_checksum, config_checksum, "
    "lscan_version, cloud_path, sigma_tx_mm, sigma_ty_mm, sigma_tz_mm, sigma_rx_deg, "
    "sigma_ry_deg, sigma_rz_deg, covariance";

/// The covariance as a JSON array of 36 numbers, each printed to round-trip a double exactly.
std::string covarianceText(const std::array<double, 36>& c) {
  std::string s = "[";
  char buf[32];
  for (std::size_t i = 0; i < c.size(); ++i) {
    std::snprintf(buf, sizeof buf, "%.17g", c[i]);
    s += (i ? ", " : "") + std::string(buf);
  }
  return s + "]";
}

/// The 36 numbers of covarianceText; false when the text is not that.
bool parseCovariance(const std::string& text, std::array<double, 36>& out) {
  const char* p = text.c_str();
  while (*p == ' ') ++p;
  if (*p++ != '[') return false;
  for (std::size_t i = 0; i < out.size(); ++i) {
    char* end = nullptr;
    out[i] = std::strtod(p, &end);
    if (end == p) return false;
    p = end;
    while (*p == ' ') ++p;
    if (*p != (i + 1 < out.size() ? ',' : ']')) return false;
    ++p;
  }
  return true;
}

bool isFull(int code) { return (code & 0xff) == SQLITE_FULL; }

/// A prepared statement, finalized on scope exit.
class Statement {
 public:
  Statement(sqlite3* db, const char* sql) : db_(db) {
    if (sqlite3_prepare_v2(db, sql, -1, &stmt_, nullptr) != SQLITE_OK) {
      throw PartLogError(std::string("SQL error: ") + sqlite3_errmsg(db), false);
    }
  }
  ~Statement() { sqlite3_finalize(stmt_); }
  Statement(const Statement&) = delete;
  Statement& operator=(const Statement&) = delete;
  void bind(int i, std::int64_t v) { sqlite3_bind_int64(stmt_, i, v); }
  void bind(int i, double v) { sqlite3_bind_double(stmt_, i, v); }
  void bind(int i, const std::string& v) {
    sqlite3_bind_text(stmt_, i, v.c_str(), static_cast<int>(v.size()), SQLITE_TRANSIENT);
  }
  void bindNull(int i) { sqlite3_bind_null(stmt_, i); }
  /// true: a row; false: done. Throws on error.
  bool step() {
    const int rc = sqlite3_step(stmt_);
    if (rc == SQLITE_ROW) return true;
    if (rc == SQLITE_DONE) return false;
    throw PartLogError(sqlite3_errmsg(db_), isFull(rc));
  }
  std::int64_t integer(int c) const { return sqlite3_column_int64(stmt_, c); }
  double real(int c) const { return sqlite3_column_double(stmt_, c); }
  bool isNull(int c) const { return sqlite3_column_type(stmt_, c) == SQLITE_NULL; }
  std::string text(int c) const {
    const auto* p = reinterpret_cast<const char*>(sqlite3_column_text(stmt_, c));
    return p != nullptr ? std::string(p, static_cast<std::size_t>(sqlite3_column_bytes(stmt_, c)))
                        : std::string();
  }

 private:
  sqlite3* db_;
  sqlite3_stmt* stmt_ = nullptr;
};

PartRecord readPart(const Statement& s) {
  PartRecord r;
  r.seq = s.integer(0);
  r.cell_id = s.text(1);
  r.run = s.integer(2);
  r.part = static_cast<std::int32_t>(s.integer(3));
  r.logged_unix_ns = s.integer(4);
  r.status = s.text(5);
  r.reason = s.text(6);
  r.registration = s.text(7);
  r.t_first_ns = s.integer(8);
  r.t_last_ns = s.integer(9);
  r.frames = s.integer(10);
  r.points = s.integer(11);
  r.has_pose = !s.isNull(12);
  for (int i = 0; i < 3; ++i) {
    r.translation_mm[static_cast<std::size_t>(i)] = s.real(12 + i);
    r.euler_zyx_deg[static_cast<std::size_t>(i)] = s.real(15 + i);
  }
  r.fitness = s.real(18);
  r.rmse_mm = s.real(19);
  r.latency_ms = s.real(20);
  r.report_json = s.text(21);
  r.calibration_id = s.text(22);
  r.calibration_checksum = s.text(23);
  r.config_checksum = s.text(24);
  r.lscan_version = s.text(25);
  r.cloud_path = s.text(26);
  r.has_covariance = !s.isNull(27) && !s.isNull(33) && parseCovariance(s.text(33), r.covariance);
  if (r.has_covariance) {
    for (int i = 0; i < 6; ++i) r.sigma[static_cast<std::size_t>(i)] = s.real(27 + i);
  } else {
    r.covariance.fill(0.0);
  }
  return r;
}

}  // namespace

std::int64_t unixNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

void addRecentSample(std::vector<double>& samples, double value) {
  constexpr std::size_t kRecent = 10'000;
  if (samples.size() >= 2 * kRecent) {
    samples.erase(samples.begin(), samples.begin() + static_cast<std::ptrdiff_t>(kRecent));
  }
  samples.push_back(value);
}

struct PartLog::Impl {
  sqlite3* db = nullptr;
  std::string file;
  ~Impl() {
    if (db != nullptr) sqlite3_close_v2(db);
  }
  /// Runs SQL without results; throws PartLogError naming what failed.
  void exec(const char* sql, const char* what) const {
    char* message = nullptr;
    const int rc = sqlite3_exec(db, sql, nullptr, nullptr, &message);
    if (rc != SQLITE_OK) {
      const std::string m = message != nullptr ? message : sqlite3_errstr(rc);
      sqlite3_free(message);
      throw PartLogError(file + ": " + what + ": " + m, isFull(rc) || isFull(sqlite3_errcode(db)));
    }
  }
  /// Runs `body` in one transaction (BEGIN IMMEDIATE: the write lock first); rolls back on error.
  template <class Body>
  void transaction(const char* what, Body&& body) {
    exec("BEGIN IMMEDIATE", what);
    try {
      body();
      exec("COMMIT", what);
    } catch (const PartLogError& e) {
      sqlite3_exec(db, "ROLLBACK", nullptr, nullptr, nullptr);
      throw PartLogError(std::string(e.what()).rfind(file, 0) == 0
                             ? std::string(e.what())
                             : file + ": " + what + ": " + e.what(),
                         e.full());
    }
  }
};

PartLog::PartLog(const std::filesystem::path& path, Access access, std::int64_t max_bytes,
                 Sync sync)
    : impl_(std::make_unique<Impl>()), path_(path) {
  impl_->file = path.string();
  const std::string& file = impl_->file;
  const bool read_only = access == Access::kReadOnly;
  if (read_only && !std::filesystem::exists(path)) {
    throw InputError(file, 0, "", "no such part log (lscan run writes it: line.results.database)");
  }
  if (!read_only && path.has_parent_path()) {
    std::error_code ec;
    std::filesystem::create_directories(path.parent_path(), ec);
    if (ec) {
      throw InputError(file, 0, "",
                       "cannot create the part log's directory " + path.parent_path().string() +
                           ": " + ec.message());
    }
  }
  const int flags = read_only ? SQLITE_OPEN_READONLY : (SQLITE_OPEN_READWRITE | SQLITE_OPEN_CREATE);
  const int rc = sqlite3_open_v2(file.c_str(), &impl_->db, flags | SQLITE_OPEN_NOMUTEX, nullptr);
  if (rc != SQLITE_OK) {
    const std::string m = impl_->db != nullptr ? sqlite3_errmsg(impl_->db) : sqlite3_errstr(rc);
    throw InputError(file, 0, "", "cannot open the part log: " + m);
  }
  sqlite3_busy_timeout(impl_->db, 5000);
  // Reads and checks the schema version (0: an empty file); throws InputError.
  auto readVersion = [&] {
    int tables = 0;
    {
      Statement s(impl_->db, "SELECT count(*) FROM sqlite_master WHERE type = 'table'");
      if (s.step()) tables = static_cast<int>(s.integer(0));
    }
    bool has_version_table = false;
    {
      Statement s(impl_->db,
                  "SELECT count(*) FROM sqlite_master WHERE type = 'table' AND "
                  "name = 'schema_version'");
      has_version_table = s.step() && s.integer(0) > 0;
    }
    if (tables > 0 && !has_version_table) {
      throw InputError(file, 0, "schema_version",
                       "an SQLite database but not an lscan part log (no schema_version table)");
    }
    int version = 0;
    if (has_version_table) {
      Statement s(impl_->db, "SELECT version FROM schema_version");
      if (!s.step()) throw InputError(file, 0, "schema_version", "the table is empty");
      version = static_cast<int>(s.integer(0));
    }
    if (version > kSchemaVersion) {
      throw InputError(file, 0, "schema_version",
                       "the part log has schema version " + std::to_string(version) +
                           ", newer than this lscan's (" + std::to_string(kSchemaVersion) +
                           "): use a newer lscan or another database");
    }
    if (version < 1 && tables > 0) {
      throw InputError(file, 0, "schema_version",
                       "unknown schema version " + std::to_string(version));
    }
    return version;
  };
  try {
    if (read_only) {
      opened_version_ = readVersion();
      if (opened_version_ < kSchemaVersion) {
        throw InputError(file, 0, "schema_version",
                         "schema version " + std::to_string(opened_version_) +
                             " (older): lscan run migrates it to " +
                             std::to_string(kSchemaVersion) + " when it next opens it");
      }
      return;
    }
    // Checked, created or migrated under the write lock: two lines opening one new log at once
    // create it once; a refused log is left as it was (the WAL switch comes after).
    impl_->exec("BEGIN IMMEDIATE", "opening");
    try {
      opened_version_ = readVersion();
      if (opened_version_ == 0) {
        impl_->exec(kSchema1, "creating the schema");
        impl_->exec(kMigrate1To2, "creating the schema");
        impl_->exec(kMigrate2To3, "creating the schema");
      } else {
        if (opened_version_ <= 1) impl_->exec(kMigrate1To2, "migrating schema 1 to 2");
        if (opened_version_ <= 2) impl_->exec(kMigrate2To3, "migrating schema 2 to 3");
      }
      impl_->exec("COMMIT", "opening");
    } catch (...) {
      sqlite3_exec(impl_->db, "ROLLBACK", nullptr, nullptr, nullptr);
      throw;
    }
    // The switch to WAL needs the file to itself. While another line holds its write lock,
    // SQLite answers SQLITE_BUSY at once, without the busy handler (waiting could deadlock), so
    // the switch is tried again, for as long as the busy timeout.
    for (int attempt = 0;; ++attempt) {
      const int wal = sqlite3_exec(impl_->db, "PRAGMA journal_mode = WAL", nullptr, nullptr, nullptr);
      if (wal == SQLITE_OK) break;
      if (wal != SQLITE_BUSY || attempt >= 1000) {
        impl_->exec("PRAGMA journal_mode = WAL", "setting WAL mode");  // throws with the reason
        break;
      }
      std::this_thread::sleep_for(std::chrono::milliseconds(5));
    }
    // A commit is on disk before the part goes to any network output.
    impl_->exec(sync == Sync::kFull ? "PRAGMA synchronous = FULL" : "PRAGMA synchronous = NORMAL",
                "setting synchronous mode");
    if (max_bytes > 0) {
      int page_size = 4096;
      {
        Statement s(impl_->db, "PRAGMA page_size");
        if (s.step()) page_size = static_cast<int>(s.integer(0));
      }
      const std::string pragma = "PRAGMA max_page_count = " +
                                 std::to_string(std::max<std::int64_t>(1, max_bytes / page_size));
      impl_->exec(pragma.c_str(), "setting the size cap");
    }
  } catch (const PartLogError& e) {
    throw InputError(file, 0, "", std::string("cannot use the part log: ") + e.what());
  }
}

PartLog::~PartLog() = default;

std::int64_t PartLog::beginRun(const std::string& detail, std::int64_t unix_ns) {
  std::int64_t run = 0;
  previous_run_ = PreviousRun{};
  impl_->transaction("logging the line's start", [&] {
    PreviousRun previous;
    {
      Statement s(impl_->db, "SELECT COALESCE(MAX(run), 0) FROM events");
      if (s.step()) previous.run = s.integer(0);
    }
    run = previous.run + 1;
    if (previous.run > 0) {
      Statement s(impl_->db,
                  "SELECT COUNT(*) FROM events WHERE run = ? AND kind = 'line_stop'");
      s.bind(1, previous.run);
      previous.killed = s.step() && s.integer(0) == 0;
    }
    if (previous.killed) {
      // The last sweep it began, if its part was not logged.
      std::string sweep;
      {
        Statement s(impl_->db,
                    "SELECT detail FROM events WHERE run = ? AND kind = 'sweep_start' "
                    "ORDER BY seq DESC LIMIT 1");
        s.bind(1, previous.run);
        if (s.step()) sweep = s.text(0);
      }
      if (sweep.rfind("part ", 0) == 0) {
        const auto part = static_cast<std::int32_t>(std::strtol(sweep.c_str() + 5, nullptr, 10));
        Statement s(impl_->db, "SELECT COUNT(*) FROM parts WHERE run = ? AND part = ?");
        s.bind(1, previous.run);
        s.bind(2, static_cast<std::int64_t>(part));
        if (s.step() && s.integer(0) == 0) previous.interrupted_part = part;
      }
      if (previous.interrupted_part >= 0) {
        Statement s(impl_->db,
                    "INSERT INTO events(unix_ns, run, kind, detail) VALUES (?, ?, "
                    "'part_interrupted', ?)");
        s.bind(1, unix_ns);
        s.bind(2, previous.run);
        s.bind(3, "part " + std::to_string(previous.interrupted_part) +
                      ": the line ended during its sweep without stopping (killed); not logged");
        s.step();
      }
    }
    Statement s(impl_->db,
                "INSERT INTO events(unix_ns, run, kind, detail) VALUES (?, ?, 'line_start', ?)");
    s.bind(1, unix_ns);
    s.bind(2, run);
    s.bind(3, previous.killed ? detail + ", previous_run_ended: killed" : detail);
    s.step();
    previous_run_ = previous;
  });
  return run;
}

void PartLog::sweepStarted(std::int64_t run, std::int32_t part, std::int64_t unix_ns) {
  LineEvent e;
  e.unix_ns = unix_ns;
  e.run = run;
  e.kind = "sweep_start";
  e.detail = "part " + std::to_string(part);
  addEvent(e);
}

std::int64_t PartLog::addPart(PartRecord& r) {
  impl_->transaction(("logging part " + std::to_string(r.part)).c_str(), [&] {
    Statement s(impl_->db,
                "INSERT INTO parts(cell_id, run, part, logged_unix_ns, status, reason, "
                "registration, t_first_ns, t_last_ns, frames, points, tx_mm, ty_mm, tz_mm, "
                "rx_deg, ry_deg, rz_deg, fitness, rmse_mm, latency_ms, report_json, "
                "calibration_id, calibration_checksum, config_checksum, lscan_version, "
                "cloud_path, sigma_tx_mm, sigma_ty_mm, sigma_tz_mm, sigma_rx_deg, sigma_ry_deg, "
                "sigma_rz_deg, covariance) VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, "
                "?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)");
    s.bind(1, r.cell_id);
    s.bind(2, r.run);
    s.bind(3, static_cast<std::int64_t>(r.part));
    s.bind(4, r.logged_unix_ns);
    s.bind(5, r.status);
    s.bind(6, r.reason);
    s.bind(7, r.registration);
    s.bind(8, r.t_first_ns);
    s.bind(9, r.t_last_ns);
    s.bind(10, r.frames);
    s.bind(11, r.points);
    for (int i = 0; i < 3; ++i) {
      const auto k = static_cast<std::size_t>(i);
      if (r.has_pose) {
        s.bind(12 + i, r.translation_mm[k]);
        s.bind(15 + i, r.euler_zyx_deg[k]);
      } else {
        s.bindNull(12 + i);
        s.bindNull(15 + i);
      }
    }
    s.bind(18, r.fitness);
    s.bind(19, r.rmse_mm);
    s.bind(20, r.latency_ms);
    s.bind(21, r.report_json);
    s.bind(22, r.calibration_id);
    s.bind(23, r.calibration_checksum);
    s.bind(24, r.config_checksum);
    s.bind(25, r.lscan_version);
    s.bind(26, r.cloud_path);
    for (int i = 0; i < 6; ++i) {
      if (r.has_covariance) {
        s.bind(27 + i, r.sigma[static_cast<std::size_t>(i)]);
      } else {
        s.bindNull(27 + i);
      }
    }
    if (r.has_covariance) {
      s.bind(33, covarianceText(r.covariance));
    } else {
      s.bindNull(33);
    }
    s.step();
    r.seq = sqlite3_last_insert_rowid(impl_->db);
  });
  return r.seq;
}

void PartLog::addEvent(LineEvent& e) {
  impl_->transaction(("logging the event " + e.kind).c_str(), [&] {
    Statement s(impl_->db, "INSERT INTO events(unix_ns, run, kind, detail) VALUES (?, ?, ?, ?)");
    s.bind(1, e.unix_ns);
    s.bind(2, e.run);
    s.bind(3, e.kind);
    s.bind(4, e.detail);
    s.step();
    e.seq = sqlite3_last_insert_rowid(impl_->db);
  });
}

std::vector<PartRecord> PartLog::parts(const PartQuery& q) const {
  std::string sql =
      std::string("SELECT ") + kPartColumns + " FROM parts WHERE seq > ? AND logged_unix_ns >= ?";
  if (!q.status.empty()) sql += " AND status = ?";
  sql += q.newest_first ? " ORDER BY seq DESC" : " ORDER BY seq ASC";
  sql += " LIMIT ?";
  Statement s(impl_->db, sql.c_str());
  int i = 1;
  s.bind(i++, q.after_seq);
  s.bind(i++, q.since_unix_ns);
  if (!q.status.empty()) s.bind(i++, q.status);
  s.bind(i, q.limit);
  std::vector<PartRecord> out;
  while (s.step()) out.push_back(readPart(s));
  return out;
}

std::vector<LineEvent> PartLog::events(std::int64_t after_seq) const {
  Statement s(impl_->db,
              "SELECT seq, unix_ns, run, kind, detail FROM events WHERE seq > ? ORDER BY seq");
  s.bind(1, after_seq);
  std::vector<LineEvent> out;
  while (s.step()) {
    out.push_back(LineEvent{s.integer(0), s.integer(1), s.integer(2), s.text(3), s.text(4)});
  }
  return out;
}

std::int64_t PartLog::lastPartSeq() const {
  Statement s(impl_->db, "SELECT COALESCE(MAX(seq), 0) FROM parts");
  return s.step() ? s.integer(0) : 0;
}

std::int64_t PartLog::deliveredUpTo(const std::string& consumer) const {
  Statement s(impl_->db, "SELECT delivered_seq FROM deliveries WHERE consumer = ?");
  s.bind(1, consumer);
  return s.step() ? s.integer(0) : 0;
}

void PartLog::setDeliveredUpTo(const std::string& consumer, std::int64_t seq) {
  impl_->transaction("moving a delivery mark", [&] {
    Statement s(impl_->db,
                "INSERT INTO deliveries(consumer, delivered_seq, updated_unix_ns) VALUES (?, ?, ?) "
                "ON CONFLICT(consumer) DO UPDATE SET delivered_seq = "
                "MAX(delivered_seq, excluded.delivered_seq), updated_unix_ns = "
                "excluded.updated_unix_ns");
    s.bind(1, consumer);
    s.bind(2, seq);
    s.bind(3, unixNowNs());
    s.step();
  });
}

}  // namespace lscan::apps
