// `lscan run` end to end on the live twin cell: on-site calibration, parts measured against the
// twin's truth (its --truth-out log), every JSON line well-formed; SIGTERM during a sweep
// finishes that part, flushes and exits 0; a bad line.yaml is one error line and no output.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <cctype>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "calib/pose.hpp"
#include "calib/sensor_model_io.hpp"
#include "sim/scenario.hpp"
#include "support/child_process.hpp"

namespace lscan {
namespace {

namespace fs = std::filesystem;

// ---- a minimal JSON reader: validates the whole text and keeps numbers and strings by path ----
class Json {
 public:
  /// Parses one JSON value; false when the text is not exactly one valid value.
  bool parse(const std::string& text) {
    s_ = text;
    i_ = 0;
    values_.clear();
    strings_.clear();
    if (!value("")) return false;
    space();
    return i_ == s_.size();
  }
  double number(const std::string& path) const {
    const auto it = values_.find(path);
    return it == values_.end() ? std::nan("") : it->second;
  }
  bool has(const std::string& path) const {
    return values_.count(path) > 0 || strings_.count(path) > 0;
  }
  std::string string(const std::string& path) const {
    const auto it = strings_.find(path);
    return it == strings_.end() ? std::string() : it->second;
  }

 private:
  void space() {
    while (i_ < s_.size() && std::isspace(static_cast<unsigned char>(s_[i_]))) ++i_;
  }
  bool literal(const char* word) {
    const std::size_t n = std::strlen(word);
    if (s_.compare(i_, n, word) != 0) return false;
    i_ += n;
    return true;
  }
  bool str(std::string& out) {
    if (i_ >= s_.size() || s_[i_] != '"') return false;
    for (++i_; i_ < s_.size(); ++i_) {
      const char c = s_[i_];
      if (c == '"') {
        ++i_;
        return true;
      }
      if (static_cast<unsigned char>(c) < 0x20) return false;
      if (c == '\\') {
        if (++i_ >= s_.size()) return false;
        if (s_[i_] == 'u') {
          if (i_ + 4 >= s_.size()) return false;
          i_ += 4;
          out += '?';
          continue;
        }
        if (std::string("\"\\/bfnrt").find(s_[i_]) == std::string::npos) return false;
      }
      out += s_[i_];
    }
    return false;
  }
  bool value(const std::string& path) {
    space();
    if (i_ >= s_.size()) return false;
    const char c = s_[i_];
    if (c == '{') {
      ++i_;
      space();
      if (i_ < s_.size() && s_[i_] == '}') return ++i_, true;
      for (;;) {
        space();
        std::string key;
        if (!str(key)) return false;
        space();
        if (i_ >= s_.size() || s_[i_++] != ':') return false;
        if (!value(path.empty() ? key : path + "." + key)) return false;
        space();
        if (i_ < s_.size() && s_[i_] == ',') {
          ++i_;
          continue;
        }
        return i_ < s_.size() && s_[i_++] == '}';
      }
    }
    if (c == '[') {
      ++i_;
      space();
      if (i_ < s_.size() && s_[i_] == ']') return ++i_, true;
      for (int k = 0;; ++k) {
        if (!value(path + "[" + std::to_string(k) + "]")) return false;
        space();
        if (i_ < s_.size() && s_[i_] == ',') {
          ++i_;
          continue;
        }
        return i_ < s_.size() && s_[i_++] == ']';
      }
    }
    if (c == '"') {
      std::string v;
      if (!str(v)) return false;
      strings_[path] = v;
      return true;
    }
    if (literal("true")) return values_[path] = 1, true;
    if (literal("false")) return values_[path] = 0, true;
    if (literal("null")) return true;
    char* end = nullptr;
    const double x = std::strtod(s_.c_str() + i_, &end);
    if (end == s_.c_str() + i_) return false;
    i_ = static_cast<std::size_t>(end - s_.c_str());
    values_[path] = x;
    return true;
  }

