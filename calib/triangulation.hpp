#pragma once
/// Pixel -> 3-D point on the laser plane (the paper's eq. 15, generalised to lens distortion):
/// the pixel is undistorted to a ray r = (x, y, 1) and intersected with n . p = d,
///   p = r * d / (n . r).
/// Rejections, checked in this order: the angle between ray and plane, asin(|n . r| / |r|), below
/// min_ray_plane_angle_rad, a ray parallel to the plane, or a plane through the camera centre
/// (d == 0, seen edge-on) -> kGrazing; z <= min_depth_mm -> kBehindCamera; z > max_depth_mm ->
/// kTooFar. Precondition: the plane is normalised (|n| = 1, d >= 0; see makeLaserPlane).

#include <cstdint>
#include <string_view>

#include <Eigen/Core>

#include "calib/camera_model.hpp"
#include "calib/laser_plane.hpp"

namespace lscan::calib {

/// Why a pixel gave no point. Counted per reason by the pipeline.
enum class TriangulationStatus : std::uint8_t {
  kOk = 0,
  kUndistortFailed,  ///< the pixel's ray could not be computed
  kGrazing,          ///< ray within min_ray_plane_angle_rad of the plane (or parallel to it)
  kBehindCamera,     ///< intersection at z <= min_depth_mm
  kTooFar,           ///< intersection at z > max_depth_mm
};
inline constexpr int kTriangulationStatusCount = 5;
std::string_view toString(TriangulationStatus status);

struct TriangulationOptions {
  double min_ray_plane_angle_rad = 0.0174533;  ///< 1 degree
  double min_depth_mm = 1.0;
  double max_depth_mm = 10000.0;
};

struct Triangulated {
  Eigen::Vector3d p_cam_mm = Eigen::Vector3d::Zero();  ///< valid only when status == kOk
  TriangulationStatus status = TriangulationStatus::kOk;
};

/// Intersects a ray through the camera centre (any length, camera frame) with the plane.
Triangulated intersectRayWithPlane(const Eigen::Vector3d& ray_cam, const LaserPlane& plane,
                                   const TriangulationOptions& options = {});

/// Triangulates one pixel, undistorting exactly (no table).
Triangulated triangulatePixel(const CameraModel& camera, const LaserPlane& plane,
                              const Eigen::Vector2d& uv, const TriangulationOptions& options = {});

}  // namespace lscan::calib
