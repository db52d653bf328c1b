#pragma once
// A synthetic scan with known truth: a camera with the paper's intrinsics (binned 2x2 by default)
// and the twin's distortion, the paper's laser plane, a rigid T_end_cam, a robot moving linearly
// over a flat, tilted surface in the base frame. Each frame's stripe is rendered analytically:
// the laser plane meets the surface in a 3-D line, points of it are projected (calib::project),
// and every column gets a Gaussian cross-section (sigma 1.5 px) at the projected row.
// Written with ScanRecordingWriter; nothing of the pipeline is used to make it.

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <vector>

#include "calib/image.hpp"
#include "calib/scan_recording.hpp"
#include "calib/sensor_model.hpp"
#include "support/temp_dir.hpp"  // freshTempDir, used with the scans by the tests

namespace lscan::test {

struct SyntheticScanSpec {
  int binning = 2;  ///< 1: the paper's 1280 x 1024 camera; 2: 640 x 512
  int frame_count = 100;
  std::int64_t first_frame_ns = 1'000'000'000;
  std::int64_t frame_period_ns = 10'000'000;        ///< 100 Hz
  std::int64_t robot_period_ns = 8'000'000;         ///< 125 Hz
  std::int64_t robot_start_cam_ns = 1'055'000'000;  ///< first robot sample, camera clock
  std::int64_t robot_end_cam_ns = 1'935'000'000;    ///< no sample after this
  std::int64_t gap_begin_cam_ns = 1'400'000'000;    ///< no samples strictly inside (begin, end)
  std::int64_t gap_end_cam_ns = 1'460'000'000;
  std::int64_t robot_clock_offset_ns = 3'000'000;
  double speed_mm_per_s = 200.0;  ///< along base y
};

struct SyntheticScan {
  calib::SensorModel model;
  Eigen::Vector3d surface_normal_base;  ///< unit; surface: n . p = d
  double surface_distance_mm = 0.0;
  std::vector<std::int64_t> frame_t_ns;
  std::vector<calib::RobotSample> robot;  ///< robot clock
  std::int64_t robot_clock_offset_ns = 0;
};

/// T_base_cam at a camera-clock time (the truth the robot stream is made from).
Eigen::Isometry3d trueBaseCam(const SyntheticScanSpec& spec, std::int64_t t_cam_ns);

/// Renders one frame into `image` (sized to the camera).
void renderStripe(const SyntheticScan& scan, const Eigen::Isometry3d& T_base_cam, GrayImage& image);

/// Writes the recording into `directory` (created) and returns the truth.
SyntheticScan writeSyntheticScan(const std::filesystem::path& directory,
                                 const SyntheticScanSpec& spec = {});

}  // namespace lscan::test
