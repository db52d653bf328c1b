#include "pipeline/triangulate_profile.hpp"

#include <cassert>
#include <cmath>

namespace lscan::pipeline {

void ProfilePoints::reserve(int capacity) {
  if (capacity > this->capacity()) {
    points_mm.resize(capacity);
    line.resize(capacity);
  }
}

namespace {

// |n . r| < sin(a) |r|, from the squares when they are clearly apart (no square root: the usual
// case), else exactly as written. Both squares carry a few ulp of rounding, far below the margin,
// so the verdict is always the exact one.
bool grazes(double n_dot_r, const Eigen::Vector3d& ray, double sin_a) {
  const double lhs = n_dot_r * n_dot_r;
  const double rhs = sin_a * sin_a * ray.squaredNorm();
  if (lhs > rhs * (1.0 + 1e-9)) return false;
  if (lhs < rhs * (1.0 - 1e-9)) return true;
  return std::abs(n_dot_r) < sin_a * ray.norm();
}

}  // namespace

ProfileTriangulationStats triangulateProfile(const StripeProfile& profile,
                                             const calib::RayTable& rays,
                                             const calib::LaserPlane& plane, ProfilePoints& out,
                                             const calib::TriangulationOptions& options) {
  assert(out.capacity() >= profile.line_count);
  ProfileTriangulationStats stats;
  out.count = 0;
  const double u_max = rays.width() - 1, v_max = rays.height() - 1;
  // calib::intersectRayWithPlane for the table's rays r = (x, y, 1), with the angle test
  // asin(|n . r| / |r|) < a written as |n . r| < sin(a) |r| (a <= pi / 2; beyond, every ray
  // grazes): the same verdicts and the same bits of p = r d / (n . r), without an asin per point.
  const Eigen::Vector3d& n = plane.normal_cam;
  const double d = plane.distance_mm;
  const double min_angle = options.min_ray_plane_angle_rad;
  const bool all_grazing = !(d > 0.0) || min_angle > 0.5 * M_PI;
  const double sin_min_angle = std::sin(min_angle);
  // Per column, u is a whole pixel column: the table interpolates along v only (same bits).
  const bool in_column = profile.axis == ScanAxis::kPerColumn && rays.complete();
  for (int l = 0; l < profile.line_count; ++l) {
    const int i = profile.index(l);
    if (!profile.valid(i)) continue;
    ++stats.input;
    const Eigen::Vector2d uv = profile.pixel(i);
    if (!(uv.x() >= 0.0 && uv.x() <= u_max && uv.y() >= 0.0 && uv.y() <= v_max)) {
      ++stats.outside_table;
      continue;
    }
    const Eigen::Vector2d xy = in_column ? rays.interpolateInColumn(l, uv.y())
                                         : rays.interpolate(uv.x(), uv.y());
    using calib::TriangulationStatus;
    TriangulationStatus status = TriangulationStatus::kOk;
    const Eigen::Vector3d ray(xy.x(), xy.y(), 1.0);
    const double n_dot_r = n.dot(ray);
    Eigen::Vector3d p = Eigen::Vector3d::Zero();
    if (!xy.allFinite()) {
      status = TriangulationStatus::kUndistortFailed;
    } else if (all_grazing || n_dot_r == 0.0 || grazes(n_dot_r, ray, sin_min_angle)) {
      status = TriangulationStatus::kGrazing;
    } else {
      p = ray * (d / n_dot_r);  // eq. (15)
      if (!(p.z() > options.min_depth_mm)) {
        status = TriangulationStatus::kBehindCamera;
      } else if (p.z() > options.max_depth_mm) {
        status = TriangulationStatus::kTooFar;
      }
    }
    ++stats.by_status[static_cast<int>(status)];
    if (status != TriangulationStatus::kOk) continue;
    out.points_mm[out.count] = p;
    out.line[out.count] = l;
    ++out.count;
  }
  return stats;
}

void transformPoints(const Eigen::Isometry3d& T_base_cam, ProfilePoints& points) {
  for (int i = 0; i < points.count; ++i) points.points_mm[i] = T_base_cam * points.points_mm[i];
}

}  // namespace lscan::pipeline