  std::string s_;
  std::size_t i_ = 0;
  std::map<std::string, double> values_;
  std::map<std::string, std::string> strings_;
};

// ---- running lscan ----
struct TempDir {
  TempDir() {
    path = fs::temp_directory_path() /
           ("lscan_line_" + std::to_string(::getpid()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::remove_all(path);
    fs::create_directories(path);
  }
  ~TempDir() { fs::remove_all(path); }
  fs::path path;
};

std::string readText(const fs::path& p) {
  std::ifstream in(p);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

std::vector<std::string> lines(const fs::path& p) {
  std::vector<std::string> out;
  std::ifstream in(p);
  for (std::string l; std::getline(in, l);) out.push_back(l);
  return out;
}

/// Starts lscan with `args`, stdout and stderr to files in `dir`.
pid_t start(const std::vector<std::string>& args, const fs::path& dir) {
  return test::startProcess(LSCAN_BIN, args, dir / "stdout.txt", dir / "stderr.txt");
}

int run(const std::vector<std::string>& args, const fs::path& dir, double timeout_s = 120) {
  return test::finishProcess(start(args, dir), timeout_s);
}

void write(const fs::path& p, const std::string& text) {
  std::ofstream(p) << text;
}

/// A faster sweep (100 mm/s: about 115 frames a part) to keep the test short.
std::string scenarioYaml() { return "scan:\n  sweep_speed_mm_s: 100\n"; }

std::string lineYaml(const std::string& calibration, const std::string& twin,
                     const std::string& line = "") {
  return "format_version: 1\n"
         "model: " +
         std::string(LSCAN_SOURCE_DIR) +
         "/models/prism.stl\n"
         "calibration:\n" +
         calibration + "twin:\n  scenario: scenario.yaml\n" + twin +
         "line:\n  stats_interval_s: 1\n" + line +
         "results:\n  database: results.db\n";  // the part log beside line.yaml, in the test's directory
}

/// The twin's true sensor model, written as the line's calib.yaml (mode: file).
void writeTrueModel(const fs::path& path) {
  const sim::Scenario s = sim::defaultScenario();
  calib::SensorModel model;
  model.camera = s.camera.model;
  model.laser_plane = s.laser.plane;
  model.T_end_cam = s.T_end_cam;
  calib::writeSensorModel(path, model);
}

Eigen::Isometry3d matrixAt(const Json& j, const std::string& key) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 4; ++c) {
      T.matrix()(r, c) = j.number(key + "[" + std::to_string(r) + "][" + std::to_string(c) + "]");
    }
  }
  return T;
}

/// Parses every line; checks the fields of a part report.
std::vector<Json> parsedParts(const fs::path& file) {
  std::vector<Json> out;
  for (const std::string& l : lines(file)) {
    Json j;
    EXPECT_TRUE(j.parse(l)) << "not JSON: " << l;
    for (const char* key : {"part", "t_first_ns", "t_last_ns", "frames", "points", "fitness",
                            "rmse_mm", "latency_ms", "status", "reason", "sweep_complete",
                            "registration", "timing_ms.crop", "timing_ms.icp", "early_frames",
                            "early_global_ms"}) {
      EXPECT_TRUE(j.has(key)) << key << " missing in " << l;
    }
    EXPECT_GE(j.number("t_last_ns"), j.number("t_first_ns"));
    EXPECT_GE(j.number("latency_ms"), 0.0);
    out.push_back(j);
  }
  return out;
}

TEST(LineRun, OnSiteCalibrationThenPartsMeasuredAgainstTheTwinsTruth) {
  TempDir dir;
  write(dir.path / "scenario.yaml", scenarioYaml());
  write(dir.path / "line.yaml",
        lineYaml("  mode: on_site\n  file: out/calib.yaml\n",
                 "  seed: 5\n  parts: 2\n  exchange_s: 0.2\n"));
  const int code = run({"run", "--config", (dir.path / "line.yaml").string(),
                        "--as-fast-as-possible", "--out", (dir.path / "parts.jsonl").string(),
                        "--truth-out", (dir.path / "truth.jsonl").string()},
                       dir.path);
  const std::string err = readText(dir.path / "stderr.txt");
  ASSERT_EQ(code, 0) << err;
  EXPECT_TRUE(fs::exists(dir.path / "out/calib.yaml"));  // written before scanning
  EXPECT_NE(err.find("on-site calibration written"), std::string::npos) << err;
  EXPECT_NE(err.find("frames/s"), std::string::npos) << err;  // statistics
  EXPECT_EQ(readText(dir.path / "stdout.txt"), "");          // the lines went to --out
  const std::vector<Json> parts = parsedParts(dir.path / "parts.jsonl");
  const std::vector<std::string> truth_lines = lines(dir.path / "truth.jsonl");
  ASSERT_EQ(parts.size(), 2u) << err;
  ASSERT_EQ(truth_lines.size(), 2u);
  for (std::size_t k = 0; k < parts.size(); ++k) {
    const Json& p = parts[k];
    Json t;
    ASSERT_TRUE(t.parse(truth_lines[k]));
    EXPECT_EQ(p.number("part"), static_cast<double>(k + 1));
    EXPECT_EQ(t.number("part"), p.number("part"));
    ASSERT_EQ(p.string("status"), "ok") << p.string("reason");
    EXPECT_GT(p.number("frames"), 100);
    EXPECT_GT(p.number("fitness"), 0.9);
    const Eigen::Isometry3d measured = matrixAt(p, "T_base_object");
    const Eigen::Isometry3d true_pose = matrixAt(t, "T_base_object");
    const PoseDifference d = poseDifference(measured, true_pose);
    std::printf("[ line ] part %zu: %.0f frames, error %.3f mm, %.4f deg, fitness %.3f, rmse "
                "%.3f mm, latency %.1f ms\n",
                k + 1, p.number("frames"), d.translation_mm, radToDeg(d.rotation_rad),
                p.number("fitness"), p.number("rmse_mm"), p.number("latency_ms"));
    EXPECT_LT(d.translation_mm, 1.0);
    EXPECT_LT(radToDeg(d.rotation_rad), 0.5);
    // Both parts are registered early, while their sweep went on: only ICP remained at its end.
    // The second at 70 % of the first one's frames (config/line.yaml's default share); the first,
    // with no sweep before it, once its cloud showed the whole part on its support: later than
    // 70 % (the part lies in the middle of the sweep), before the sweep's end.
    EXPECT_EQ(p.string("registration"), "early");
    EXPECT_GT(p.number("early_global_ms"), 0.0);
    EXPECT_EQ(p.number("timing_ms.global"), 0.0);
    EXPECT_LT(p.number("early_frames"), p.number("frames"));
    if (k == 0) {
      EXPECT_GT(p.number("early_frames"), 0.7 * p.number("frames"));
    } else {
      // The first chunk (8 frames) that reaches the share.
      const double at = std::ceil(0.7 * parts[0].number("frames"));
      EXPECT_GE(p.number("early_frames"), at);
      EXPECT_LT(p.number("early_frames"), at + 8);
    }
    // The reported Euler angles are those of the matrix (R = Rz Ry Rx).
    const Eigen::Vector3d e = eulerZyxFromRotation(measured.linear());
    EXPECT_NEAR(p.number("euler_zyx_deg.rz"), radToDeg(e.z()), 1e-3);
    EXPECT_NEAR(p.number("euler_zyx_deg.rx"), radToDeg(e.x()), 1e-3);
  }
}

TEST(LineRun, SigtermDuringASweepFinishesThatPartAndExitsZero) {
  TempDir dir;
  write(dir.path / "scenario.yaml", scenarioYaml());
  writeTrueModel(dir.path / "calib.yaml");
  write(dir.path / "line.yaml",
        lineYaml("  file: calib.yaml\n", "  seed: 8\n  exchange_s: 0.05\n",  // endless cell
                 "  early_registration_first_sweep: false\n"));
  const pid_t pid = start({"run", "--config", (dir.path / "line.yaml").string()}, dir.path);
  // Wait for the first part (stdout), then stop during the next sweep.
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (lines(dir.path / "stdout.txt").empty() && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  ASSERT_FALSE(lines(dir.path / "stdout.txt").empty()) << readText(dir.path / "stderr.txt");
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  ::kill(pid, SIGTERM);
  const int code = test::finishProcess(pid, 60);
  const std::string err = readText(dir.path / "stderr.txt");
  EXPECT_EQ(code, 0) << err;
  const std::vector<Json> parts = parsedParts(dir.path / "stdout.txt");
  ASSERT_GE(parts.size(), 1u);
  // The part in progress at the signal was finished (its sweep complete) and reported.
  // (Between two sweeps there is no part to finish: the line stops at once.)
  const std::size_t at = err.find("stop requested (signal): finishing part ");
  ASSERT_TRUE(at != std::string::npos ||
              err.find("stop requested (signal): no part in progress") != std::string::npos)
      << err;
  if (at != std::string::npos) {
    const int stopped_part = std::atoi(err.c_str() + at + 40);
    EXPECT_EQ(parts.back().number("part"), stopped_part) << err;
  }
  for (const Json& p : parts) {
    EXPECT_EQ(p.number("sweep_complete"), 1.0);
    EXPECT_EQ(p.string("status"), "ok") << p.string("reason");
  }
  // Without the first sweep's rule the first part is registered globally at its sweep's end.
  EXPECT_EQ(parts[0].string("registration"), "global");
  EXPECT_EQ(parts[0].number("early_frames"), 0.0);
  EXPECT_NE(err.find("stopped by signal"), std::string::npos) << err;
}

TEST(LineRun, ARecordedLineReplaysToTheSamePoses) {
  TempDir dir;
  write(dir.path / "scenario.yaml", scenarioYaml());
  writeTrueModel(dir.path / "calib.yaml");
  write(dir.path / "line.yaml",
        lineYaml("  file: calib.yaml\n", "  seed: 3\n  parts: 2\n  exchange_s: 0.2\n"));
  ASSERT_EQ(run({"run", "--config", (dir.path / "line.yaml").string(), "--as-fast-as-possible",
                 "--out", (dir.path / "live.jsonl").string(), "--record",
                 (dir.path / "rec").string()},
                dir.path),
            0)
      << readText(dir.path / "stderr.txt");
  ASSERT_EQ(run({"run", "--config", (dir.path / "line.yaml").string(), "--source",
                 (dir.path / "rec").string(), "--as-fast-as-possible", "--out",
                 (dir.path / "replay.jsonl").string()},
                dir.path),
            0)
      << readText(dir.path / "stderr.txt");
  const std::vector<Json> live = parsedParts(dir.path / "live.jsonl");
  const std::vector<Json> replay = parsedParts(dir.path / "replay.jsonl");
  ASSERT_EQ(live.size(), 2u);
  ASSERT_EQ(replay.size(), 2u);
  for (std::size_t k = 0; k < 2; ++k) {
    EXPECT_EQ(replay[k].number("part"), live[k].number("part"));
    EXPECT_EQ(replay[k].number("frames"), live[k].number("frames"));
    EXPECT_EQ(replay[k].number("t_first_ns"), live[k].number("t_first_ns"));
    EXPECT_EQ(replay[k].number("t_last_ns"), live[k].number("t_last_ns"));
    EXPECT_EQ(replay[k].number("sweep_complete"), 1.0);
    ASSERT_EQ(replay[k].string("status"), "ok") << replay[k].string("reason");
    // The early registration started at the same frame (the first part's too: it depends on the
    // points alone, not on timing) and took the same path.
    EXPECT_EQ(replay[k].number("early_frames"), live[k].number("early_frames"));
    EXPECT_GT(live[k].number("early_frames"), 0.0);
    EXPECT_EQ(replay[k].string("registration"), live[k].string("registration"));
    const PoseDifference d = poseDifference(matrixAt(replay[k], "T_base_object"),
                                            matrixAt(live[k], "T_base_object"));
    EXPECT_LT(d.translation_mm, 1e-3);
    EXPECT_LT(d.rotation_rad, 1e-5);
  }
}

TEST(LineRun, BadLineYamlIsOneErrorLineAndNoOutput) {
  TempDir dir;
  write(dir.path / "scenario.yaml", scenarioYaml());
  write(dir.path / "line.yaml", lineYaml("  file: calib.yaml\n", "  part: 3\n"));
  EXPECT_EQ(run({"run", "--config", (dir.path / "line.yaml").string(), "--out",
                 (dir.path / "parts.jsonl").string()},
                dir.path),
            1);
  const std::string err = readText(dir.path / "stderr.txt");
  EXPECT_EQ(err.rfind("lscan: error: ", 0), 0u) << err;
  EXPECT_NE(err.find("line.yaml:7: twin.part: unknown key"), std::string::npos) << err;
  EXPECT_EQ(std::count(err.begin(), err.end(), '\n'), 1) << err;
  EXPECT_FALSE(fs::exists(dir.path / "parts.jsonl"));
  // A value out of range names the key and the range.
  write(dir.path / "line.yaml",
        lineYaml("  file: calib.yaml\n", "  placement_offset_mm: 30\n"));
  EXPECT_EQ(run({"run", "--config", (dir.path / "line.yaml").string()}, dir.path), 1);
  EXPECT_NE(readText(dir.path / "stderr.txt").find("twin.placement_offset_mm: out of range: 30"),
            std::string::npos);
  // A recording without the scan signal cannot be cut into parts.
  writeTrueModel(dir.path / "calib.yaml");
  write(dir.path / "line.yaml", lineYaml("  file: calib.yaml\n", ""));
  fs::create_directories(dir.path / "rec");
  write(dir.path / "rec/sequence.yaml",
        "format_version: 1\nwidth: 1280\nheight: 1024\npixel_format: mono8\nframe_count: 0\n"
        "frame_rate_hz: 93\nframes: frames.raw\nrobot_pose_format: axis_angle\n"
        "robot_pose_unit: mm\nrobot_clock_offset_ns: 0\n");
  write(dir.path / "rec/frames.raw", "");
  write(dir.path / "rec/frames.csv", "frame,t_ns\n");
  write(dir.path / "rec/robot.csv", "t_ns,x,y,z,rx,ry,rz\n");
  EXPECT_EQ(run({"run", "--config", (dir.path / "line.yaml").string(), "--source",
                 (dir.path / "rec").string()},
                dir.path),
            1);
  EXPECT_NE(readText(dir.path / "stderr.txt").find("robot.csv:1: scan_id: no scan_id column"),
            std::string::npos)
      << readText(dir.path / "stderr.txt");
}

}  // namespace
}  // namespace lscan
