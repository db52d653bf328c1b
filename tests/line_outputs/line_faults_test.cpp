// The line killed and stopped during a sweep, caused on purpose on `lscan run` with the twin:
// SIGKILL leaves a part log that passes SQLite's integrity check, and the next start marks the
// run as killed and the part whose sweep was in progress as interrupted; SIGTERM finishes the
// part in progress, prints the summary, exits 0, and the next start finds nothing to mark.
#include <gtest/gtest.h>

#include <string>
#include <vector>

#include "apps/line/part_log.hpp"
#include "outputs_support.hpp"

namespace lscan {
namespace {

namespace fs = std::filesystem;
using apps::LineEvent;
using apps::PartLog;
using apps::PartRecord;

/// SQLite's own check of the whole database file (the sqlite3 shell, not lscan's reader).
std::string integrityCheck(const fs::path& db, const fs::path& dir) {
  const fs::path out = dir / "integrity.txt";
  const int code = test::finishProcess(
      test::startProcess("sqlite3", {db.string(), "PRAGMA integrity_check;"}, out,
                         dir / "integrity.err"),
      30);
  return code == 0 ? test::readText(out) : "exit " + std::to_string(code);
}

/// The part whose sweep the line is in now (its sweep_start logged, the part not yet), once at
/// least `parts_before` parts are logged; -1 when that did not come within 120 s.
int waitForSweepInProgress(const fs::path& db, std::size_t parts_before) {
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(120);
  while (std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
    if (!fs::exists(db)) continue;
    std::vector<PartRecord> parts;
    std::string last_sweep;
    try {
      const PartLog log(db, PartLog::Access::kReadOnly);
      parts = log.parts({});
      for (const LineEvent& e : log.events()) {
        if (e.kind == "sweep_start") last_sweep = e.detail;
      }
    } catch (const std::exception&) {
      continue;  // the line is creating it
    }
    if (parts.size() < parts_before) continue;
    if (last_sweep.rfind("part ", 0) != 0) continue;
    const int part = std::stoi(last_sweep.substr(5));
    bool logged = false;
    for (const PartRecord& r : parts) logged |= r.part == part;
    if (!logged) return part;
  }
  return -1;
}

std::vector<LineEvent> eventsOf(const fs::path& db, const std::string& kind) {
  const PartLog log(db, PartLog::Access::kReadOnly);
  std::vector<LineEvent> out;
  for (const LineEvent& e : log.events()) {
    if (e.kind == kind) out.push_back(e);
  }
  return out;
}

const std::string kResults = "  database: results.db\n  cell_id: cell-f\n";

TEST(LineFaults, SigkillDuringASweepLeavesAConsistentLogAndTheNextStartMarksThePart) {
  const fs::path dir = test::freshTempDir("faults");
  const fs::path db = dir / "results.db";
  const fs::path line = test::writeLine(dir, "  seed: 41\n  exchange_s: 0.05\n", kResults);
  test::ChildProcess lscan(test::startProcess(LSCAN_BIN, {"run", "--config", line.string()},
                                              dir / "stdout.txt", dir / "stderr.txt"));
  const int interrupted = waitForSweepInProgress(db, 2);
  ASSERT_GT(interrupted, 0) << test::readText(dir / "stderr.txt");
  ASSERT_TRUE(lscan.kill());  // SIGKILL: no handler, no line_stop, no flush

  EXPECT_EQ(integrityCheck(db, dir), "ok\n");
  std::vector<PartRecord> parts;
  {
    const PartLog log(db, PartLog::Access::kReadOnly);
    parts = log.parts({});
  }
  for (const PartRecord& r : parts) EXPECT_NE(r.part, interrupted);
  // Every part reported on stdout is in the log (the log is written first).
  const std::vector<std::string> printed = test::nonEmptyLines(dir / "stdout.txt");
  ASSERT_LE(printed.size(), parts.size());
  for (std::size_t k = 0; k < printed.size(); ++k) EXPECT_EQ(parts[k].report_json, printed[k]);
  EXPECT_TRUE(eventsOf(db, "line_stop").empty());

  // The next start: the killed run and its interrupted part are marked, then it runs as usual.
  test::writeLine(dir, "  seed: 42\n  parts: 1\n  exchange_s: 0.2\n", kResults);
  ASSERT_EQ(test::runLscan({"run", "--config", line.string(), "--as-fast-as-possible"}, dir), 0)
      << test::readText(dir / "stderr.txt");
  const std::string log_text = test::readText(dir / "stderr.txt");
  EXPECT_NE(log_text.find("lscan run: warning: run 1 ended without stopping (killed or crashed); "
                          "its part " +
                          std::to_string(interrupted) + " was interrupted during its sweep"),
            std::string::npos)
      << log_text;
  const std::vector<LineEvent> marked = eventsOf(db, "part_interrupted");
  ASSERT_EQ(marked.size(), 1u);
  EXPECT_EQ(marked[0].run, 1);
  EXPECT_EQ(marked[0].detail.rfind("part " + std::to_string(interrupted) + ": ", 0), 0u)
      << marked[0].detail;
  const std::vector<LineEvent> starts = eventsOf(db, "line_start");
  ASSERT_EQ(starts.size(), 2u);
  EXPECT_EQ(starts[0].detail.find("previous_run_ended"), std::string::npos);
  const std::string killed = ", previous_run_ended: killed";
  ASSERT_GE(starts[1].detail.size(), killed.size());
  EXPECT_EQ(starts[1].detail.substr(starts[1].detail.size() - killed.size()), killed);
  EXPECT_EQ(starts[1].run, 2);
  {
    const PartLog log(db, PartLog::Access::kReadOnly);
    const std::vector<PartRecord> after = log.parts({});
    ASSERT_EQ(after.size(), parts.size() + 1);
    EXPECT_EQ(after.back().run, 2);
  }
  EXPECT_EQ(integrityCheck(db, dir), "ok\n");
  EXPECT_NE(test::lscanOutput({"results", db.string(), "--events"}, dir).find("part_interrupted"),
            std::string::npos);
  std::printf("[ faults ] SIGKILL during the sweep of part %d after %zu parts logged\n",
              interrupted, parts.size());
  fs::remove_all(dir);
}

TEST(LineFaults, SigtermDuringASweepFinishesThePartPrintsTheSummaryAndExitsZero) {
  const fs::path dir = test::freshTempDir("faults");
  const fs::path db = dir / "results.db";
  const fs::path line = test::writeLine(dir, "  seed: 43\n  exchange_s: 0.05\n", kResults);
  test::ChildProcess lscan(test::startProcess(
      LSCAN_BIN, {"run", "--config", line.string(), "--out", (dir / "parts.jsonl").string()},
      dir / "stdout.txt", dir / "stderr.txt"));
  const int in_progress = waitForSweepInProgress(db, 1);
  ASSERT_GT(in_progress, 0) << test::readText(dir / "stderr.txt");
  lscan.signal(SIGTERM);
  ASSERT_EQ(lscan.finish(60), 0) << test::readText(dir / "stderr.txt");
  const std::string log_text = test::readText(dir / "stderr.txt");
  EXPECT_NE(log_text.find("stop requested (signal): finishing part " +
                          std::to_string(in_progress)),
            std::string::npos)
      << log_text;
  // The summary, and the part in progress finished and logged as the last one.
  const std::size_t summary = log_text.find("lscan run: stopped by signal after ");
  ASSERT_NE(summary, std::string::npos) << log_text;
  const std::vector<std::string> printed = test::nonEmptyLines(dir / "parts.jsonl");
  const std::size_t counted = log_text.find(" parts (", summary);
  ASSERT_NE(counted, std::string::npos);
  const std::size_t count_at = log_text.rfind(' ', counted - 1) + 1;
  EXPECT_EQ(std::stoul(log_text.substr(count_at, counted - count_at)), printed.size());
  std::vector<PartRecord> parts;
  {
    const PartLog log(db, PartLog::Access::kReadOnly);
    parts = log.parts({});
  }
  ASSERT_EQ(parts.size(), printed.size());
  ASSERT_FALSE(parts.empty());
  EXPECT_EQ(parts.back().part, in_progress);
  for (std::size_t k = 0; k < parts.size(); ++k) EXPECT_EQ(parts[k].report_json, printed[k]);
  const std::vector<LineEvent> stops = eventsOf(db, "line_stop");
  ASSERT_EQ(stops.size(), 1u);
  EXPECT_EQ(stops[0].detail, "stopped by signal");
  EXPECT_EQ(integrityCheck(db, dir), "ok\n");

  // A run that stopped is not marked at the next start.
  test::writeLine(dir, "  seed: 44\n  parts: 1\n  exchange_s: 0.2\n", kResults);
  ASSERT_EQ(test::runLscan({"run", "--config", line.string(), "--as-fast-as-possible"}, dir), 0)
      << test::readText(dir / "stderr.txt");
  EXPECT_EQ(test::readText(dir / "stderr.txt").find("warning: run 1"), std::string::npos);
  EXPECT_TRUE(eventsOf(db, "part_interrupted").empty());
  for (const LineEvent& e : eventsOf(db, "line_start")) {
    EXPECT_EQ(e.detail.find("previous_run_ended"), std::string::npos) << e.detail;
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace lscan
