// `lscan simulate cell --serve CELL.yaml`: the twin cell as the devices of a real cell on
// loopback. Its camera is a GigE Vision device (Aravis' in-process fake camera rendering the
// twin at each buffer's time stamp, sim/fake_camera.hpp) and its UR5 speaks RTDE on a TCP port
// (sim/rtde_server.hpp), both on one time line that starts --start-s after start-up. `lscan run`
// with camera: genicam and robot: rtde (config/cell-loopback.yaml) connects to them exactly as to
// a real cell. --fault schedules the devices' faults on that time line (the camera gone and back,
// the robot stream stalled, its clock jumping, its connection dropped).
#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <cstdlib>
#include <fstream>
#include <iostream>
#include <memory>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "apps/cli_common.hpp"
#include "apps/line/line_config.hpp"
#include "calib/input_error.hpp"
#include "calib/pose.hpp"
#include "sim/fake_camera.hpp"
#include "sim/line_stream_server.hpp"
#include "sim/live_cell.hpp"
#include "sim/rtde_server.hpp"
#include "sim/scenario.hpp"

namespace lscan::apps {
namespace {

std::atomic<bool> g_serve_stop{false};
extern "C" void onServeStopSignal(int) { g_serve_stop.store(true); }

/// A fault on the cell's time line (--fault KIND@AT_S[:ARG]).
struct CellFault {
  enum class Kind : std::uint8_t { kCameraGone, kRobotStall, kRobotClockJump, kRobotDrop };
  Kind kind = Kind::kRobotStall;
  double at_s = 0.0;  ///< after the cell's start
  double arg = 0.0;   ///< camera-gone: seconds away; robot-stall: ms; robot-clock-jump: ms
  std::string text;   ///< as given
  bool done = false;
  std::int64_t camera_back_ns = 0;  ///< camera-gone: when it comes back (steady clock)
};

CellFault parseFault(const std::string& text) {
  const auto bad = [&](const std::string& why) {
    return std::runtime_error("--fault " + text + ": " + why +
                              " (KIND@AT_S[:ARG]: camera-gone@T:SECONDS, robot-stall@T:MS, "
                              "robot-clock-jump@T:MS, robot-drop@T)");
  };
  CellFault f;
  f.text = text;
  const std::size_t at = text.find('@');
  if (at == std::string::npos) throw bad("no @");
  const std::string kind = text.substr(0, at);
  const std::string rest = text.substr(at + 1);
  const std::size_t colon = rest.find(':');
  const auto number = [&](const std::string& v, const char* what) {
    char* end = nullptr;
    const double x = std::strtod(v.c_str(), &end);
    if (v.empty() || end != v.c_str() + v.size() || !std::isfinite(x)) {
      throw bad(std::string("the ") + what + " is not a number");
    }
    return x;
  };
  f.at_s = number(rest.substr(0, colon), "time");
  if (f.at_s < 0) throw bad("the time is negative");
  const bool has_arg = colon != std::string::npos;
  if (kind == "camera-gone") {
    f.kind = CellFault::Kind::kCameraGone;
  } else if (kind == "robot-stall") {
    f.kind = CellFault::Kind::kRobotStall;
  } else if (kind == "robot-clock-jump") {
    f.kind = CellFault::Kind::kRobotClockJump;
  } else if (kind == "robot-drop") {
    f.kind = CellFault::Kind::kRobotDrop;
    if (has_arg) throw bad("robot-drop takes no argument");
    return f;
  } else {
    throw bad("unknown kind '" + kind + "'");
  }
  if (!has_arg) throw bad("needs its argument");
  f.arg = number(rest.substr(colon + 1), "argument");
  if (f.kind != CellFault::Kind::kRobotClockJump && f.arg <= 0) throw bad("must be > 0");
  return f;
}

struct CellServeOptions {
  std::string config;
  int rtde_port = 30004;
  int line_port = -1;  ///< line_tcp: -1 is CELL.yaml's robot.port
  std::string serial = "LSCAN-TWIN";
  double start_s = 2.0;
  bool start_when_streaming = false;
  double camera_packet_loss_permille = 0.0;
  double duration_s = 0.0;
  std::string truth_out;
  int scan_bit = 0;
  int scan_register = 0;
  bool quiet = false;
  std::vector<std::string> faults;
};

std::int64_t steadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

void serveCell(const CellServeOptions& o) {
  std::vector<CellFault> faults;
  for (const std::string& f : o.faults) faults.push_back(parseFault(f));
  const LineConfig config = readLineConfig(o.config);
  sim::Scenario scenario = config.twin.scenario.empty() ? sim::defaultScenario()
                                                        : sim::readScenario(config.twin.scenario);
  if (config.twin.noise_free) scenario.imaging.noise_free = true;
  if (!o.truth_out.empty() && config.twin.cell.part_count <= 0) {
    throw InputError(o.config, 0, "twin.parts", "--truth-out needs a finite cell (twin.parts > 0)");
  }
  sim::LiveCell cell(scenario, config.twin.cell, config.twin.seed);
  if (!cell.valid()) throw std::runtime_error("the twin cell cannot run: " + cell.reason());
  if (!o.truth_out.empty()) {
    const std::string tmp = o.truth_out + ".tmp";
    {
      std::ofstream out(tmp);
      if (!out) throw InputError(o.truth_out, 0, "", "cannot create the file");
      for (int id = 1; id <= config.twin.cell.part_count; ++id) {
        out << sim::livePartTruthJson(cell.part(id)) << "\n";
      }
    }
    std::filesystem::rename(tmp, o.truth_out);
  }

  // The cell's time line: from start-up, or from the moment a client first starts the camera's
  // acquisition (0 until then).
  const std::int64_t start_ns = static_cast<std::int64_t>(o.start_s * 1e9);
  std::atomic<std::int64_t> epoch_ns{o.start_when_streaming ? 0 : steadyNs() + start_ns};
  sim::FakeCameraOptions camera_options;
  camera_options.serial = o.serial;
  camera_options.deferred_epoch = &epoch_ns;
  camera_options.gvsp_lost_ratio = o.camera_packet_loss_permille * 1e-3;
  sim::TwinFakeCamera camera(cell, 0, camera_options);
  sim::RtdeServerOptions rtde_options;
  rtde_options.port = o.rtde_port;
  rtde_options.pace_deferred_epoch = &epoch_ns;
  rtde_options.pace_t0_robot_ns = cell.startNs() - cell.robotClockOffsetNs();
  sim::RtdeServer rtde(
      sim::twinRtdeSource(cell, Eigen::Isometry3d::Identity(), o.scan_bit, o.scan_register),
      rtde_options);
  // CELL.yaml's robot: line_tcp / line_udp: the same stream as text lines too.
  std::unique_ptr<sim::LineStreamServer> line_stream;
  const bool line_robot =
      config.robot.type == RobotType::kLineTcp || config.robot.type == RobotType::kLineUdp;
  if (line_robot) {
    sim::LineStreamServerOptions lo;
    lo.udp = config.robot.type == RobotType::kLineUdp;
    lo.port = lo.udp || o.line_port < 0 ? config.robot.line.port : o.line_port;
    lo.pose_format = config.robot.line.format.pose_format;
    lo.unit = config.robot.line.format.unit;
    lo.pace_deferred_epoch = &epoch_ns;
    lo.pace_t0_robot_ns = rtde_options.pace_t0_robot_ns;
    line_stream = std::make_unique<sim::LineStreamServer>(sim::twinLineSource(cell), lo);
  }
  if (!o.quiet) {
    std::fprintf(stderr,
                 "lscan simulate cell: serving camera %s (GigE Vision on 127.0.0.1) and the UR5's "
                 "RTDE on 127.0.0.1:%d (scan signal: digital output %d, output_int_register_%d)",
                 camera.deviceId().c_str(), rtde.port(), o.scan_bit, o.scan_register);
    if (line_stream) {
      std::fprintf(stderr, ", its line stream %s 127.0.0.1:%d",
                   config.robot.type == RobotType::kLineUdp ? "in UDP datagrams to" : "on TCP",
                   line_stream->port());
    }
    std::fprintf(stderr, "; the cell starts %.1f s after %s; SIGINT / SIGTERM stop\n", o.start_s,
                 o.start_when_streaming ? "a client first starts the camera" : "start-up");
  }
  // The ready line on stdout, for scripts and tests.
  std::printf("{\"camera\": \"%s\", \"rtde_port\": %d", camera.deviceId().c_str(), rtde.port());
  if (line_stream) std::printf(", \"line_port\": %d", line_stream->port());
  std::printf("}\n");
  std::fflush(stdout);

  g_serve_stop.store(false);
  struct sigaction action {};
  action.sa_handler = onServeStopSignal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);
  const std::int64_t serve_start_ns = steadyNs();
  std::int64_t next_status_ns = serve_start_ns + 10'000'000'000;
  bool said_ended = false;
  const auto note = [&](const std::string& line) {
    if (!o.quiet) std::fprintf(stderr, "lscan simulate cell: %s\n", line.c_str());
  };
  while (!g_serve_stop.load()) {
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
    const std::int64_t now = steadyNs();
    if (epoch_ns.load() == 0 && camera.buffersFilled() > 0) {
      epoch_ns.store(now + start_ns);
      char line[96];
      std::snprintf(line, sizeof line, "a client started the camera: the cell starts in %.1f s",
                    o.start_s);
      note(line);
    }
    if (!said_ended && rtde.ended()) {
      said_ended = true;
      note("the cell has ended (its last part swept)");
    }
    for (CellFault& f : faults) {
      if (epoch_ns.load() == 0) break;
      if (f.camera_back_ns != 0 && now >= f.camera_back_ns) {
        f.camera_back_ns = 0;
        camera.powerOn();
        note("fault " + f.text + ": the camera is back");
      }
      if (f.done || now < epoch_ns.load() + static_cast<std::int64_t>(f.at_s * 1e9)) continue;
      f.done = true;
      switch (f.kind) {
        case CellFault::Kind::kCameraGone:
          camera.powerOff();
          f.camera_back_ns = now + static_cast<std::int64_t>(f.arg * 1e9);
          note("fault " + f.text + ": the camera is gone");
          break;
        case CellFault::Kind::kRobotStall:
          rtde.stallFor(static_cast<int>(f.arg));
          note("fault " + f.text + ": the robot stream stalls");
          break;
        case CellFault::Kind::kRobotClockJump:
          rtde.jumpClockBy(static_cast<std::int64_t>(f.arg));
          note("fault " + f.text + ": the robot's clock jumps");
          break;
        case CellFault::Kind::kRobotDrop:
          rtde.dropClient();
          note("fault " + f.text + ": the robot drops its client");
          break;
      }
    }
    if (o.duration_s > 0 && static_cast<double>(now - serve_start_ns) * 1e-9 >= o.duration_s) break;
    if (!o.quiet && now >= next_status_ns) {
      std::fprintf(stderr,
                   "lscan simulate cell: %.0f s: %ld frames rendered, %ld RTDE packages sent, "
                   "%ld RTDE clients%s\n",
                   static_cast<double>(now - serve_start_ns) * 1e-9, camera.framesRendered(),
                   rtde.packagesSent(), rtde.clients(), rtde.ended() ? ", the cell has ended" : "");
      next_status_ns = now + 10'000'000'000;
    }
  }
  if (!o.quiet) {
    std::fprintf(stderr,
                 "lscan simulate cell: stopped: %ld frames rendered, %ld RTDE packages sent\n",
                 camera.framesRendered(), rtde.packagesSent());
  }
}

}  // namespace

