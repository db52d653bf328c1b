// `lscan run --config config/line.yaml`: the production line. Calibration first (read, or on
// site), then parts are scanned one after another from the live twin cell or a recording, one
// JSON line per finished part (apps/line/line_runner.hpp).
#include <CLI/CLI.hpp>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <csignal>
#include <cstdio>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <optional>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/cli_common.hpp"
#include "apps/config/registration_config.hpp"
#include "apps/line/cell_source.hpp"
#include "apps/line/device_cell_source.hpp"
#include "apps/line/line_calibration.hpp"
#include "apps/line/line_config.hpp"
#include "apps/line/line_outputs.hpp"
#include "apps/line/part_log.hpp"
#include "apps/line/line_board.hpp"
#include "apps/line/line_runner.hpp"
#include "apps/line/live_view.hpp"
#include "apps/line/web_server.hpp"
#include "apps/pose_measurement.hpp"
#include "calib/input_error.hpp"
#include "calib/pose.hpp"
#include "calib/scan_recording.hpp"
#include "calib/sensor_model_io.hpp"
#include "lscan/version.hpp"
#include "pipeline/point_cloud.hpp"
#include "registration/mesh_io.hpp"
#include "sim/live_cell.hpp"
#include "sim/scenario.hpp"

namespace lscan::apps {
namespace {

std::atomic<bool> g_stop{false};
static_assert(std::atomic<bool>::is_always_lock_free);

extern "C" void onStopSignal(int) { g_stop.store(true); }

struct RunOptions {
  std::string config;
  std::string source;
  std::string out;
  std::string truth_out;
  std::string record;
  std::string keep_clouds;
  double duration_s = 0.0;
  double drain_s = 10.0;
  int http_port = -1;  ///< >= 0: serve the web page on this port (0: any free one)
  bool as_fast_as_possible = false;
  bool quiet = false;
};

/// An output stream of JSON lines: stdout or a file, flushed after every line.
class LineOutput {
 public:
  explicit LineOutput(const std::string& path) {
    if (path.empty()) return;
    file_ = std::fopen(path.c_str(), "w");
    if (file_ == nullptr) throw InputError(path, 0, "", "cannot create the output file");
  }
  ~LineOutput() {
    if (file_ != nullptr) std::fclose(file_);
  }
  LineOutput(const LineOutput&) = delete;
  LineOutput& operator=(const LineOutput&) = delete;
  void write(const std::string& line) {
    std::FILE* f = file_ != nullptr ? file_ : stdout;
    std::fputs(line.c_str(), f);
    std::fputc('\n', f);
    std::fflush(f);
  }

