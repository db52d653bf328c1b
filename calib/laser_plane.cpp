#include "calib/laser_plane.hpp"

#include <cassert>
#include <cmath>

#include <Eigen/Geometry>

namespace lscan::calib {

std::optional<LaserPlane> makeLaserPlane(const Eigen::Vector3d& normal, double distance_mm) {
  const double norm = normal.norm();
  if (!std::isfinite(norm) || !(norm > 0.0) || !std::isfinite(distance_mm)) return std::nullopt;
  LaserPlane plane{normal / norm, distance_mm / norm};
  if (plane.distance_mm < 0.0) {
    plane.normal_cam = -plane.normal_cam;
    plane.distance_mm = -plane.distance_mm;
  }
  return plane;
}

LaserPlane planeFromPaperForm(const PaperPlane& paper) {
  // Eq. (11): z = l1 x + l2 y + l3  <=>  (-l1, -l2, 1) . p = l3.
  const std::optional<LaserPlane> plane =
      makeLaserPlane(Eigen::Vector3d(-paper.l1, -paper.l2, 1.0), paper.l3_mm);
  assert(plane.has_value() && "planeFromPaperForm: parameters must be finite");
  return plane.value_or(LaserPlane{});
}

std::optional<PaperPlane> paperFormFromPlane(const LaserPlane& plane, double min_abs_normal_z) {
  const Eigen::Vector3d& n = plane.normal_cam;
  if (!(std::abs(n.z()) >= min_abs_normal_z) || !(std::abs(n.z()) > 0.0)) return std::nullopt;
  // n . p = d  <=>  z = (-nx / nz) x + (-ny / nz) y + d / nz.
  return PaperPlane{-n.x() / n.z(), -n.y() / n.z(), plane.distance_mm / n.z()};
}

double signedDistanceMm(const LaserPlane& plane, const Eigen::Vector3d& p_cam_mm) {
  return plane.normal_cam.dot(p_cam_mm) - plane.distance_mm;
}

double angleBetweenRad(const LaserPlane& a, const LaserPlane& b) {
  // atan2(|a x b|, |a . b|) stays accurate near 0 and pi/2, unlike acos.
  const Eigen::Vector3d& na = a.normal_cam;
  const Eigen::Vector3d& nb = b.normal_cam;
  return std::atan2(na.cross(nb).norm(), std::abs(na.dot(nb)));
}

}  // namespace lscan::calib
