#include "calib/triangulation.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <optional>

namespace lscan::calib {

std::string_view toString(TriangulationStatus status) {
  switch (status) {
    case TriangulationStatus::kOk:
      return "ok";
    case TriangulationStatus::kUndistortFailed:
      return "undistort_failed";
    case TriangulationStatus::kGrazing:
      return "grazing";
    case TriangulationStatus::kBehindCamera:
      return "behind_camera";
    case TriangulationStatus::kTooFar:
      return "too_far";
  }
  return "unknown";
}

Triangulated intersectRayWithPlane(const Eigen::Vector3d& ray_cam, const LaserPlane& plane,
                                   const TriangulationOptions& options) {
  assert(std::abs(plane.normal_cam.norm() - 1.0) < 1e-9 && plane.distance_mm >= 0.0);
  Triangulated result;
  const double ray_norm = ray_cam.norm();
  const double n_dot_r = plane.normal_cam.dot(ray_cam);
  // Angle between ray and plane: asin(|n . r| / |r|). A plane through the camera centre (d == 0)
  // is seen edge-on: every ray lies in it or meets it only at the centre.
  if (!std::isfinite(ray_norm) || !(ray_norm > 0.0) || !std::isfinite(n_dot_r) || n_dot_r == 0.0 ||
      !(plane.distance_mm > 0.0) ||
      std::asin(std::min(1.0, std::abs(n_dot_r) / ray_norm)) < options.min_ray_plane_angle_rad) {
    result.status = TriangulationStatus::kGrazing;
    return result;
  }
  // Eq. (15) of the paper in normalised form: p = r d / (n . r).
  const Eigen::Vector3d p = ray_cam * (plane.distance_mm / n_dot_r);
  if (!(p.z() > options.min_depth_mm)) {
    result.status = TriangulationStatus::kBehindCamera;
  } else if (p.z() > options.max_depth_mm) {
    result.status = TriangulationStatus::kTooFar;
  } else {
    result.p_cam_mm = p;
  }
  return result;
}

Triangulated triangulatePixel(const CameraModel& camera, const LaserPlane& plane,
                              const Eigen::Vector2d& uv, const TriangulationOptions& options) {
  const std::optional<Eigen::Vector3d> ray = unprojectRay(camera, uv);
  if (!ray) {
    Triangulated result;
    result.status = TriangulationStatus::kUndistortFailed;
    return result;
  }
  return intersectRayWithPlane(*ray, plane, options);
}

}  // namespace lscan::calib
