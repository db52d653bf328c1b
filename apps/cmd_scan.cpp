// `lscan scan SEQ --calib calib.yaml --out cloud.pcd|cloud.ply [--config pipeline.yaml]`: turns a
// scan recording into a point cloud in the robot base frame with the frame pipeline
// (pipeline/frame_pipeline.hpp) and the cloud filters (pipeline/cloud_filter.hpp), and prints
// what became of every frame and point.
#include <CLI/CLI.hpp>
#include <array>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "apps/cli_common.hpp"
#include "apps/config/pipeline_config.hpp"
#include "apps/scan_to_cloud.hpp"
#include "calib/input_error.hpp"
#include "calib/scan_recording.hpp"
#include "calib/sensor_model_io.hpp"
#include "pipeline/cloud_filter.hpp"
#include "pipeline/frame_pipeline.hpp"
#include "pipeline/point_cloud.hpp"

namespace lscan::apps {
namespace {

namespace fs = std::filesystem;

struct ScanOptions {
  std::string sequence;
  std::string calib;
  std::string out;
  std::string config;
  int threads = 0;
  int frames_in_flight = 0;
  bool serial = false;
  bool json = false;
  bool quiet = false;
  // Whether the flags were given (they override the configuration file).
  bool threads_given = false;
  bool frames_in_flight_given = false;
};

KeyValueSummary summarise(const pipeline::FramePipelineStats& st,
                          const pipeline::CloudFilterStats& cf, const std::string& out,
                          std::size_t cloud_points) {
  using pipeline::PoseQueryStatus;
  const auto rejected = [&](PoseQueryStatus r) { return st.frames_rejected[static_cast<int>(r)]; };
  KeyValueSummary s;
  s.add("frames", st.frames);
  s.add("frames_used", st.frames_used);
  s.add("frames_rejected", st.framesRejected());
  s.add("frames_rejected.before_robot_start", rejected(PoseQueryStatus::kBeforeStart));
  s.add("frames_rejected.after_robot_end", rejected(PoseQueryStatus::kAfterEnd));
  s.add("frames_rejected.in_robot_gap", rejected(PoseQueryStatus::kInGap));
  s.add("frames_rejected.empty_robot_stream", rejected(PoseQueryStatus::kEmptyStream));
  s.add("points", static_cast<long>(cloud_points));
  s.add("lines", st.lines);
  s.add("points_rejected.no_peak", st.no_peak);
  s.add("points_rejected.refine_failed", st.refine_failed);
  s.add("points_rejected.low_intensity", st.low_intensity);
  s.add("points_rejected.saturated", st.saturated);
  s.add("points_rejected.bad_width", st.bad_width);
  s.add("points_rejected.discontinuous", st.discontinuous);
  s.add("points_rejected.isolated", st.isolated);
  s.add("points_rejected.outside_ray_table", st.outside_table);
  using calib::TriangulationStatus;
  const std::array<std::pair<const char*, TriangulationStatus>, 4> tri = {{
      {"points_rejected.undistort_failed", TriangulationStatus::kUndistortFailed},
      {"points_rejected.grazing", TriangulationStatus::kGrazing},
      {"points_rejected.behind_camera", TriangulationStatus::kBehindCamera},
      {"points_rejected.too_far", TriangulationStatus::kTooFar},
  }};
  for (const auto& [key, status] : tri) s.add(key, st.triangulation[static_cast<int>(status)]);
  s.add("points_rescued", st.rescued);
  s.add("points_before_cloud_filter", cf.input);
  s.add("points_rejected.cloud_outlier", cf.outliers);
  s.add("points_merged.voxel", cf.merged);
  s.add("cloud_filter_ms.outlier", cf.outlier_ns * 1e-6);
  s.add("cloud_filter_ms.voxel", cf.voxel_ns * 1e-6);
  s.add("threads", st.threads);
  s.add("frames_in_flight", st.tokens);
  s.add("seconds", st.wall_ns * 1e-9);
  s.add("frames_per_s", st.framesPerSecond());
  s.add("latency_p50_ms", st.latency_p50_ns * 1e-6);
  s.add("latency_p99_ms", st.latency_p99_ns * 1e-6);
  s.add("latency_max_ms", st.latency_max_ns * 1e-6);
  s.add("stage_ms.source", st.times.source_ns * 1e-6);
  s.add("stage_ms.pose", st.times.pose_ns * 1e-6);
  s.add("stage_ms.extract", st.times.extract_ns * 1e-6);
  s.add("stage_ms.filter", st.times.filter_ns * 1e-6);
  s.add("stage_ms.triangulate", st.times.triangulate_ns * 1e-6);
  s.add("stage_ms.transform", st.times.transform_ns * 1e-6);
  s.add("stage_ms.append", st.times.append_ns * 1e-6);
  s.add("output", out);
  return s;
}

void runScan(const ScanOptions& o) {
  // Usage errors before any work.
  const std::optional<pipeline::CloudFormat> format = pipeline::cloudFormatFromPath(o.out);
  if (!format) {
    throw InputError(o.out, 0, "--out", "unknown cloud file extension (use .pcd or .ply)");
  }
  const fs::path out_dir = fs::path(o.out).parent_path();
  if (!out_dir.empty() && !fs::is_directory(out_dir)) {
    throw InputError(o.out, 0, "--out", "the output's directory does not exist");
  }
  const PipelineConfig config = o.config.empty() ? PipelineConfig{} : readPipelineConfig(o.config);
  calib::SensorModelRequirement require;
  require.eye_to_hand = true;  // a fixed sensor: the cloud in the flange frame of the part
  const calib::LoadedSensorModel model = calib::readSensorModel(o.calib, require);
  const calib::ScanRecording recording = calib::readScanRecording(o.sequence);

  ScanToCloudOptions options;
  options.pipeline = config.frame;
  if (o.serial) options.pipeline.execution = pipeline::Execution::kSerial;
  if (o.threads_given) options.pipeline.threads = o.threads;
  if (o.frames_in_flight_given) options.pipeline.max_frames_in_flight = o.frames_in_flight;
  options.cloud_filter = config.cloud_filter;
  options.show_progress = !(o.quiet || o.json);
  const ScanToCloudResult result = scanToCloud(model, o.calib, recording, options);
  const pipeline::PointCloud& cloud = result.cloud;

  pipeline::writePointCloud(o.out, cloud, *format);
  summarise(result.stats, result.cloud_filter, o.out, cloud.size()).print(o.json);
  if (cloud.empty() && !o.json) {
    std::cerr << "lscan scan: warning: the cloud is empty (see the rejection counts)\n";
  }
}

}  // namespace

void registerScanCommand(CLI::App& app) {
  auto opts = std::make_shared<ScanOptions>();
  CLI::App* cmd = app.add_subcommand(
      "scan",
      "Turn a scan recording (sequence.yaml, frames, robot.csv) into a point cloud in the robot "
      "base frame with a calibrated sensor model: stripe extraction, filtering, triangulation, "
      "robot pose at each frame's time (never extrapolated), then the cloud filters (outlier "
      "removal, optional voxel downsampling). Settings from --config (config/pipeline.yaml; "
      "defaults without it; --threads, --frames-in-flight and --serial override it). Writes "
      "binary PCD or PLY (by the extension of --out) and prints counts of frames and points "
      "rejected by reason, throughput, latency and the cloud filter's time. With a sensor model "
      "of a fixed sensor (mount: eye_to_hand) the robot carries the part: the robot stream is "
      "the flange holding it, and the cloud is in that flange frame (p_end = T_base_end(t)^-1 * "
      "T_base_cam * p_cam; docs/conventions.md).");
  cmd->add_option("sequence", opts->sequence, "scan recording directory")->required();
  cmd->add_option("--calib", opts->calib, "sensor model YAML (lscan calibrate's output)")
      ->required();
  cmd->add_option("--out", opts->out, "output cloud, .pcd or .ply (written atomically)")
      ->required();
  cmd->add_option("--config", opts->config,
                  "pipeline configuration YAML (config/pipeline.yaml; `lscan config show`)");
  CLI::Option* threads =
      cmd->add_option("--threads", opts->threads, "worker threads (0: all cores)")
          ->check(CLI::NonNegativeNumber)
          ->capture_default_str();
  CLI::Option* in_flight = cmd->add_option("--frames-in-flight", opts->frames_in_flight,
                                           "frames processed at once at most (0: 2 x threads)")
                               ->check(CLI::NonNegativeNumber)
                               ->capture_default_str();
  cmd->add_flag("--serial", opts->serial, "run the serial reference path (no threads)");
  cmd->add_flag("--json", opts->json, "print the summary as one JSON object");
  cmd->add_flag("-q,--quiet", opts->quiet, "no progress bar");
  cmd->callback([opts, threads, in_flight]() {
    opts->threads_given = threads->count() > 0;
    opts->frames_in_flight_given = in_flight->count() > 0;
    runScan(*opts);
  });
}

}  // namespace lscan::apps
