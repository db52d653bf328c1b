#pragma once
/// A scan recording through the frame pipeline and the cloud filters to a point cloud in the robot
/// base frame: what `lscan scan` does before it writes the file, shared with `lscan pose` (and
/// any command that scans).

#include <Eigen/Core>
#include <filesystem>

#include "calib/scan_recording.hpp"
#include "calib/sensor_model_io.hpp"
#include "pipeline/cloud_filter.hpp"
#include "pipeline/frame_pipeline.hpp"
#include "pipeline/point_cloud.hpp"

namespace lscan::apps {

struct ScanToCloudOptions {
  pipeline::FramePipelineOptions pipeline;  ///< PipelineConfig::frame
  pipeline::CloudFilterOptions cloud_filter;  ///< PipelineConfig::cloud_filter (its `threads`
                                              ///< is set from `pipeline`: 1 when serial)
  bool show_progress = true;  ///< a ProgressBar labelled "scan" on stderr
};

struct ScanToCloudResult {
  pipeline::PointCloud cloud;  ///< base frame, mm (eye_to_hand: the flange frame carrying the part)
  pipeline::FramePipelineStats stats;
  pipeline::CloudFilterStats cloud_filter;
  /// Mean camera position over the robot stream (the cloud's frame, mm): where the sensor looked
  /// from.
  Eigen::Vector3d mean_camera_base_mm = Eigen::Vector3d::Zero();
};

/// Runs `recording` through the frame pipeline with `model`, then filters the cloud. Throws InputError naming
/// `calib_path` when the model's camera size differs from the recording's frames.
ScanToCloudResult scanToCloud(const calib::LoadedSensorModel& model,
                              const std::filesystem::path& calib_path,
                              const calib::ScanRecording& recording,
                              const ScanToCloudOptions& options = {});

}  // namespace lscan::apps
