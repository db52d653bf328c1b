#include "pipeline/pose_interpolation.hpp"

#include <algorithm>
#include <cassert>

namespace lscan::pipeline {

std::string_view toString(PoseQueryStatus status) {
  switch (status) {
    case PoseQueryStatus::kOk:
      return "ok";
    case PoseQueryStatus::kEmptyStream:
      return "empty robot stream";
    case PoseQueryStatus::kBeforeStart:
      return "before the first robot sample";
    case PoseQueryStatus::kAfterEnd:
      return "after the last robot sample";
    case PoseQueryStatus::kInGap:
      return "in a gap of the robot stream";
  }
  return "unknown";
}

RobotTrajectory::RobotTrajectory(std::span<const calib::RobotSample> samples,
                                 std::int64_t robot_clock_offset_ns,
                                 const PoseInterpolationOptions& options)
    : options_(options) {
  t_cam_ns_.reserve(samples.size());
  t_base_end_mm_.reserve(samples.size());
  q_base_end_.reserve(samples.size());
  for (const calib::RobotSample& s : samples) {
    assert(t_cam_ns_.empty() || s.t_ns + robot_clock_offset_ns > t_cam_ns_.back());
    t_cam_ns_.push_back(s.t_ns + robot_clock_offset_ns);
    t_base_end_mm_.push_back(s.T_base_end.translation());
    q_base_end_.emplace_back(s.T_base_end.rotation());
    q_base_end_.back().normalize();
  }
}

PoseQueryStatus RobotTrajectory::spanStatus(std::int64_t t_cam_ns) const {
  if (t_cam_ns_.empty()) return PoseQueryStatus::kEmptyStream;
  if (t_cam_ns < t_cam_ns_.front()) return PoseQueryStatus::kBeforeStart;
  if (t_cam_ns > t_cam_ns_.back()) return PoseQueryStatus::kAfterEnd;
  return PoseQueryStatus::kOk;
}

InterpolatedPose RobotTrajectory::interpolate(std::size_t k, std::int64_t t_cam_ns) const {
  InterpolatedPose result;
  const std::int64_t t0 = t_cam_ns_[k];
  if (t_cam_ns == t0) {  // on a sample (this covers the last one)
    result.T_base_end.linear() = q_base_end_[k].toRotationMatrix();
    result.T_base_end.translation() = t_base_end_mm_[k];
    return result;
  }
  assert(k + 1 < t_cam_ns_.size() && t_cam_ns > t0 && t_cam_ns < t_cam_ns_[k + 1]);
  const std::int64_t dt = t_cam_ns_[k + 1] - t0;
  if (dt > options_.max_gap_ns) {
    result.status = PoseQueryStatus::kInGap;
    return result;
  }
  const double s = static_cast<double>(t_cam_ns - t0) / static_cast<double>(dt);
  result.T_base_end.translation() = (1.0 - s) * t_base_end_mm_[k] + s * t_base_end_mm_[k + 1];
  result.T_base_end.linear() = q_base_end_[k].slerp(s, q_base_end_[k + 1]).toRotationMatrix();
  return result;
}

InterpolatedPose RobotTrajectory::at(std::int64_t t_cam_ns) const {
  if (const PoseQueryStatus status = spanStatus(t_cam_ns); status != PoseQueryStatus::kOk)
    return {Eigen::Isometry3d::Identity(), status};
  // Last sample with t_k <= t.
  const auto it = std::upper_bound(t_cam_ns_.begin(), t_cam_ns_.end(), t_cam_ns);
  return interpolate(static_cast<std::size_t>(it - t_cam_ns_.begin()) - 1, t_cam_ns);
}

InterpolatedPose RobotTrajectory::Cursor::at(std::int64_t t_cam_ns) {
  const RobotTrajectory& tr = *trajectory_;
  if (const PoseQueryStatus status = tr.spanStatus(t_cam_ns); status != PoseQueryStatus::kOk)
    return {Eigen::Isometry3d::Identity(), status};
  const std::vector<std::int64_t>& t = tr.t_cam_ns_;
  if (t_cam_ns < t[segment_]) {  // went backwards: search
    segment_ =
        static_cast<std::size_t>(std::upper_bound(t.begin(), t.end(), t_cam_ns) - t.begin()) - 1;
  } else {
    while (segment_ + 1 < t.size() && t[segment_ + 1] <= t_cam_ns) ++segment_;
  }
  return tr.interpolate(segment_, t_cam_ns);
}

}  // namespace lscan::pipeline
