// `lscan record` end to end on the twin: the recording is written atomically, `lscan run
// --source` replays it to every part's true pose, `lscan scan` turns it into a cloud, and bad
// invocations leave nothing behind.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "calib/pose.hpp"
#include "calib/scan_recording.hpp"
#include "calib/sensor_model_io.hpp"
#include "sim/live_cell.hpp"
#include "sim/scenario.hpp"
#include "support/child_process.hpp"
#include "support/temp_dir.hpp"

namespace lscan {
namespace {

namespace fs = std::filesystem;

using test::readText;

/// Runs lscan with `args` (stdout, stderr to `name`.stdout / .stderr in dir); its exit code.
int run(const std::vector<std::string>& args, const fs::path& dir, const std::string& name) {
  return test::finishProcess(test::startProcess(LSCAN_BIN, args, dir / (name + ".stdout"),
                                                dir / (name + ".stderr")),
                             180);
}

Eigen::Isometry3d poseOf(const std::string& line) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  const std::size_t at = line.find("\"T_base_object\": [[");
  if (at == std::string::npos) return T;
  const char* p = line.c_str() + at + std::strlen("\"T_base_object\": [[");
  for (int k = 0; k < 16; ++k) {
    char* end = nullptr;
    T.matrix()(k / 4, k % 4) = std::strtod(p, &end);
    p = end;
    while (*p == ',' || *p == ' ' || *p == '[' || *p == ']') ++p;
  }
  return T;
}

TEST(Record, ATwinRecordingReplaysToEveryPartsTruePose) {
  const fs::path dir = test::freshTempDir("record");
  std::ofstream(dir / "scenario.yaml") << "scan:\n  sweep_speed_mm_s: 100\n";
  const sim::Scenario scenario = sim::readScenario(dir / "scenario.yaml");
  {
    calib::SensorModel model;
    model.camera = scenario.camera.model;
    model.laser_plane = scenario.laser.plane;
    model.T_end_cam = scenario.T_end_cam;
    calib::writeSensorModel(dir / "calib.yaml", model);
  }
  std::ofstream(dir / "line.yaml")
      << "format_version: 1\nmodel: " << LSCAN_SOURCE_DIR
      << "/models/prism.stl\ncalibration:\n  file: calib.yaml\n"
         "twin:\n  scenario: scenario.yaml\n  seed: 6\n  exchange_s: 0.2\n"
         "results:\n  database: results.db\n";
  const std::string rec = (dir / "rec").string();
  ASSERT_EQ(run({"record", "--config", (dir / "line.yaml").string(), "--out", rec, "--parts", "2",
                 "--as-fast-as-possible"},
                dir, "record"),
            0)
      << readText(dir / "record.stderr");
  EXPECT_NE(readText(dir / "record.stdout").find("\"parts\": 2"), std::string::npos)
      << readText(dir / "record.stdout");
  EXPECT_NE(readText(dir / "record.stderr").find("lscan record: stopped by parts"),
            std::string::npos);
  // Atomic: the recording, and no temporary directory beside it.
  for (const auto& entry : fs::directory_iterator(dir)) {
    EXPECT_EQ(entry.path().filename().string().find(".partial-"), std::string::npos);
  }
  const calib::ScanRecording r = calib::readScanRecording(rec);
  EXPECT_TRUE(r.info.robot_scan_id);
  EXPECT_GT(r.info.frame_count, 100);
  EXPECT_EQ(r.info.width, scenario.camera.model.width);

  // lscan run --source: both parts at their true poses (the in-process run's tolerances).
  ASSERT_EQ(run({"run", "--config", (dir / "line.yaml").string(), "--source", rec,
                 "--as-fast-as-possible", "--out", (dir / "parts.jsonl").string(), "-q"},
                dir, "replay"),
            0)
      << readText(dir / "replay.stderr");
  sim::LiveCellSpec spec;
  spec.exchange_s = 0.2;
  const sim::LiveCell cell(scenario, spec, 6);
  std::ifstream parts(dir / "parts.jsonl");
  int k = 0;
  for (std::string line; std::getline(parts, line);) {
    if (line.empty()) continue;
    ++k;
    SCOPED_TRACE(line);
    ASSERT_NE(line.find("\"status\": \"ok\""), std::string::npos);
    const PoseDifference d = poseDifference(poseOf(line), cell.part(k).T_base_object);
    EXPECT_LT(d.translation_mm, 1.0);
    EXPECT_LT(radToDeg(d.rotation_rad), 0.5);
  }
  EXPECT_EQ(k, 2);

  // lscan scan reads it back into one cloud.
  ASSERT_EQ(run({"scan", rec, "--calib", (dir / "calib.yaml").string(), "--out",
                 (dir / "cloud.ply").string(), "-q"},
                dir, "scan"),
            0)
      << readText(dir / "scan.stderr");
  EXPECT_GT(fs::file_size(dir / "cloud.ply"), 10000u);

  // An existing --out is never overwritten; an endless twin needs a limit.
  EXPECT_EQ(run({"record", "--config", (dir / "line.yaml").string(), "--out", rec, "--parts", "1",
                 "--as-fast-as-possible"},
                dir, "again"),
            1);
  EXPECT_NE(readText(dir / "again.stderr").find("exists already"), std::string::npos)
      << readText(dir / "again.stderr");
  EXPECT_EQ(calib::readScanRecording(rec).info.frame_count, r.info.frame_count);
  EXPECT_NE(run({"record", "--config", (dir / "line.yaml").string(), "--out",
                 (dir / "rec2").string()},
                dir, "endless"),
            0);
  EXPECT_FALSE(fs::exists(dir / "rec2"));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace lscan
