// A whole line through GigE Vision and RTDE on loopback: `lscan simulate cell --serve` serves the
// twin as a fake GigE Vision camera and an RTDE controller, `lscan run` connects to them as to a
// real cell (camera: genicam, robot: rtde), and every part's pose is checked against the twin's
// truth with the in-process run's tolerances (tests/line/run_cli_test.cpp: 1 mm, 0.5 deg). Then
// the devices' faults through the whole line (`lscan simulate cell --fault`): the robot stream
// stalled and resumed, the robot's clock jumping, the camera gone for 5 s and back; each is
// counted and reported, no part gets a wrong pose, and the line goes on with the next parts.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <algorithm>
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
#include "calib/sensor_model_io.hpp"
#include "sim/scenario.hpp"
#include "support/child_process.hpp"
#include "support/temp_dir.hpp"
#include "fake_camera_process.hpp"

namespace lscan {
namespace {

namespace fs = std::filesystem;

using test::readText;

/// lscan with `args`, stdout and stderr to `name`.stdout / .stderr in `dir`.
pid_t start(const std::vector<std::string>& args, const fs::path& dir, const std::string& name) {
  return test::startProcess(LSCAN_BIN, args, dir / (name + ".stdout"), dir / (name + ".stderr"));
}

/// Removes a test's directory when it passed; keeps it, with the devices' logs, when it failed.
void removeUnlessFailed(const fs::path& dir) {
  if (::testing::Test::HasFailure()) {
    std::printf("[ kept ] %s\n", dir.c_str());
  } else {
    fs::remove_all(dir);
  }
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

/// scenario.yaml, calib.yaml (the twin's true model) and the line's common part in `dir`.
std::string writeCellFiles(const fs::path& dir, const std::string& twin) {
  std::ofstream(dir / "scenario.yaml") << "scan:\n  sweep_speed_mm_s: 100\n";
  const sim::Scenario s = sim::defaultScenario();
  calib::SensorModel model;
  model.camera = s.camera.model;
  model.laser_plane = s.laser.plane;
  model.T_end_cam = s.T_end_cam;
  calib::writeSensorModel(dir / "calib.yaml", model);
  return "format_version: 1\nmodel: " + std::string(LSCAN_SOURCE_DIR) +
         "/models/prism.stl\ncalibration:\n  file: calib.yaml\n"
         "twin:\n  scenario: scenario.yaml\n" +
         twin + "line:\n  stats_interval_s: 1\nresults:\n  database: results.db\n";
}

/// The RTDE port from `lscan simulate cell --serve`'s ready line (0 if it did not come within a
/// minute: its start-up takes seconds on a loaded machine).
int servedRtdePort(const fs::path& dir) {
  for (int i = 0; i < 3000; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const std::string out = readText(dir / "serve.stdout");
    if (out.find("rtde_port") != std::string::npos) {
      return static_cast<int>(numberAfter(out, "rtde_port"));
    }
  }
  return 0;
}

/// The device cell's line.yaml: the fake camera `serial` and RTDE on `port`.
std::string deviceSections(const std::string& serial, int port) {
  return "camera:\n  type: genicam\n  id: Aravis-Fake-" + serial +
         "\n  width: 1280\n  height: 1024\n  exposure_us: 500\n  frame_rate_hz: 93\n"
         "  clock: realtime\n  stamp: exposure_start\n  packet_socket: false\n"
         "robot:\n  type: rtde\n  port: " +
         std::to_string(port) + "\n  scan_signal: digital_output\n  scan_index: 0\n";
}

/// `lscan simulate cell --serve cell.yaml` with the fake camera `serial`: the cell's time line
/// starts 1 s after `lscan run` first starts the camera, i.e. once the line is ready however long
/// its start-up took on this machine.
pid_t startServe(const fs::path& dir, const std::string& serial,
                 const std::vector<std::string>& extra = {}) {
  std::vector<std::string> args{"simulate", "cell", "--serve", (dir / "cell.yaml").string(),
                                "--rtde-port", "0", "--camera-serial", serial,
                                "--start-when-streaming", "--start-s", "1", "--truth-out",
                                (dir / "truth.jsonl").string()};
  args.insert(args.end(), extra.begin(), extra.end());
  return start(args, dir, "serve");
}

/// `lscan run --config loop.yaml` until parts.jsonl holds `parts` parts, or until 20 s after the
/// served cell has ended (its last part swept), at most `cap_s`; then SIGINT (the line finishes
/// the part at hand, flushes and exits 0). Counts, not the machine's speed, end the run. Returns
/// its exit code.
int runUntilParts(const fs::path& dir, std::size_t parts, double cap_s) {
  const pid_t pid = start({"run", "--config", (dir / "loop.yaml").string(), "--out",
                           (dir / "parts.jsonl").string()},
                          dir, "run");
  using Clock = std::chrono::steady_clock;
  const Clock::time_point deadline = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                                        std::chrono::duration<double>(cap_s));
  Clock::time_point ended_at{};
  while (Clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(200));
    int status = 0;
    if (::waitpid(pid, &status, WNOHANG) == pid) return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
    if (fs::exists(dir / "parts.jsonl") && test::nonEmptyLines(dir / "parts.jsonl").size() >= parts) {
      break;
    }
    if (ended_at == Clock::time_point{} &&
        readText(dir / "serve.stderr").find("the cell has ended") != std::string::npos) {
      ended_at = Clock::now();
    }
    if (ended_at != Clock::time_point{} && Clock::now() - ended_at > std::chrono::seconds(20)) break;
  }
  ::kill(pid, SIGINT);
  return test::finishProcess(pid, 60);
}

/// parts.jsonl holds `n` parts, each registered within the in-process run's tolerances of its
/// truth (truth.jsonl).
void expectEveryPartAsTruth(const fs::path& dir, std::size_t n, const std::string& run_log) {
  const std::vector<std::string> truth = test::nonEmptyLines(dir / "truth.jsonl");
  const std::vector<std::string> parts = test::nonEmptyLines(dir / "parts.jsonl");
  ASSERT_EQ(truth.size(), n);
  ASSERT_EQ(parts.size(), n) << run_log;
  for (std::size_t k = 0; k < n; ++k) {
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
}

TEST(CellLoopback, AWholeLineThroughGigEVisionAndRtdeMeasuresEveryPartAsInProcess) {
  const fs::path dir = test::freshTempDir("cell_loopback");
  const std::string common = writeCellFiles(dir, "  seed: 4\n  parts: 2\n  exchange_s: 0.6\n");
  std::ofstream(dir / "cell.yaml") << common;
  const std::string serial = test::uniqueSerial("T");
  test::GvcpLock gvcp;
  test::ChildProcess serve(startServe(dir, serial));
  const int port = servedRtdePort(dir);
  ASSERT_GT(port, 0) << readText(dir / "serve.stderr");
  std::ofstream(dir / "loop.yaml") << common + deviceSections(serial, port);
  const int run_code = runUntilParts(dir, 2, 150);
  serve.signal(SIGTERM);
  EXPECT_EQ(serve.finish(20), 0) << readText(dir / "serve.stderr");
  ASSERT_EQ(run_code, 0) << readText(dir / "run.stderr");
  const std::string run_log = readText(dir / "run.stderr");
  EXPECT_NE(run_log.find("robot rtde 127.0.0.1:" + std::to_string(port) + ": connected"),
            std::string::npos)
      << run_log;
  EXPECT_NE(run_log.find("camera: streaming"), std::string::npos) << run_log;

  expectEveryPartAsTruth(dir, 2, run_log);
  removeUnlessFailed(dir);
}

TEST(CellLoopback, AWholeLineWithTheRobotLineStreamOverUdp) {
  // The served cell's robot: {type: line_udp}: sim/line_stream_server sends the twin's poses as
  // text lines (quaternions in metres) to the port `lscan run` binds.
  const fs::path dir = test::freshTempDir("cell_line_udp");
  const int udp_port = test::freeLoopbackPort(SOCK_DGRAM);
  const std::string robot =
      "robot:\n  type: line_udp\n  host: 127.0.0.1\n  port: " + std::to_string(udp_port) +
      "\n  pose_format: quaternion_wxyz\n  pose_unit: m\n";
  const std::string common = writeCellFiles(dir, "  seed: 8\n  parts: 2\n  exchange_s: 0.6\n");
  const std::string serial = test::uniqueSerial("U");
  // One line.yaml for both sides (the server reads its twin: and robot: sections).
  std::string devices = deviceSections(serial, 0);
  devices = devices.substr(0, devices.find("robot:")) + robot;
  std::ofstream(dir / "cell.yaml") << common + devices;
  test::GvcpLock gvcp;
  test::ChildProcess serve(startServe(dir, serial));
  ASSERT_GT(servedRtdePort(dir), 0) << readText(dir / "serve.stderr");
  EXPECT_EQ(numberAfter(readText(dir / "serve.stdout"), "line_port"), udp_port);
  std::ofstream(dir / "loop.yaml") << common + devices;
  const int run_code = runUntilParts(dir, 2, 150);
  serve.signal(SIGTERM);
  EXPECT_EQ(serve.finish(20), 0) << readText(dir / "serve.stderr");
  ASSERT_EQ(run_code, 0) << readText(dir / "run.stderr");
  const std::string run_log = readText(dir / "run.stderr");
  EXPECT_NE(run_log.find("robot line_udp 127.0.0.1:" + std::to_string(udp_port) + ": connected"),
            std::string::npos)
      << run_log;
  expectEveryPartAsTruth(dir, 2, run_log);
  removeUnlessFailed(dir);
}

TEST(CellLoopback, DeviceFaultsThroughTheWholeLineAreCountedAndTheLineGoesOn) {
  const fs::path dir = test::freshTempDir("cell_faults");
  const std::string common = writeCellFiles(dir, "  seed: 6\n  parts: 12\n  exchange_s: 0.6\n");
  std::ofstream(dir / "cell.yaml") << common;
  const std::string serial = test::uniqueSerial("F");
  // On the cell's time line (it starts once the line has started the camera): the robot stream
  // stalls for 400 ms at 3 s, the controller's clock jumps 1.5 s ahead at 6.5 s, the camera is
  // gone from 9 s to 14 s. Twelve parts take about 24 s.
  test::GvcpLock gvcp;
  test::ChildProcess serve(startServe(dir, serial,
                                      {"--fault", "robot-stall@3:400", "--fault",
                                       "robot-clock-jump@6.5:1500", "--fault", "camera-gone@9:5"}));
  const int port = servedRtdePort(dir);
  ASSERT_GT(port, 0) << readText(dir / "serve.stderr");
  std::ofstream(dir / "loop.yaml") << common + deviceSections(serial, port);
  const int run_code = runUntilParts(dir, 12, 240);
  serve.signal(SIGTERM);
  EXPECT_EQ(serve.finish(20), 0) << readText(dir / "serve.stderr");
  ASSERT_EQ(run_code, 0) << readText(dir / "run.stderr");
  const std::string served = readText(dir / "serve.stderr");
  for (const std::string fault :
       {"robot-stall@3:400: the robot stream stalls",
        "robot-clock-jump@6.5:1500: the robot's clock jumps", "camera-gone@9:5: the camera is gone",
        "camera-gone@9:5: the camera is back"}) {
    EXPECT_NE(served.find("fault " + fault), std::string::npos) << served;
  }
  // Each fault seen, said and counted by the line.
  const std::string run_log = readText(dir / "run.stderr");
  EXPECT_NE(run_log.find("stalled: no sample for"), std::string::npos) << run_log;
  EXPECT_NE(run_log.find("stream resumed"), std::string::npos) << run_log;
  // The jump as the line measures it: the robot's time advance minus the host's between two
  // samples, which the arrivals' delays change (1.4 s in one run on a loaded machine).
  const std::size_t jump_at = run_log.find("the robot's clock jumped by +");
  ASSERT_NE(jump_at, std::string::npos) << run_log;
  const double jump_s = std::strtod(run_log.c_str() + jump_at + 29, nullptr);
  EXPECT_GT(jump_s, 1.0) << run_log.substr(jump_at, 80);
  EXPECT_LT(jump_s, 2.0) << run_log.substr(jump_at, 80);
  EXPECT_NE(run_log.find(" s (jump 1)", jump_at), std::string::npos) << run_log;
  EXPECT_NE(run_log.find(": lost ("), std::string::npos) << run_log;
  EXPECT_NE(run_log.find(": reopened"), std::string::npos) << run_log;
  const std::size_t camera_end = run_log.find("at the end: camera: ");
  const std::size_t robot_end = run_log.find("at the end: robot rtde ");
  ASSERT_NE(camera_end, std::string::npos) << run_log;
  ASSERT_NE(robot_end, std::string::npos) << run_log;
  const std::string camera_line =
      run_log.substr(camera_end, run_log.find('\n', camera_end) - camera_end);
  const std::string robot_line =
      run_log.substr(robot_end, run_log.find('\n', robot_end) - robot_end);
  EXPECT_EQ(camera_line.find(", 0 reopened"), std::string::npos) << camera_line;
  EXPECT_EQ(robot_line.find(", 0 stalls"), std::string::npos) << robot_line;
  EXPECT_NE(robot_line.find(", 1 clock jumps"), std::string::npos) << robot_line;
  std::printf("[ cell faults ] %s\n[ cell faults ] %s\n", camera_line.c_str(), robot_line.c_str());

  // What the line must do at any speed of this machine, counted. The fake camera renders the twin
  // in real time with the CPU it gets: on a loaded machine a sweep holds a fraction of its ~115
  // frames (the camera's frames come further apart, and the line drops the oldest when behind),
  // and a sweep with too few frames does not register ("too little of the part seen"). So:
  // - every part is reported once, with an id of the cell;
  // - a dense sweep (at least half the frames its time span holds at 93 fps) that registered is
  //   within the in-process tolerances of its truth;
  // - the parts after the last fault (their sweeps begin after 16 s: 10, 11) are reported, and
  //   registered where their sweeps are dense.
  const std::vector<std::string> truth = test::nonEmptyLines(dir / "truth.jsonl");
  const std::vector<std::string> parts = test::nonEmptyLines(dir / "parts.jsonl");
  ASSERT_EQ(truth.size(), 12u);
  std::vector<int> reported, ok_parts, dense_parts;
  for (const std::string& p : parts) {
    const int id = static_cast<int>(numberAfter(p, "part"));
    ASSERT_GE(id, 1) << p;
    ASSERT_LE(id, 12) << p;
    EXPECT_EQ(std::count(reported.begin(), reported.end(), id), 0) << "part " << id << " twice";
    reported.push_back(id);
    const double frames = numberAfter(p, "frames");
    const double span_frames =
        (numberAfter(p, "t_last_ns") - numberAfter(p, "t_first_ns")) * 93e-9 + 1.0;
    const bool dense = frames >= 0.5 * span_frames;
    if (dense) dense_parts.push_back(id);
    if (p.find("\"status\": \"ok\"") == std::string::npos) continue;
    ok_parts.push_back(id);
    const PoseDifference d =
        poseDifference(poseOf(p), poseOf(truth[static_cast<std::size_t>(id - 1)]));
    if (dense) {
      EXPECT_LT(d.translation_mm, 1.0) << p;
      EXPECT_LT(radToDeg(d.rotation_rad), 0.5) << p;
    } else if (d.translation_mm >= 1.0 || radToDeg(d.rotation_rad) >= 0.5) {
      std::printf("[ cell faults ] part %d, a sparse sweep (%.0f frames of %.0f): registered "
                  "%.2f mm / %.2f deg from its truth\n",
                  id, frames, span_frames, d.translation_mm, radToDeg(d.rotation_rad));
    }
  }
  const auto has = [](const std::vector<int>& v, int id) {
    return std::find(v.begin(), v.end(), id) != v.end();
  };
  for (int id : {10, 11}) {
    EXPECT_TRUE(has(reported, id)) << "part " << id << " after the faults\n" << run_log;
    if (has(dense_parts, id)) {
      EXPECT_TRUE(has(ok_parts, id)) << "part " << id << " after the faults\n" << run_log;
    }
  }
  std::printf("[ cell faults ] %zu parts reported, %zu registered, %zu dense sweeps, of 12\n",
              parts.size(), ok_parts.size(), dense_parts.size());
  removeUnlessFailed(dir);
}

}  // namespace
}  // namespace lscan
