#pragma once
/// T_base_end at a camera-clock time, interpolated from the robot's pose stream: linear in
/// translation, slerp (shortest arc) in rotation between the two samples around the time.
/// Robot stamps are moved to the camera clock by adding robot_clock_offset_ns
/// (calib/scan_recording.hpp). Times outside the stream's span, or between two samples further
/// apart than max_gap_ns, are rejected with a reason: never extrapolated.
///
/// For a motion with constant linear velocity of the flange origin and constant angular velocity,
/// the interpolation is exact (translation is linear, rotation a geodesic). A point at distance r
/// from the rotation axis moving on an arc is interpolated on the chord instead: the error is at
/// most the sagitta r (1 - cos(w dt / 2)) ~ r w^2 dt^2 / 8 for angular speed w and sample spacing
/// dt.

#include <Eigen/Geometry>
#include <cstdint>
#include <span>
#include <string_view>
#include <vector>

#include "calib/scan_recording.hpp"

namespace lscan::pipeline {

enum class PoseQueryStatus : std::uint8_t {
  kOk = 0,
  kEmptyStream,  ///< the stream has no samples
  kBeforeStart,  ///< earlier than the first sample
  kAfterEnd,     ///< later than the last sample
  kInGap,        ///< between two samples further apart than max_gap_ns
};
inline constexpr int kPoseQueryStatusCount = 5;
std::string_view toString(PoseQueryStatus status);

struct PoseInterpolationOptions {
  std::int64_t max_gap_ns = 20'000'000;  ///< 20 ms: 2.5 periods of a 125 Hz UR stream
};

struct InterpolatedPose {
  Eigen::Isometry3d T_base_end = Eigen::Isometry3d::Identity();  ///< valid when status == kOk
  PoseQueryStatus status = PoseQueryStatus::kOk;
};

/// The robot stream on the camera clock, prepared for queries (rotations as quaternions).
class RobotTrajectory {
 public:
  /// Precondition: sample times strictly increasing (readScanRecording checks this).
  RobotTrajectory(std::span<const calib::RobotSample> samples, std::int64_t robot_clock_offset_ns,
                  const PoseInterpolationOptions& options = {});

  /// Binary search, O(log n).
  InterpolatedPose at(std::int64_t t_cam_ns) const;

  /// For non-decreasing query times: O(1) amortised. A query earlier than the previous one
  /// falls back to the binary search, so results never depend on the query order.
  class Cursor {
   public:
    explicit Cursor(const RobotTrajectory& trajectory) : trajectory_(&trajectory) {}
    InterpolatedPose at(std::int64_t t_cam_ns);

   private:
    const RobotTrajectory* trajectory_;
    std::size_t segment_ = 0;  ///< index of the sample at or before the last query
  };

  std::size_t size() const { return t_cam_ns_.size(); }
  /// Camera-clock span of the stream; precondition: size() > 0.
  std::int64_t startNs() const { return t_cam_ns_.front(); }
  std::int64_t endNs() const { return t_cam_ns_.back(); }

 private:
  /// Interpolates in [t_k, t_k+1] or reports why not; k is the last sample with t_k <= t.
  InterpolatedPose interpolate(std::size_t k, std::int64_t t_cam_ns) const;
  /// Status for a time outside the span, or kOk when inside.
  PoseQueryStatus spanStatus(std::int64_t t_cam_ns) const;

  PoseInterpolationOptions options_;
  std::vector<std::int64_t> t_cam_ns_;
  std::vector<Eigen::Vector3d> t_base_end_mm_;
  std::vector<Eigen::Quaterniond> q_base_end_;
};

}  // namespace lscan::pipeline