 private:
  std::FILE* file_ = nullptr;
};

/// The page's files: share/lscan/web beside the executable's bin/ (the build puts them there).
std::filesystem::path webRoot() {
  std::error_code ec;
  const std::filesystem::path exe = std::filesystem::read_symlink("/proc/self/exe", ec);
  if (ec) throw std::runtime_error("the web page's files cannot be found (/proc/self/exe)");
  return exe.parent_path().parent_path() / "share" / "lscan" / "web";
}

std::string jsonNumber(double v, int digits = 10) {
  if (!std::isfinite(v)) return "null";
  return formatSignificant(v, digits);
}

/// What the page shows of the calibration in use: its file, its summary line, the intrinsics,
/// the laser plane, T_end_cam's translation and the file's residuals, 1-sigma and warnings.
std::string calibrationJson(const std::filesystem::path& file, const LineCalibration& c) {
  calib::CalibrationInfo info;
  try {
    info = calib::readSensorModel(file, {false, false}).info;
  } catch (const InputError&) {
    // The model was read or written already; without its metadata the page shows the rest.
  }
  const calib::SensorModel& m = c.model;
  std::string s = "{\"file\": \"" + jsonEscape(file.string()) + "\"";
  s += ", \"summary\": \"" + jsonEscape(c.summary) + "\"";
  s += ", \"on_site\": " + std::string(c.calibrated_on_site ? "true" : "false");
  if (!info.date_utc.empty()) s += ", \"date_utc\": \"" + jsonEscape(info.date_utc) + "\"";
  s += ", \"fx_px\": " + jsonNumber(m.camera.fx) + ", \"fy_px\": " + jsonNumber(m.camera.fy);
  s += ", \"cx_px\": " + jsonNumber(m.camera.cx) + ", \"cy_px\": " + jsonNumber(m.camera.cy);
  s += ", \"plane_distance_mm\": " + jsonNumber(m.laser_plane.distance_mm);
  const Eigen::Vector3d t = m.T_end_cam.translation();
  s += ", \"T_end_cam_t_mm\": \"" + formatFixed(t.x(), 3) + ", " + formatFixed(t.y(), 3) + ", " +
       formatFixed(t.z(), 3) + "\"";
  for (const auto& [k, v] : info.residuals) s += ", \"" + jsonEscape(k) + "\": " + jsonNumber(v);
  for (const auto& [k, v] : info.sigmas) {
    s += ", \"sigma_" + jsonEscape(k) + "\": " + jsonNumber(v);
  }
  std::string warnings;
  for (const std::string& w : info.warnings) warnings += (warnings.empty() ? "" : "; ") + w;
  if (!warnings.empty()) s += ", \"advice\": \"" + jsonEscape(warnings) + "\"";
  return s + "}";
}

/// The model's triangles for the page's 3-D view (object frame, mm).
std::string modelJson(const registration::TriangleMesh& mesh) {
  std::string s = "{\"vertices_mm\": [";
  for (std::size_t i = 0; i < mesh.vertices_mm.size(); ++i) {
    const Eigen::Vector3d& v = mesh.vertices_mm[i];
    s += (i ? ",[" : "[") + formatSignificant(v.x(), 9) + "," + formatSignificant(v.y(), 9) + "," +
         formatSignificant(v.z(), 9) + "]";
  }
  s += "], \"triangles\": [";
  for (std::size_t i = 0; i < mesh.faces.size(); ++i) {
    const auto& f = mesh.faces[i];
    s += (i ? ",[" : "[") + std::to_string(f[0]) + "," + std::to_string(f[1]) + "," +
         std::to_string(f[2]) + "]";
  }
  return s + "]}";
}

void checkCameraSize(const calib::CameraModel& camera, int width, int height,
                     const std::filesystem::path& calib_file, const std::string& what) {
  if (camera.width == width && camera.height == height) return;
  throw InputError(calib_file.string(), 0, "image_width",
                   "the model's camera is " + std::to_string(camera.width) + "x" +
                       std::to_string(camera.height) + " but " + what + " gives " +
                       std::to_string(width) + "x" + std::to_string(height) + " frames");
}

/// The calibration's id: its date when the file records one, else the file's name and time.
std::string runCalibrationId(const std::filesystem::path& file) {
  try {
    const calib::LoadedSensorModel m = calib::readSensorModel(file, {false, false});
    if (!m.info.date_utc.empty()) return file.filename().string() + "@" + m.info.date_utc;
  } catch (const InputError&) {
    // Checked before: the model the line uses was read from it.
  }
  std::error_code ec;
  const auto t = std::filesystem::last_write_time(file, ec);
  if (ec) return file.filename().string();
  const std::time_t unix_s = std::chrono::system_clock::to_time_t(
      std::chrono::time_point_cast<std::chrono::system_clock::duration>(
          std::chrono::file_clock::to_sys(t)));
  std::tm tm{};
  gmtime_r(&unix_s, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return file.filename().string() + "@" + buf;
}

/// The sensor model file's stated 1-sigma (its `sigmas:` map), for each part's pose covariance.
std::map<std::string, double> calibrationSigmas(const std::filesystem::path& file) {
  try {
    return calib::readSensorModel(file, {false, false}).info.sigmas;
  } catch (const InputError&) {
    return {};  // checked before: the model the line uses was read from it
  }
}

/// Between parts: the PLC's command (Modbus coils), acted on before the next sweep begins.
class PlcCommands {
 public:
  /// `board` (may be null) shows the line's state on the web page; `page_calibration` is set by
  /// the page's calibrate button (a web server thread) and taken here between parts.
  PlcCommands(LineOutputs& outputs, const LineConfig& config, const sim::Scenario& scenario,
              bool quiet, LineBoard* board, std::atomic<bool>& page_calibration)
      : outputs_(outputs),
        config_(config),
        scenario_(scenario),
        quiet_(quiet),
        board_(board),
        page_calibration_(page_calibration) {}
  PartDecision beforePart(std::int32_t part) {
    PartDecision d;
    LineCommand command = outputs_.pendingCommand();
    if (command == LineCommand::kNone && page_calibration_.exchange(false)) {
      // The operator page's request: the same on-site calibration as the PLC's coil.
      d.model = calibrate("by the operator page");
      if (d.model) d.model_sigmas = calibrationSigmas(config_.calibration.file);
      d.scan = !paused_;
      return d;
    }
    if (command == LineCommand::kPause && !paused_) {
      paused_ = true;
      outputs_.event("paused", "by the PLC, before part " + std::to_string(part));
      setState(LineState::kPaused);
      note("paused by the PLC");
    } else if (command == LineCommand::kResume && paused_) {
      paused_ = false;
      outputs_.event("resumed", "by the PLC, from part " + std::to_string(part));
      setState(LineState::kRunning);
      note("resumed by the PLC");
    } else if (command == LineCommand::kCalibrate) {
      d.model = calibrate("by the PLC");
      if (d.model) d.model_sigmas = calibrationSigmas(config_.calibration.file);
      outputs_.acknowledge(command, d.model.has_value());
      d.scan = !paused_;
      return d;
    }
    if (command != LineCommand::kNone) outputs_.acknowledge(command, true);
    d.scan = !paused_;
    return d;
  }

 private:
  /// An on-site calibration between parts; the line keeps its model when it fails.
  std::optional<calib::SensorModel> calibrate(const std::string& by) {
    setState(LineState::kCalibrating);
    outputs_.event("calibration_requested", by);
    LineCalibrationConfig c = config_.calibration;
    c.mode = CalibrationMode::kOnSite;
    std::optional<calib::SensorModel> model;
    try {
      const LineCalibration done = prepareLineCalibration(c, scenario_, config_.twin.seed, true);
      outputs_.event("calibration", done.summary);
      outputs_.setCalibration(runCalibrationId(c.file), fileChecksum(c.file));
      if (board_) board_->setCalibrationJson(calibrationJson(c.file, done));
      note(done.summary);
      model = done.model;
    } catch (const std::exception& e) {
      outputs_.event("calibration_failed", e.what());
      note(std::string("on-site calibration failed, the line keeps its model: ") + e.what());
    }
    setState(paused_ ? LineState::kPaused : LineState::kRunning);
    return model;
  }
  void setState(LineState state) {
    outputs_.setState(state);
    if (board_) board_->setState(lineStateName(state));
  }
  void note(const std::string& what) const {
    if (!quiet_) std::fprintf(stderr, "lscan run: %s\n", what.c_str());
  }

  LineOutputs& outputs_;
  const LineConfig& config_;
  const sim::Scenario& scenario_;
  bool quiet_;
  LineBoard* board_;
  std::atomic<bool>& page_calibration_;
  bool paused_ = false;
};

std::string runPercentilesText(std::vector<double> v) {
  if (v.empty()) return "none";
  std::sort(v.begin(), v.end());
  auto at = [&](double p) {
    const auto rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(v.size())));
    return v[std::clamp<std::size_t>(rank, 1, v.size()) - 1];
  };
  char buf[96];
  std::snprintf(buf, sizeof buf, "p50 %.3f ms, p99 %.3f ms (%zu parts)", at(0.5), at(0.99),
                v.size());
  return buf;
}

void runLineCommand(const RunOptions& o) {
  const LineConfig config = readLineConfig(o.config);
  sim::Scenario scenario = config.twin.scenario.empty() ? sim::defaultScenario()
                                                        : sim::readScenario(config.twin.scenario);
  if (config.twin.noise_free) scenario.imaging.noise_free = true;
  if (!o.truth_out.empty() && !o.source.empty()) {
    throw CLI::ValidationError("--truth-out", "only for the live twin (no --source)");
  }
  // The pieces that need no calibration are checked first, so that a bad input fails fast.
  const registration::TriangleMesh mesh = registration::loadMesh(config.model);
  PoseMeasurementOptions measure_options;
  registration::RobotPoseNoise robot_noise = RegistrationConfig{}.robot_noise;
  if (!config.registration.empty()) {
    const RegistrationConfig r = readRegistrationConfig(config.registration);
    robot_noise = r.robot_noise;
    measure_options.sampling = r.sampling;
    measure_options.model = r.model;
    measure_options.global = r.global_alignment;
    measure_options.support = r.support;
  }
  std::unique_ptr<calib::ScanRecording> recording;
  if (!o.source.empty()) {
    recording = std::make_unique<calib::ScanRecording>(calib::readScanRecording(o.source));
    if (!recording->info.robot_scan_id) {
      throw InputError((recording->directory / "robot.csv").string(), 1, "scan_id",
                       "no scan_id column: lscan run cuts frames into parts by the robot's scan "
                       "signal (docs/formats.md, \"The scan signal\")");
    }
  }
  const bool devices = !recording && config.camera.type == CameraType::kGenicam;
  if (devices && !o.truth_out.empty()) {
    throw CLI::ValidationError("--truth-out", "only for the live twin (camera.type twin)");
  }
  std::unique_ptr<sim::LiveCell> cell;
  if (!recording && !devices) {
    cell = std::make_unique<sim::LiveCell>(scenario, config.twin.cell, config.twin.seed);
    if (!cell->valid()) throw std::runtime_error("the twin cell cannot run: " + cell->reason());
  }
  if (!o.keep_clouds.empty()) {
    std::error_code ec;
    std::filesystem::create_directories(o.keep_clouds, ec);
    if (ec) throw InputError(o.keep_clouds, 0, "", "cannot create the directory: " + ec.message());
  }

  // The web page starts first (a port in use stops here, before anything is logged), so that
  // the operator sees the calibration too.
  std::unique_ptr<LineBoard> board;
  std::atomic<bool> page_calibration{false};  // outlives the server, whose threads set it
  std::unique_ptr<WebServer> web;
  if (config.http.enabled || o.http_port >= 0) {
    board = std::make_unique<LineBoard>();
    board->setIdentity(config.results.cell_id, kVersion);
    board->setModelJson(modelJson(mesh));
    board->setState("calibrating");
    WebServerOptions w;
    w.bind = config.http.bind;
    w.port = o.http_port >= 0 ? o.http_port : config.http.port;
    w.token = config.http.token;
    w.web_root = webRoot();
    w.events_hz = config.http.events_hz;
    w.max_clients = config.http.max_clients;
    try {
      web = std::make_unique<WebServer>(w, *board, [&page_calibration] {
        page_calibration = true;
        return std::string("an on-site calibration runs before the next part");
      });
    } catch (const std::runtime_error& e) {
      if (o.http_port >= 0) throw std::runtime_error(std::string("--http-port: ") + e.what());
      throw InputError(config.file.string(), 0, "http.port", e.what());
    }
    if (!o.quiet) std::cerr << "lscan run: web page at " << web->url() << "\n";
  }

  // The outputs before anything is scanned: a part log that cannot be written, a Modbus port in
  // use, a bad password file stop here.
  LineOutputs outputs(config, std::string("lscan ") + kVersion + ", cell " +
                                  config.results.cell_id + ", config " + o.config +
                                  (recording ? ", recording " + o.source : ", live twin"));
  if (!o.quiet) std::cerr << "lscan run: outputs: " << outputs.describe() << "\n";
  if (const std::string note = outputs.previousRunNote(); !note.empty() && !o.quiet)
    std::cerr << "lscan run: warning: " << note << "\n";
  if (board) {
    // The page's history starts with the part log's last hour (earlier runs of this line too).
    PartLog history(outputs.databasePath(), PartLog::Access::kReadOnly);
    PartQuery q;
    q.since_unix_ns = unixNowNs() - 3600LL * 1'000'000'000LL;
    q.limit = 4000;
    q.newest_first = true;
    std::vector<PartRecord> recent = history.parts(q);
    for (auto it = recent.rbegin(); it != recent.rend(); ++it) {
      auto p = std::make_shared<BoardPart>();
      p->part = it->part;
      p->finished_unix_ms = it->logged_unix_ns / 1'000'000;
      p->report_json = it->report_json;
      p->registered = it->status == "ok";
      board->addPart(std::move(p));
    }
  }
  // Any error from here on is a fault of the line: logged, the state set, MQTT drained.
  auto fault = [&](const std::string& what) {
    try {
      outputs.event("fault", what);
    } catch (const PartLogError&) {
      // A full part log cannot take the fault either.
    }
    const std::int64_t left = outputs.finish("fault", what, std::min(o.drain_s, 5.0));
    if (left > 0 && !o.quiet) {
      std::fprintf(stderr, "lscan run: %lld parts not yet delivered to MQTT (kept in %s)\n",
                   static_cast<long long>(left), outputs.databasePath().c_str());
    }
  };

  // Calibration: the line's first stage.
  outputs.setState(LineState::kCalibrating);
  LineCalibration calibration;
  try {
    calibration = prepareLineCalibration(config.calibration, scenario, config.twin.seed, o.quiet);
    outputs.event("calibration", calibration.summary);
  } catch (const std::exception& e) {
    try {
      outputs.event("calibration_failed", e.what());
    } catch (const PartLogError&) {
    }
    fault(std::string("calibration: ") + e.what());
    throw;
  }
  outputs.setCalibration(runCalibrationId(config.calibration.file),
                         fileChecksum(config.calibration.file));
  if (!o.quiet) std::cerr << "lscan run: " << calibration.summary << "\n";
  const calib::SensorModel& model = calibration.model;
  if (!model.has_laser_plane || !model.has_hand_eye) {
    throw InputError(config.calibration.file.string(), 0,
                     model.has_laser_plane ? "T_end_cam" : "laser_plane",
                     "a partial sensor model cannot scan");
  }
  // The real cell's devices: the camera is opened now (its size is checked below), the robot
  // stream connects in the background.
  std::unique_ptr<CellSource> device_source;
  if (devices) {
    const auto started_ns = std::chrono::steady_clock::now();
    auto log = [quiet = o.quiet](const std::string& line) {
      if (!quiet) std::cerr << "lscan run: " << line << "\n";
    };
    device_source = makeDeviceCellSource(
        config.camera, config.robot, config.line.stats_interval_s, log,
        [started_ns, duration_s = o.duration_s] {
          return g_stop.load() ||
                 (duration_s > 0 && std::chrono::steady_clock::now() - started_ns >
                                        std::chrono::duration<double>(duration_s));
        });
    const pipeline::FrameSize size = device_source->frames().frameSizeHint();
    checkCameraSize(model.camera, size.width, size.height, config.calibration.file,
                    "the camera (" + config.camera.genicam.id + ")");
  } else if (recording) {
    checkCameraSize(model.camera, recording->info.width, recording->info.height,
                    config.calibration.file, "the recording");
  } else {
    const calib::CameraModel& twin_camera = scenario.camera.model;
    checkCameraSize(model.camera, twin_camera.width, twin_camera.height, config.calibration.file,
                    "the twin");
  }

  const PoseMeasurer measurer(mesh, config.model.string(), measure_options);
  if (!o.quiet) {
    std::cerr << "lscan run: model " << config.model.string() << " prepared in "
              << measurer.preparation_ns() * 1e-6 << " ms\n";
  }

  std::unique_ptr<LiveViewWorker> live_view;
  if (board) {
    board->setCalibrationJson(calibrationJson(config.calibration.file, calibration));
    LiveViewOptions lv;
    lv.rate_hz = config.http.live_rate_hz;
    pipeline::FramePipelineOptions pipeline_options;
    pipeline_options.threads = config.line.threads;
    live_view = std::make_unique<LiveViewWorker>(model, pipeline_options, measurer.model(),
                                                 *board, lv);
  }

  LineOutput out(o.out);
  std::unique_ptr<LineOutput> truth;
  if (!o.truth_out.empty()) truth = std::make_unique<LineOutput>(o.truth_out);

  CellPacing pacing;
  pacing.as_fast_as_possible = o.as_fast_as_possible;
  pacing.buffer_frames = config.line.buffer_frames;
  pacing.overflow = config.line.overflow;
  LineRunOptions run;
  run.line = config.line;
  run.support = measure_options.support;
  run.covariance.enabled = true;
  run.covariance.measurement = measure_options;
  run.covariance.calibration_sigmas = calibrationSigmas(config.calibration.file);
  run.covariance.robot = robot_noise;
  run.pipeline.threads = config.line.threads;
  run.duration_s = o.duration_s;
  run.stop_requested = &g_stop;
  run.quiet = o.quiet;
  run.on_part = [&](const PartReport& report) {
    outputs.partDone(report);  // the part log first: the source of truth (throws when full)
    out.write(partReportJson(report));
    if (truth && cell) truth->write(sim::livePartTruthJson(cell->part(report.part)));
  };
  if (!o.keep_clouds.empty()) {
    run.keep_cloud = [&](const PartReport& report, const pipeline::PointCloud& part_cloud) {
      const std::filesystem::path file =
          std::filesystem::path(o.keep_clouds) /
          ("run" + std::to_string(outputs.run()) + "_part" + std::to_string(report.part) + ".ply");
      pipeline::writePointCloud(file, part_cloud, pipeline::CloudFormat::kPly);
      return file.string();
    };
  }
  PlcCommands plc(outputs, config, scenario, o.quiet, board.get(), page_calibration);
  run.before_part = [&](std::int32_t part) {
    PartDecision decision = plc.beforePart(part);
    // Scanned: its sweep_start (found interrupted at the next start if the line is killed).
    if (decision.scan && !decision.model) outputs.sweepStarted(part);
    return decision;
  };
  std::unique_ptr<CellSource> source;
  // The page's counters: refreshed at most twice a second from the line's thread.
  LineCounters counters;
  std::atomic<long> board_parts{0}, board_parts_ok{0};
  std::int64_t counters_due_ns = 0, counters_last_ns = 0;
  long counters_last_frames = 0;
  if (board) {
    run.on_part_cloud = [&](const PartReport& report, const pipeline::PointCloud& cloud) {
      ++board_parts;  // on the part's completion thread: the line's thread reads them
      if (report.pose.registered) ++board_parts_ok;
      AboveSupport keep;
      keep.enabled = report.pose.support.found;
      keep.normal_base = report.pose.support.normal_base;
      keep.offset_mm = report.pose.support.offset_mm;
      keep.min_height_mm = measure_options.support.keep_above_mm;
      live_view->offerPart(report.part, partReportJson(report), report.pose.registered,
                           report.pose.T_base_object, cloud.points_base_mm, keep);
    };
    run.on_frame = [&](const pipeline::Frame& frame) {
      ++counters.frames;
      live_view->offerFrame(frame.image, frame.t_ns);
      const std::int64_t now = std::chrono::duration_cast<std::chrono::nanoseconds>(
                                   std::chrono::steady_clock::now().time_since_epoch())
                                   .count();
      if (now < counters_due_ns) return;
      if (counters_last_ns > 0) {
        counters.frames_per_s = static_cast<double>(counters.frames - counters_last_frames) /
                                (static_cast<double>(now - counters_last_ns) * 1e-9);
      }
      counters_last_ns = now;
      counters_last_frames = counters.frames;
      counters_due_ns = now + 500'000'000;
      counters.frames_dropped = source ? source->framesDropped() : 0;
      counters.parts = board_parts.load();
      counters.parts_ok = board_parts_ok.load();
      board->setCounters(counters);
    };
  }

  g_stop.store(false);
  struct sigaction action {};
  action.sa_handler = onStopSignal;
  sigemptyset(&action.sa_mask);
  sigaction(SIGINT, &action, nullptr);
  sigaction(SIGTERM, &action, nullptr);

  std::unique_ptr<calib::ScanRecordingWriter> recorder;
  if (!o.record.empty()) {
    calib::SequenceInfo info;
    info.width = model.camera.width;
    info.height = model.camera.height;
    info.frame_rate_hz = recording ? recording->info.frame_rate_hz
                         : devices ? config.camera.genicam.frame_rate_hz
                                   : scenario.scan.frame_rate_hz;
    // A device cell's robot samples are on the host's steady clock already (offset 0).
    info.robot_clock_offset_ns = recording ? recording->info.robot_clock_offset_ns
                                 : devices ? 0
                                           : cell->robotClockOffsetNs();
    info.robot_scan_id = true;
    recorder = std::make_unique<calib::ScanRecordingWriter>(o.record, info);
    run.recorder = recorder.get();
  }
  source = devices     ? std::move(device_source)
           : recording ? makeRecordingCellSource(*recording, pacing)
                       : makeTwinCellSource(*cell, pacing);
  outputs.setState(LineState::kRunning);
  if (board) board->setState("running");
  LineRunSummary s;
  try {
    s = runLine(*source, model, measurer, run);
  } catch (const PartLogError& e) {
    source.reset();
    const std::string what = std::string(e.what()) + (e.full() ? " (the disk or the part log's "
                                                                 "size cap is full)"
                                                               : "");
    if (board) board->setState("fault", what);
    fault(what);
    throw std::runtime_error("the line stopped: " + what);
  } catch (const std::exception& e) {
    source.reset();
    if (board) board->setState("fault", e.what());
    fault(e.what());
    throw;
  }
  counters.frames_dropped = source->framesDropped();
  source.reset();
  if (board) {
    board->setCounters(counters);
    board->setState("stopped", "stopped by " + s.stopped_by);
  }
  if (recorder) recorder->finish();
  const std::int64_t left = outputs.finish(s.stopped_by, "", o.drain_s);
  if (!o.quiet) {
    std::fprintf(stderr,
                 "lscan run: stopped by %s after %.1f s: %ld frames (%ld dropped), %ld parts "
                 "(%ld ok), latency end of sweep -> pose p50 %.1f ms, p99 %.1f ms, max %.1f ms\n",
                 s.stopped_by.c_str(), s.seconds, s.frames, s.frames_dropped, s.parts, s.parts_ok,
                 s.latency_p50_ms, s.latency_p99_ms, s.latency_max_ms);
    const OutputLatencies l = outputs.latencies();
    std::fprintf(
        stderr,
        "lscan run: pose -> part log commit %s; -> Modbus registers %s; -> MQTT "
        "acknowledged %s\n",
        runPercentilesText(l.database_commit_ms).c_str(),
        config.results.modbus.enabled ? runPercentilesText(l.modbus_ms).c_str() : "off",
        config.results.mqtt.enabled ? runPercentilesText(l.mqtt_acknowledged_ms).c_str() : "off");
    std::fprintf(stderr, "lscan run: outputs: %s\n", outputs.describe().c_str());
    if (left > 0) {
      std::fprintf(stderr,
                   "lscan run: %lld parts not yet delivered to MQTT: kept in the part log, sent "
                   "at the next start\n",
                   static_cast<long long>(left));
    }
  }
}

}  // namespace

