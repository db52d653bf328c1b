#pragma once
/// The error of the flange pose a robot controller reports while it moves (docs/twin.md, "Scan"):
/// per axis a slowly drifting sinusoid (amplitude scan.robot_drift_mm / robot_drift_deg, random
/// phase, period robot_drift_period_s x U(0.7, 1.3)) plus a sample-to-sample Gaussian jitter
/// (robot_jitter_mm / robot_jitter_deg). It is applied in the base frame: the translation error is
/// added, the rotation error turns the pose about the flange origin. One model for every robot
/// stream the twin writes (scan recordings, the live cell, the in-memory sweeps of
/// `lscan experiment`).

#include <Eigen/Geometry>
#include <cstdint>

#include "sim/scenario.hpp"

namespace lscan::sim {

class RobotStreamError {
 public:
  /// `seed` fixes the drift's phases and periods and every sample's jitter. `enabled` false (a
  /// noise-free twin): reported poses are the true ones.
  RobotStreamError(const ScanSpec& scan, std::uint64_t seed, bool enabled);

  /// The reported pose of robot sample `index`, taken at `t_robot_ns` (robot clock), whose true
  /// flange pose is `T_base_end_true`. The jitter of a sample follows from (seed, index) alone,
  /// so samples can be drawn in any order.
  Eigen::Isometry3d reported(const Eigen::Isometry3d& T_base_end_true, std::int64_t t_robot_ns,
                             std::uint64_t index) const;

 private:
  bool enabled_;
  std::uint64_t seed_;
  double drift_mm_, drift_rad_, jitter_mm_, jitter_rad_;
  double phase_[6] = {}, omega_rad_s_[6] = {};
};

}  // namespace lscan::sim
