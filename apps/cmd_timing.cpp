// `lscan timing SEQ --calib C [--model M.stl] [--json] [--write]`: estimates the robot-camera
// clock offset (sequence.yaml's robot_clock_offset_ns) of a scan recording from its own data
// (pipeline/clock_offset.hpp), and with --write stores it in sequence.yaml, the old value kept in
// a comment.
#include <CLI/CLI.hpp>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <sstream>
#include <string>
#include <vector>

#include "apps/cli_common.hpp"
#include "apps/config/pipeline_config.hpp"
#include "apps/scan_to_cloud.hpp"
#include "calib/detail/file_io.hpp"
#include "calib/input_error.hpp"
#include "calib/scan_recording.hpp"
#include "calib/sensor_model_io.hpp"
#include "pipeline/clock_offset.hpp"
#include "pipeline/pose_interpolation.hpp"

namespace lscan::apps {
namespace {

namespace fs = std::filesystem;

/// Below this spread of the speed ((p95 - p5) / median) a single sweep is taken as constant-speed.
constexpr double kMinSpeedVariation = 0.1;

struct TimingOptions {
  std::string sequence;
  std::string calib;
  std::string model;
  std::string pipeline_config;
  bool json = false;
  bool write = false;
  bool quiet = false;
  double robot_drift_mm = 0.0;
  double robot_drift_period_s = 0.0;
};

/// sequence.yaml's text with robot_clock_offset_ns set to `offset_ns` and the line it replaces
/// kept as a comment above it. Throws InputError when the key is not a top-level line.
std::string withClockOffset(const std::string& text, const std::string& file,
                            std::int64_t offset_ns, const std::string& note) {
  std::istringstream in(text);
  std::ostringstream out;
  std::string line;
  bool replaced = false;
  while (std::getline(in, line)) {
    if (!replaced && line.rfind("robot_clock_offset_ns:", 0) == 0) {
      std::string old = line.substr(std::string("robot_clock_offset_ns:").size());
      const auto a = old.find_first_not_of(" \t");
      old = a == std::string::npos ? "" : old.substr(a);
      out << "# robot_clock_offset_ns before lscan timing: " << old << "\n";
      out << "# " << note << "\n";
      out << "robot_clock_offset_ns: " << offset_ns << "\n";
      replaced = true;
      continue;
    }
    out << line << "\n";
  }
  if (!replaced) {
    throw InputError(file, 0, "robot_clock_offset_ns",
                     "no top-level 'robot_clock_offset_ns:' line to replace");
  }
  return out.str();
}

void runTiming(const TimingOptions& o) {
  const fs::path dir(o.sequence);
  const calib::LoadedSensorModel sensor = calib::readSensorModel(o.calib);
  const calib::ScanRecording recording = calib::readScanRecording(dir);
  const PipelineConfig pipeline_config =
      o.pipeline_config.empty() ? PipelineConfig{} : readPipelineConfig(o.pipeline_config);
  const std::string robot_csv = (dir / "robot.csv").string();
  const pipeline::SweepReversal reversal = pipeline::findSweepReversal(recording.robot);
  const pipeline::SpeedProfile speed = pipeline::measureSpeedProfile(recording.robot);
  if (!reversal.found) {
    if (o.model.empty()) {
      throw InputError(robot_csv, 0, "",
                       reversal.reason +
                           "; lscan timing needs a back-and-forth sweep, or a single sweep with "
                           "changing speed and the part's CAD model (--model)");
    }
    if (speed.relative_variation < kMinSpeedVariation) {
      throw InputError(
          robot_csv, 0, "",
          "the sweep's speed is constant (" + formatFixed(speed.min_mm_s, 1) + " to " +
              formatFixed(speed.max_mm_s, 1) + " mm/s, 5th to 95th percentile): against a model "
              "a clock offset cannot be told from a shift of the part along the motion, so it is "
              "not observable; record a back-and-forth sweep or one with changing speed");
    }
    throw InputError(robot_csv, 0, "",
                     "a single sweep with changing speed against a model is not supported by this "
                     "version of lscan timing; record a back-and-forth sweep");
  }
  ScanToCloudOptions scan;
  scan.pipeline = pipeline_config.frame;
  scan.cloud_filter = pipeline_config.cloud_filter;
  scan.cloud_filter.outlier = pipeline::OutlierFilter::kNone;  // the robust weights decide
  scan.cloud_filter.voxel_mm = 0.0;  // every point with its own frame
  scan.show_progress = !(o.quiet || o.json);
  const ScanToCloudResult scanned = scanToCloud(sensor, o.calib, recording, scan);
  if (scanned.cloud.empty()) {
    throw InputError(dir.string(), 0, "", "the frame pipeline produced no points (see lscan scan)");
  }
  const pipeline::RobotTrajectory trajectory(
      recording.robot, recording.info.robot_clock_offset_ns, scan.pipeline.pose);
  const pipeline::TimedCameraPoints points = pipeline::cloudToCameraFrame(
      scanned.cloud, recording.frame_t_ns, trajectory, sensor.model.T_end_cam);
  pipeline::ClockOffsetOptions estimator;
  estimator.robot_drift_mm = o.robot_drift_mm;
  estimator.robot_drift_period_s = o.robot_drift_period_s;
  const pipeline::ClockOffsetEstimate e = pipeline::estimateClockOffsetBackAndForth(
      points, recording.robot, sensor.model.T_end_cam, recording.info.robot_clock_offset_ns,
      estimator);
  if (!e.valid) throw InputError(dir.string(), 0, "", "no clock offset: " + e.reason);

  const fs::path sequence_yaml = dir / "sequence.yaml";
  if (o.write) {
    char note[256];
    std::snprintf(note, sizeof(note),
                  "robot_clock_offset_ns from lscan timing (back and forth): %.3f ms +- %.3f ms "
                  "(1-sigma)",
                  static_cast<double>(e.offset_ns) * 1e-6, e.sigma_ns * 1e-6);
    const std::string text =
        withClockOffset(calib::detail::readWholeFile(sequence_yaml), sequence_yaml.string(),
                        e.offset_ns, note);
    calib::detail::writeFileAtomically(sequence_yaml, text);
  }
  KeyValueSummary s;
  s.add("method", "back_and_forth");
  s.add("offset_ns", static_cast<long long>(e.offset_ns));
  s.add("offset_ms", static_cast<double>(e.offset_ns) * 1e-6);
  s.add("sigma_ms", e.sigma_ns * 1e-6);
  s.add("sigma_noise_ms", e.sigma_noise_ns * 1e-6);
  s.add("sigma_drift_ms", e.sigma_drift_ns * 1e-6);
  s.add("robot_drift_mm", o.robot_drift_mm);
  s.add("robot_drift_period_s", o.robot_drift_period_s);
  s.add("sigma_independent_ms", e.sigma_independent_ns * 1e-6);
  s.add("recorded_offset_ms", static_cast<double>(e.initial_offset_ns) * 1e-6);
  s.add("residual_before_mm", e.rms_before_mm);
  s.add("residual_after_mm", e.rms_after_mm);
  s.add("conditioning", e.conditioning);
  s.add("informative_share", e.informative_share);
  s.add("overlap_points", e.overlap_points);
  s.add("used_points", e.used_points);
  s.add("effective_points", e.effective_points);
  s.add("batch_frames", e.batch_frames);
  s.add("batches", e.batches);
  s.add("forward_frames", e.forward_frames);
  s.add("back_frames", e.back_frames);
  s.add("speed_mm_s", e.speed_mm_s);
  s.add("iterations", e.iterations);
  s.add("written", o.write ? sequence_yaml.string() : std::string());
  s.print(o.json);
}

}  // namespace

void registerTimingCommand(CLI::App& app) {
  auto o = std::make_shared<TimingOptions>();
  CLI::App* cmd = app.add_subcommand(
      "timing",
      "Estimate the robot-camera clock offset of a scan recording from its own data: SEQ's\n"
      "robot_clock_offset_ns (camera clock = robot clock + offset; docs/formats.md). A wrong\n"
      "offset moves every point by speed x error along the motion (at 100 mm/s, 1 ms is 0.1 mm).\n"
      "SEQ must be a back-and-forth sweep over a static scene (lscan simulate scan --sweep\n"
      "back_and_forth): the recording is cut at the reversal, both halves are triangulated, and\n"
      "the offset that makes them agree on their overlap (robust point-to-plane distances on the\n"
      "surfaces that slope along the motion; Gauss-Newton) is the estimate, with a 1-sigma that\n"
      "counts the correlation of the points of one stripe and of neighbouring frames. A single\n"
      "sweep at constant speed is refused, with --model too: the offset cannot be told from a\n"
      "shift of the part. Prints the offset, its 1-sigma, the residual (robust RMS, mm) at the\n"
      "recorded offset and at the estimate, and the conditioning (RMS |n.d| of the overlap's\n"
      "surfaces along the motion: 0 = no information). --write stores the estimate in SEQ's\n"
      "sequence.yaml, the old line kept as a comment (atomically).");
  cmd->add_option("sequence", o->sequence, "scan recording directory")->required();
  cmd->add_option("--calib", o->calib, "sensor model YAML")->required();
  cmd->add_option("--model", o->model,
                  "the part's CAD model (a single sweep with changing speed); not needed for a "
                  "back-and-forth sweep");
  cmd->add_option("--pipeline-config", o->pipeline_config,
                  "pipeline configuration YAML (as `lscan scan --config`)");
  cmd->add_option("--robot-drift-mm", o->robot_drift_mm,
                  "1-sigma per axis of the robot's slowly varying error of the scanned points "
                  "(translation and rotation together), as known for the robot: added to the "
                  "1-sigma (the residuals cannot show it); 0: not counted")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--robot-drift-period-s", o->robot_drift_period_s,
                  "period of that error (s): its correlation between two times dt apart is "
                  "cos(2 pi dt / period), so that the two halves' drifts are correlated as they "
                  "are; 0: independent between the halves")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_flag("--json", o->json, "print one JSON object on stdout");
  cmd->add_flag("--write", o->write,
                "store the estimate in SEQ/sequence.yaml (robot_clock_offset_ns), keeping the old "
                "value in a comment");
  cmd->add_flag("-q,--quiet", o->quiet, "no progress bar");
  cmd->callback([o]() { runTiming(*o); });
}

}  // namespace lscan::apps
