// A whole line through GigE Vision and RTDE on loopback: `lscan simulate cell --serve` serves the
// twin as a fake GigE Vision camera and an RTDE controller, `lscan run` connects to them as to a
// real cell (camera: genicam, robot: rtde), and every part's pose is checked against the twin's
// truth with the in-process run's tolerances (tests/line/run_cli_test.cpp: 1 mm, 0.5 deg).
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cmath>
#include <cstring>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "calib/pose.hpp"
#include "calib/sensor_model_io.hpp"
#include "sim/scenario.hpp"
#include "support/child_process.hpp"
#include "support/temp_dir.hpp"

namespace lscan {
namespace {

namespace fs = std::filesystem;

using test::readText;

/// lscan with `args`, stdout and stderr to `name`.stdout / .stderr in `dir`.
pid_t start(const std::vector<std::string>& args, const fs::path& dir, const std::string& name) {
  return test::startProcess(LSCAN_BIN, args, dir / (name + ".stdout"), dir / (name + ".stderr"));
}

/// The number after `"key": ` in a JSON line, from position `from`.
double numberAfter(const std::string& line, const std::string& key, std::size_t from = 0) {
  const std::size_t at = line.find("\"" + key + "\": ", from);
  if (at == std::string::npos) return std::nan("");
  return std::strtod(line.c_str() + at + key.size() + 4, nullptr);
}

/// T_base_object (4x4 rows) of a JSON line.
Eigen::Isometry3d poseOf(const std::string& line) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  std::size_t at = line.find("\"T_base_object\": [[");
  if (at == std::string::npos) return T;
  const char* p = line.c_str() + at + std::strlen("\"T_base_object\": [[");
  for (int k = 0; k < 16; ++k) {
    char* end = nullptr;
    const double x = std::strtod(p, &end);
    T.matrix()(k / 4, k % 4) = x;
    p = end;
    while (*p == ',' || *p == ' ' || *p == '[' || *p == ']') ++p;
  }
  return T;
}

TEST(CellLoopback, AWholeLineThroughGigEVisionAndRtdeMeasuresEveryPartAsInProcess) {
  const fs::path dir = test::freshTempDir("cell_loopback");
  std::ofstream(dir / "scenario.yaml") << "scan:\n  sweep_speed_mm_s: 100\n";
  {
    const sim::Scenario s = sim::defaultScenario();
    calib::SensorModel model;
    model.camera = s.camera.model;
    model.laser_plane = s.laser.plane;
    model.T_end_cam = s.T_end_cam;
    calib::writeSensorModel(dir / "calib.yaml", model);
  }
  const std::string common = "format_version: 1\nmodel: " + std::string(LSCAN_SOURCE_DIR) +
                             "/models/prism.stl\ncalibration:\n  file: calib.yaml\n"
                             "twin:\n  scenario: scenario.yaml\n  seed: 4\n  parts: 2\n"
                             "  exchange_s: 0.6\nline:\n  stats_interval_s: 1\n"
                             "results:\n  database: results.db\n";
  std::ofstream(dir / "cell.yaml") << common;
  const std::string serial = "LSCAN-T" + std::to_string(::getpid() % 100000);
  const pid_t serve = start({"simulate", "cell", "--serve", (dir / "cell.yaml").string(),
                             "--rtde-port", "0", "--camera-serial", serial, "--start-s", "4",
                             "--truth-out", (dir / "truth.jsonl").string()},
                            dir, "serve");
  // The ready line names the RTDE port.
  int port = 0;
  for (int i = 0; i < 200 && port == 0; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const std::string out = readText(dir / "serve.stdout");
    if (out.find("rtde_port") != std::string::npos) {
      port = static_cast<int>(numberAfter(out, "rtde_port"));
    }
  }
  ASSERT_GT(port, 0) << readText(dir / "serve.stderr");
  std::ofstream(dir / "loop.yaml") << common +
      "camera:\n  type: genicam\n  id: Aravis-Fake-" + serial +
      "\n  width: 1280\n  height: 1024\n  exposure_us: 500\n  frame_rate_hz: 93\n"
      "  clock: realtime\n  stamp: exposure_start\n  packet_socket: false\n"
      "robot:\n  type: rtde\n  port: " + std::to_string(port) +
      "\n  scan_signal: digital_output\n  scan_index: 0\n";
  const int run_code =
      test::finishProcess(start({"run", "--config", (dir / "loop.yaml").string(), "--duration-s", "11",
                    "--out", (dir / "parts.jsonl").string()},
                   dir, "run"),
             90);
  ::kill(serve, SIGTERM);
  EXPECT_EQ(test::finishProcess(serve, 20), 0) << readText(dir / "serve.stderr");
  ASSERT_EQ(run_code, 0) << readText(dir / "run.stderr");
  const std::string run_log = readText(dir / "run.stderr");
  EXPECT_NE(run_log.find("robot rtde 127.0.0.1:" + std::to_string(port) + ": connected"),
            std::string::npos)
      << run_log;
  EXPECT_NE(run_log.find("camera: streaming"), std::string::npos) << run_log;

  const std::vector<std::string> truth = test::nonEmptyLines(dir / "truth.jsonl");
  const std::vector<std::string> parts = test::nonEmptyLines(dir / "parts.jsonl");
  ASSERT_EQ(truth.size(), 2u);
  ASSERT_EQ(parts.size(), 2u) << run_log;
  for (std::size_t k = 0; k < 2; ++k) {
    SCOPED_TRACE(parts[k]);
    EXPECT_EQ(numberAfter(parts[k], "part"), static_cast<double>(k + 1));
    ASSERT_NE(parts[k].find("\"status\": \"ok\""), std::string::npos);
    EXPECT_NE(parts[k].find("\"sweep_complete\": true"), std::string::npos);
    // About 115 frames at 93 fps; fewer when the machine renders the twin slower than that (the
    // fake camera then stamps its frames further apart, and they still show the cell at their
    // own times).
    EXPECT_GT(numberAfter(parts[k], "frames"), 30.0);
    const PoseDifference d = poseDifference(poseOf(parts[k]), poseOf(truth[k]));
    EXPECT_LT(d.translation_mm, 1.0);
    EXPECT_LT(radToDeg(d.rotation_rad), 0.5);
  }
  fs::remove_all(dir);
}

}  // namespace
}  // namespace lscan
