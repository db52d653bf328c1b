#pragma once
/// When the line's first sweep after start-up has passed the whole part, so that its early
/// registration can start without the length of earlier sweeps (apps/line/line_runner.hpp).

#include <Eigen/Geometry>
#include <span>

#include "apps/pose_measurement.hpp"

namespace lscan::apps {

/// Tells, chunk by chunk, when a sweep over a part standing on a flat support has passed the whole
/// part: the sweep's first chunk (of at least 100 points) lies on one plane, the support before
/// the part (95 % of its points within SupportPlaneOptions::inlier_mm); then at least 100 points
/// rose more than twice keep_above_mm above it on the sensor's side (the part); and the newest
/// chunk is back on it (at most 1 % of its points that high). It only proposes the moment: the
/// line then checks the cloud so far with the crop's own test (cropSupportPlane: the plane holds
/// the most points and reaches past the part on every side) before registering it. It depends on
/// the points alone, never on timing. Allocates only for the plane fit, once a sweep.
class PartSweptDetector {
 public:
  explicit PartSweptDetector(const SupportPlaneOptions& support = {}) : support_(support) {}
  /// A new sweep.
  void reset();
  /// The points one chunk added to the sweep's cloud (base frame, mm; non-finite ones skipped).
  /// `viewpoint_base_mm`: where the sensor looked from (orients the plane; see
  /// defaultViewpointBaseMm). True when this chunk is back on the start plane after the part.
  bool addChunk(std::span<const Eigen::Vector3d> points_base_mm,
                const Eigen::Vector3d& viewpoint_base_mm);
  /// No start plane for this sweep: its first chunk was not flat (then addChunk stays false).
  bool failed() const { return failed_; }
  bool hasStartPlane() const { return has_plane_; }
  long partPoints() const { return part_points_; }  ///< so far, above the start plane

 private:
  SupportPlaneOptions support_;
  bool has_plane_ = false;
  bool failed_ = false;
  Eigen::Vector3d normal_base_ = Eigen::Vector3d::UnitZ();  ///< towards the sensor
  double offset_mm_ = 0.0;
  long part_points_ = 0;
};

}  // namespace lscan::apps