void registerRunCommand(CLI::App& app) {
  auto opts = std::make_shared<RunOptions>();
  CLI::App* cmd = app.add_subcommand(
      "run",
      "Run a production line: calibrate first (line.yaml names a sensor model, or asks for the "
      "paper's capture procedure on site, checked against limits), then scan part after part "
      "from the live twin cell (frames at 93 fps and the robot stream at 125 Hz, each on its own "
      "clock, in real time), from a real cell's devices (line.yaml `camera: type: genicam` and `robot: type: rtde | line_tcp | line_udp`: a GenICam camera through Aravis and the robot's pose stream over the network, both mapped onto the host's clock) or from a recording (--source). Frames are cut into one scan per part "
      "by the robot's scan signal; each part's cloud is registered to the CAD model. One JSON "
      "line per finished part on stdout (or --out): part, time span, T_base_object (4x4, mm), "
      "Z-Y-X Euler angles (deg), fitness, RMSE, status (ok / not_registered with the reason) and "
      "the latency from the end of the sweep to the pose. Every part goes first into the part "
      "log (SQLite, line.yaml results.database; lscan results reads it), then, when enabled, to "
      "MQTT (lscan/<cell_id>/part, /status, /stats; a broker that is down gets the backlog when "
      "it is back) and to a Modbus TCP server for the PLC (registers with the last part; coils "
      "to pause, resume, calibrate on site between parts): docs/formats.md. Statistics every "
      "stats_interval_s on stderr. SIGINT / SIGTERM finish the current part, flush and exit 0; "
      "a part log that cannot take a part (a full disk) stops the line with exit 1.\n"
      "Example: lscan run --config config/line.yaml --duration-s 60");
  cmd->add_option("--config", opts->config, "line.yaml (see config/line.yaml)")->required();
  cmd->add_option("--source", opts->source,
                  "a scan recording with the scan_id column, instead of the live twin");
  cmd->add_flag("--as-fast-as-possible", opts->as_fast_as_possible,
                "do not pace the streams in real time (the camera then waits instead of "
                "dropping frames)");
  cmd->add_option("--out", opts->out, "JSON lines file (default: stdout), flushed per line");
  cmd->add_option("--duration-s", opts->duration_s,
                  "stop after this many seconds, finishing the current part (0: run on)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--truth-out", opts->truth_out,
                  "live twin only: write the true pose of every finished part here (JSON lines, "
                  "for tests)");
  cmd->add_option("--record", opts->record,
                  "write the frames of every sweep and the robot stream with its scan signal to "
                  "this new directory, as a scan recording that --source replays");
  cmd->add_option("--keep-clouds", opts->keep_clouds,
                  "write every part's cloud (base frame, mm) to this directory as "
                  "run<R>_part<N>.ply; its path goes into the part log");
  cmd->add_option("--drain-s", opts->drain_s,
                  "at the end, wait up to this long for MQTT to acknowledge the parts logged "
                  "(those left go at the next start)")
      ->check(CLI::NonNegativeNumber);
  cmd->add_option("--http-port", opts->http_port,
                  "serve the line's web page and JSON API on this port (0: any free port; the "
                  "address is printed at start), whatever line.yaml's http.enabled says")
      ->check(CLI::Range(0, 65535));
  cmd->add_flag("-q,--quiet", opts->quiet, "no progress or statistics on stderr");
  cmd->callback([opts]() { runLineCommand(*opts); });
}

}  // namespace lscan::apps
