#include "apps/line/part_swept_detector.hpp"

#include <algorithm>
#include <optional>
#include <vector>

#include "calib/plane_fit.hpp"

namespace lscan::apps {
namespace {

constexpr long kMinPoints = 100;     ///< a chunk to fit the start plane to; points of the part
constexpr double kFlatShare = 0.95;  ///< of the first chunk's points on its plane
constexpr double kBackOnPlaneShare = 0.01;  ///< at most this share of a chunk above the plane

}  // namespace

void PartSweptDetector::reset() {
  has_plane_ = false;
  failed_ = false;
  normal_base_ = Eigen::Vector3d::UnitZ();
  offset_mm_ = 0.0;
  part_points_ = 0;
}

bool PartSweptDetector::addChunk(std::span<const Eigen::Vector3d> points_base_mm,
                                 const Eigen::Vector3d& viewpoint_base_mm) {
  if (failed_) return false;
  if (!has_plane_) {
    const auto finite =
        static_cast<long>(std::count_if(points_base_mm.begin(), points_base_mm.end(),
                                        [](const Eigen::Vector3d& p) { return p.allFinite(); }));
    if (finite < kMinPoints) return false;  // wait for a chunk with points
    const std::size_t stride = std::max<std::size_t>(
        1, static_cast<std::size_t>(finite) /
               static_cast<std::size_t>(std::max(100, support_.sample_points)));
    std::vector<Eigen::Vector3d> subset;  // once a sweep
    subset.reserve(static_cast<std::size_t>(finite) / stride + 1);
    std::size_t k = 0;
    for (const Eigen::Vector3d& p : points_base_mm) {
      if (p.allFinite() && k++ % stride == 0) subset.push_back(p);
    }
    calib::PlaneFitOptions fit_options;
    fit_options.inlier_threshold_mm = support_.inlier_mm;
    fit_options.ransac_iterations = 300;
    fit_options.min_inlier_fraction = kFlatShare;
    const std::optional<calib::PlaneFit> fit = calib::fitLaserPlane(subset, fit_options);
    if (!fit) {
      failed_ = true;  // the sweep does not start on a flat support
      return false;
    }
    normal_base_ = fit->plane.normal_cam;  // the fit's frame is the points' frame: base
    offset_mm_ = fit->plane.distance_mm;
    if (normal_base_.dot(viewpoint_base_mm) - offset_mm_ < 0.0) {
      normal_base_ = -normal_base_;
      offset_mm_ = -offset_mm_;
    }
    has_plane_ = true;
  }
  const double high_mm = 2.0 * support_.keep_above_mm;
  long finite = 0, high = 0;
  for (const Eigen::Vector3d& p : points_base_mm) {
    if (!p.allFinite()) continue;
    ++finite;
    if (normal_base_.dot(p) - offset_mm_ > high_mm) ++high;
  }
  const long part_before = part_points_;
  part_points_ += high;
  return part_before >= kMinPoints && finite >= kMinPoints &&
         static_cast<double>(high) <= kBackOnPlaneShare * static_cast<double>(finite);
}

}  // namespace lscan::apps
