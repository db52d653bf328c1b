#pragma once
/// The scan's point cloud: points in the robot base frame (mm), each with the frame it came from,
/// its image line (column per-column scans, row per-row) and its stripe quality (peak intensity,
/// FWHM width). Struct of arrays, appended to in frame order by the frame pipeline.
///
/// Files (docs/formats.md, "Point cloud"): one record per point with the fields
///   x y z (float32, mm, base frame), frame (uint32), line (uint16), intensity (uint8),
///   width (float32, px)
/// as binary PCD v0.7 (the header written here; PCL's loadPCDFile reads it) or binary
/// little-endian PLY 1.0. Both are written atomically: a temporary file beside the target, then
/// rename, so a failed write never leaves a partial file under the target's name.

#include <Eigen/Core>
#include <cstdint>
#include <filesystem>
#include <optional>
#include <vector>

namespace lscan::pipeline {

struct PointCloud {
  std::vector<Eigen::Vector3d> points_base_mm;
  std::vector<std::uint32_t> frame;     ///< frame index in the recording
  std::vector<std::uint16_t> line;      ///< image column (or row) of the stripe point
  std::vector<std::uint8_t> intensity;  ///< peak intensity of the stripe point
  std::vector<float> width_px;          ///< FWHM of the stripe point

  std::size_t size() const { return points_base_mm.size(); }
  bool empty() const { return points_base_mm.empty(); }
  void reserve(std::size_t n);
  /// reserve(n) with every page of the arrays mapped now (calib/resident.hpp), so that appending
  /// up to n points takes no page fault. Clears the cloud.
  void reserveResident(std::size_t n);
  void clear();
};

enum class CloudFormat : std::uint8_t { kPcd, kPly };

/// The format named by a file's extension (.pcd or .ply, case-insensitive); nullopt otherwise.
std::optional<CloudFormat> cloudFormatFromPath(const std::filesystem::path& path);

/// Writes `cloud` as binary PCD v0.7 or binary little-endian PLY, atomically.
/// Throws InputError naming the file when it cannot be written.
void writePointCloud(const std::filesystem::path& path, const PointCloud& cloud,
                     CloudFormat format);

}  // namespace lscan::pipeline
