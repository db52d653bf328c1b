#include "sim/robot_stream_error.hpp"

#include <cmath>

#include "calib/pose.hpp"
#include "sim/random.hpp"

namespace lscan::sim {
namespace {

constexpr std::uint64_t kStreamDrift = 1;
constexpr std::uint64_t kStreamJitter = 2;
constexpr double kTwoPi = 6.283185307179586;

}  // namespace

RobotStreamError::RobotStreamError(const ScanSpec& scan, std::uint64_t seed, bool enabled)
    : enabled_(enabled),
      seed_(seed),
      drift_mm_(scan.robot_drift_mm),
      drift_rad_(degToRad(scan.robot_drift_deg)),
      jitter_mm_(scan.robot_jitter_mm),
      jitter_rad_(degToRad(scan.robot_jitter_deg)) {
  Rng rng(deriveSeed(seed, kStreamDrift, 0));
  for (int a = 0; a < 6; ++a) {
    phase_[a] = kTwoPi * rng.uniform();
    omega_rad_s_[a] = kTwoPi / (scan.robot_drift_period_s * (0.7 + 0.6 * rng.uniform()));
  }
}

Eigen::Isometry3d RobotStreamError::reported(const Eigen::Isometry3d& T_base_end_true,
                                             std::int64_t t_robot_ns, std::uint64_t index) const {
  if (!enabled_) return T_base_end_true;
  const double ts = static_cast<double>(t_robot_ns) * 1e-9;
  Rng jitter(deriveSeed(seed_, kStreamJitter, index));
  Eigen::Vector3d error_mm, error_rad;
  for (int a = 0; a < 3; ++a) {
    error_mm[a] =
        drift_mm_ * std::sin(omega_rad_s_[a] * ts + phase_[a]) + jitter_mm_ * jitter.normal();
    error_rad[a] = drift_rad_ * std::sin(omega_rad_s_[a + 3] * ts + phase_[a + 3]) +
                   jitter_rad_ * jitter.normal();
  }
  Eigen::Isometry3d out = T_base_end_true;
  out.linear() = rotationFromVector(error_rad) * T_base_end_true.linear();
  out.translation() += error_mm;
  return out;
}

}  // namespace lscan::sim
