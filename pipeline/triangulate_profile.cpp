#include "pipeline/triangulate_profile.hpp"

#include <cassert>

namespace lscan::pipeline {

void ProfilePoints::reserve(int capacity) {
  if (capacity > this->capacity()) {
    points_mm.resize(capacity);
    line.resize(capacity);
  }
}

ProfileTriangulationStats triangulateProfile(const StripeProfile& profile,
                                             const calib::RayTable& rays,
                                             const calib::LaserPlane& plane, ProfilePoints& out,
                                             const calib::TriangulationOptions& options) {
  assert(out.capacity() >= profile.line_count);
  ProfileTriangulationStats stats;
  out.count = 0;
  const double u_max = rays.width() - 1, v_max = rays.height() - 1;
  for (int l = 0; l < profile.line_count; ++l) {
    const int i = profile.index(l);
    if (!profile.valid(i)) continue;
    ++stats.input;
    const Eigen::Vector2d uv = profile.pixel(i);
    if (!(uv.x() >= 0.0 && uv.x() <= u_max && uv.y() >= 0.0 && uv.y() <= v_max)) {
      ++stats.outside_table;
      continue;
    }
    const Eigen::Vector2d xy = rays.interpolate(uv.x(), uv.y());
    calib::Triangulated t;
    if (!xy.allFinite()) {
      t.status = calib::TriangulationStatus::kUndistortFailed;
    } else {
      t = calib::intersectRayWithPlane(Eigen::Vector3d(xy.x(), xy.y(), 1.0), plane, options);
    }
    ++stats.by_status[static_cast<int>(t.status)];
    if (t.status != calib::TriangulationStatus::kOk) continue;
    out.points_mm[out.count] = t.p_cam_mm;
    out.line[out.count] = l;
    ++out.count;
  }
  return stats;
}

void transformPoints(const Eigen::Isometry3d& T_base_cam, ProfilePoints& points) {
  for (int i = 0; i < points.count; ++i) points.points_mm[i] = T_base_cam * points.points_mm[i];
}

}  // namespace lscan::pipeline