void addSimulateCellCommand(CLI::App* simulate) {
  auto opts = std::make_shared<CellServeOptions>();
  CLI::App* cmd = simulate->add_subcommand(
      "cell",
      "Serve the live twin cell as the devices of a real cell on loopback, until stopped: its "
      "camera as a GigE Vision device (Aravis' fake camera, id Aravis-Fake-<serial>, rendering "
      "the twin at each buffer's time stamp) and its UR5 as an RTDE controller (protocol 2: "
      "timestamp, actual_TCP_pose, actual_digital_output_bits, output_int_register_N) streaming "
      "the reported poses and the scan signal. The cell's parts, seed and scenario come from the "
      "twin: section of CELL.yaml (a line.yaml). With robot: {type: line_tcp | line_udp} there, "
      "the robot stream is also served as text lines in that section's pose format (TCP: on "
      "--line-port or robot.port; UDP: datagrams to robot.port). Prints one JSON line {camera, "
      "rtde_port[, line_port]} on stdout once serving. `lscan run --config "
      "config/cell-loopback.yaml` connects to it.\n"
      "Example: lscan simulate cell --serve config/cell.yaml");
  cmd->add_option("--serve", opts->config, "the cell: a line.yaml whose twin: section is served")
      ->required();
  cmd->add_option("--rtde-port", opts->rtde_port, "RTDE's TCP port on 127.0.0.1 (0: a free one)")
      ->capture_default_str()
      ->check(CLI::Range(0, 65535));
  cmd->add_option("--line-port", opts->line_port,
                  "with robot: {type: line_tcp} in CELL.yaml: the line stream's TCP port on "
                  "127.0.0.1 (0: a free one; default: robot.port)")
      ->check(CLI::Range(0, 65535));
  cmd->add_option("--camera-serial", opts->serial, "the fake camera's serial number")
      ->capture_default_str();
  cmd->add_option("--start-s", opts->start_s,
                  "the cell's time line starts this long after start-up (time to connect), or "
                  "with --start-when-streaming after a client first starts the camera")
      ->capture_default_str()
      ->check(CLI::Range(0.0, 3600.0));
  cmd->add_option("--camera-packet-loss", opts->camera_packet_loss_permille,
                  "GVSP packets the camera does not send, per thousand (10: 1 %; Aravis' fake "
                  "camera does not resend them)")
      ->check(CLI::Range(0.0, 1000.0));
  cmd->add_flag("--start-when-streaming", opts->start_when_streaming,
                "start the cell's time line (--start-s after) when a client first starts the "
                "camera's acquisition, i.e. when the line is ready, however long its start-up "
                "took; until then the camera's frames are black and the robot sends nothing");
  cmd->add_option("--duration-s", opts->duration_s, "stop after this long (0: until stopped)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--truth-out", opts->truth_out,
                  "write every part's true pose here first (JSON lines; needs twin.parts > 0)");
  cmd->add_option("--scan-bit", opts->scan_bit, "digital output carrying the scan signal")
      ->capture_default_str()
      ->check(CLI::Range(0, 63));
  cmd->add_option("--scan-register", opts->scan_register,
                  "output_int_register_N carrying the scan id")
      ->capture_default_str()
      ->check(CLI::Range(0, 47));
  cmd->add_option("--fault", opts->faults,
                  "a device fault at AT_S seconds of the cell's time line (repeatable): "
                  "camera-gone@AT_S:SECONDS (the camera leaves the network and comes back as a "
                  "camera just started), robot-stall@AT_S:MS (no RTDE package for that long), "
                  "robot-clock-jump@AT_S:MS (the controller's clock steps, < 0: back), "
                  "robot-drop@AT_S (the RTDE connection is closed)");
  cmd->add_flag("-q,--quiet", opts->quiet, "no status lines on stderr");
  cmd->callback([opts]() { serveCell(*opts); });
}

}  // namespace lscan::apps
