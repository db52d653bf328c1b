#include "pipeline/clock_offset.hpp"

#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <utility>

namespace lscan::pipeline {
namespace {

constexpr double kMadToSigma = 1.4826;

/// The robot stream's flange positions and their velocities (least-squares slope over +-3
/// samples), on the robot clock.
struct RobotMotion {
  std::vector<std::int64_t> t_ns;
  std::vector<Eigen::Vector3d> p_mm;
  std::vector<Eigen::Vector3d> v_mm_s;

  explicit RobotMotion(std::span<const calib::RobotSample> robot) {
    const std::size_t n = robot.size();
    t_ns.reserve(n);
    p_mm.reserve(n);
    for (const auto& s : robot) {
      t_ns.push_back(s.t_ns);
      p_mm.push_back(s.T_base_end.translation());
    }
    v_mm_s.assign(n, Eigen::Vector3d::Zero());
    constexpr std::size_t kHalf = 3;
    for (std::size_t k = 0; k < n; ++k) {
      const std::size_t lo = k >= kHalf ? k - kHalf : 0;
      const std::size_t hi = std::min(n - 1, k + kHalf);
      if (hi <= lo) continue;
      double t_mean = 0.0;
      Eigen::Vector3d p_mean = Eigen::Vector3d::Zero();
      for (std::size_t j = lo; j <= hi; ++j) {
        t_mean += static_cast<double>(t_ns[j] - t_ns[k]) * 1e-9;
        p_mean += p_mm[j];
      }
      const double m = static_cast<double>(hi - lo + 1);
      t_mean /= m;
      p_mean /= m;
      double stt = 0.0;
      Eigen::Vector3d stp = Eigen::Vector3d::Zero();
      for (std::size_t j = lo; j <= hi; ++j) {
        const double dt = static_cast<double>(t_ns[j] - t_ns[k]) * 1e-9 - t_mean;
        stt += dt * dt;
        stp += dt * (p_mm[j] - p_mean);
      }
      if (stt > 0.0) v_mm_s[k] = stp / stt;
    }
  }

  /// Velocity at robot time t (linear between samples, held beyond the ends).
  Eigen::Vector3d velocityAt(std::int64_t t) const {
    if (t_ns.empty()) return Eigen::Vector3d::Zero();
    if (t <= t_ns.front()) return v_mm_s.front();
    if (t >= t_ns.back()) return v_mm_s.back();
    const auto it = std::upper_bound(t_ns.begin(), t_ns.end(), t);
    const std::size_t k = static_cast<std::size_t>(it - t_ns.begin()) - 1;
    const double a = static_cast<double>(t - t_ns[k]) / static_cast<double>(t_ns[k + 1] - t_ns[k]);
    return (1.0 - a) * v_mm_s[k] + a * v_mm_s[k + 1];
  }
};

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  const auto mid = v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2);
  std::nth_element(v.begin(), mid, v.end());
  return *mid;
}

double percentile(std::vector<double> v, double q) {
  if (v.empty()) return 0.0;
  const auto k = static_cast<std::ptrdiff_t>(std::llround(q * static_cast<double>(v.size() - 1)));
  std::nth_element(v.begin(), v.begin() + k, v.end());
  return v[static_cast<std::size_t>(k)];
}

/// Points binned into cubes of `cell_mm`, sorted by cube: radius queries visit 27 cubes.
class CubeIndex {
 public:
  CubeIndex(std::span<const Eigen::Vector3d> points, double cell_mm) : points_(points) {
    inv_cell_ = 1.0 / cell_mm;
    entries_.reserve(points.size());
    for (std::size_t i = 0; i < points.size(); ++i) {
      entries_.emplace_back(key(cube(points[i])), static_cast<int>(i));
    }
    std::sort(entries_.begin(), entries_.end());
  }

  /// Indices of the points within radius_mm of q (radius_mm <= cell_mm).
  void within(const Eigen::Vector3d& q, double radius_mm, std::vector<int>& out) const {
    out.clear();
    const Eigen::Vector3i c = cube(q);
    const double r2 = radius_mm * radius_mm;
    for (int dx = -1; dx <= 1; ++dx) {
      for (int dy = -1; dy <= 1; ++dy) {
        for (int dz = -1; dz <= 1; ++dz) {
          const std::int64_t k = key(c + Eigen::Vector3i(dx, dy, dz));
          auto it = std::lower_bound(entries_.begin(), entries_.end(),
                                     std::make_pair(k, std::numeric_limits<int>::min()));
          for (; it != entries_.end() && it->first == k; ++it) {
            if ((points_[static_cast<std::size_t>(it->second)] - q).squaredNorm() <= r2) {
              out.push_back(it->second);
            }
          }
        }
      }
    }
  }

 private:
  Eigen::Vector3i cube(const Eigen::Vector3d& p) const {
    return Eigen::Vector3i(static_cast<int>(std::floor(p.x() * inv_cell_)),
                           static_cast<int>(std::floor(p.y() * inv_cell_)),
                           static_cast<int>(std::floor(p.z() * inv_cell_)));
  }
  static std::int64_t key(const Eigen::Vector3i& c) {
    constexpr std::int64_t kBias = 1 << 20, kMask = (1 << 21) - 1;
    return (((c.x() + kBias) & kMask) << 42) | (((c.y() + kBias) & kMask) << 21) |
           ((c.z() + kBias) & kMask);
  }

  std::span<const Eigen::Vector3d> points_;
  double inv_cell_ = 1.0;
  std::vector<std::pair<std::int64_t, int>> entries_;
};

/// The overlap's matches at one trial offset.
struct Matches {
  std::vector<double> r_mm;        ///< n . (b - c)
  std::vector<double> J_mm_s;      ///< dr / d(delta)
  std::vector<double> slope;       ///< |n . d|
  std::vector<std::uint32_t> frame;  ///< the back point's frame
  std::vector<double> forward_frame;  ///< mean frame index of its forward neighbours
  std::vector<Eigen::Vector3d> normal;  ///< n, base frame
  int forward_frames = 0, back_frames = 0;
};

struct Problem {
  const TimedCameraPoints& points;
  std::span<const calib::RobotSample> robot;
  const Eigen::Isometry3d& T_end_cam;
  const RobotMotion& motion;
  const SweepReversal& reversal;
  const ClockOffsetOptions& options;
  double speed_mm_s;
  double radius_mm;
};

Matches match(const Problem& p, std::int64_t delta_ns) {
  Matches m;
  const RobotTrajectory trajectory(p.robot, delta_ns);
  const std::size_t frames = p.points.frame_t_ns.size();
  // Per frame: the pose, the velocity, the half (0 forward, 1 back, -1 unused).
  std::vector<Eigen::Isometry3d> T_base_cam(frames);
  std::vector<Eigen::Vector3d> velocity(frames, Eigen::Vector3d::Zero());
  std::vector<int> half(frames, -1);
  const std::int64_t t_reversal_cam = p.reversal.t_robot_ns + delta_ns;
  for (std::size_t f = 0; f < frames; ++f) {
    const std::int64_t t = p.points.frame_t_ns[f];
    const InterpolatedPose pose = trajectory.at(t);
    if (pose.status != PoseQueryStatus::kOk) continue;
    velocity[f] = p.motion.velocityAt(t - delta_ns);
    if (velocity[f].norm() < p.options.min_speed_fraction * p.speed_mm_s) continue;
    T_base_cam[f] = pose.T_base_end * p.T_end_cam;
    half[f] = t < t_reversal_cam ? 0 : 1;
    (half[f] == 0 ? m.forward_frames : m.back_frames) += 1;
  }
  std::vector<Eigen::Vector3d> forward, back;
  std::vector<std::uint32_t> forward_frame, back_frame;
  for (std::size_t i = 0; i < p.points.points_cam_mm.size(); ++i) {
    const std::uint32_t f = p.points.frame[i];
    if (half[f] < 0) continue;
    const Eigen::Vector3d q = T_base_cam[f] * p.points.points_cam_mm[i];
    if (half[f] == 0) {
      forward.push_back(q);
      forward_frame.push_back(f);
    } else {
      back.push_back(q);
      back_frame.push_back(f);
    }
  }
  if (forward.empty() || back.empty()) return m;
  const CubeIndex index(forward, p.radius_mm);
  const Eigen::Vector3d d = p.reversal.direction_base;
  std::vector<int> near;
  for (std::size_t i = 0; i < back.size(); ++i) {
    index.within(back[i], p.radius_mm, near);
    if (static_cast<int>(near.size()) < p.options.min_neighbours) continue;
    Eigen::Vector3d c = Eigen::Vector3d::Zero();
    Eigen::Vector3d v_a = Eigen::Vector3d::Zero();
    std::uint32_t f_min = std::numeric_limits<std::uint32_t>::max(), f_max = 0;
    double f_sum = 0.0;
    for (int j : near) {
      c += forward[static_cast<std::size_t>(j)];
      const std::uint32_t f = forward_frame[static_cast<std::size_t>(j)];
      v_a += velocity[f];
      f_sum += f;
      f_min = std::min(f_min, f);
      f_max = std::max(f_max, f);
    }
    if (f_min == f_max) continue;  // one stripe: a line, not a plane
    const double k = static_cast<double>(near.size());
    c /= k;
    v_a /= k;

    Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
    for (int j : near) {
      const Eigen::Vector3d e = forward[static_cast<std::size_t>(j)] - c;
      C += e * e.transpose();
    }
    const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(C);
    const Eigen::Vector3d lambda = eig.eigenvalues();  // ascending
    if (!(lambda(2) > 0.0) || lambda(1) < p.options.line_ratio * lambda(2) ||
        lambda(0) > p.options.planarity_ratio * lambda(1)) {
      continue;
    }
    const Eigen::Vector3d n = eig.eigenvectors().col(0);
    m.r_mm.push_back(n.dot(back[i] - c));
    m.J_mm_s.push_back(n.dot(v_a - velocity[back_frame[i]]));
    m.slope.push_back(std::abs(n.dot(d)));
    m.frame.push_back(back_frame[i]);
    m.forward_frame.push_back(f_sum / k);
    m.normal.push_back(n);
  }
  return m;
}

/// The weighted median of the informative points' votes -r / J (weights J^2): a start that
/// does not need a scale.
double voteStep(const Matches& m, double min_slope) {
  std::vector<std::pair<double, double>> votes;
  double total = 0.0;
  for (std::size_t i = 0; i < m.r_mm.size(); ++i) {
    if (m.slope[i] < min_slope || m.J_mm_s[i] == 0.0) continue;
    const double w = m.J_mm_s[i] * m.J_mm_s[i];
    votes.emplace_back(-m.r_mm[i] / m.J_mm_s[i], w);
    total += w;
  }
  if (votes.empty()) return 0.0;
  std::sort(votes.begin(), votes.end());
  double acc = 0.0;
  for (const auto& [v, w] : votes) {
    acc += w;
    if (acc >= 0.5 * total) return v;
  }
  return votes.back().first;
}

/// The robust fit of the step of delta at fixed matches: the step, the weights, the residuals
/// e = r + J step, H = sum w J^2 and the scale (1.4826 MAD of e over the informative points).
struct Fit {
  double step_s = 0.0;
  std::vector<double> w, e;
  double H = 0.0;
  double scale = 0.0;
};

Fit robustFit(const Matches& m, const ClockOffsetOptions& options) {
  Fit fit;
  fit.step_s = voteStep(m, options.min_slope);
  const std::size_t n = m.r_mm.size();
  fit.w.assign(n, 0.0);
  fit.e.assign(n, 0.0);
  constexpr int kReweightings = 6;
  for (int round = 0; round <= kReweightings; ++round) {
    std::vector<double> abs_e;
    for (std::size_t i = 0; i < n; ++i) {
      fit.e[i] = m.r_mm[i] + m.J_mm_s[i] * fit.step_s;
      if (m.slope[i] >= options.min_slope) abs_e.push_back(std::abs(fit.e[i]));
    }
    fit.scale = kMadToSigma * median(abs_e);
    if (round == kReweightings) break;
    const double c = options.tukey_c * fit.scale;
    double H = 0.0, b = 0.0;
    for (std::size_t i = 0; i < n; ++i) {
      fit.w[i] = 0.0;
      if (m.slope[i] < options.min_slope || !(c > 0.0)) continue;
      const double u = fit.e[i] / c;
      if (std::abs(u) >= 1.0) continue;
      fit.w[i] = (1.0 - u * u) * (1.0 - u * u);
      H += fit.w[i] * m.J_mm_s[i] * m.J_mm_s[i];
      b += fit.w[i] * m.J_mm_s[i] * m.r_mm[i];
    }
    fit.H = H;
    if (!(H > 0.0)) return fit;
    fit.step_s = -b / H;
  }
  return fit;
}

}  // namespace

TimedCameraPoints cloudToCameraFrame(const PointCloud& cloud,
                                     std::span<const std::int64_t> frame_t_ns,
                                     const RobotTrajectory& trajectory,
                                     const Eigen::Isometry3d& T_end_cam) {
  TimedCameraPoints out;
  out.frame_t_ns.assign(frame_t_ns.begin(), frame_t_ns.end());
  std::vector<Eigen::Isometry3d> T_cam_base(frame_t_ns.size());
  std::vector<char> known(frame_t_ns.size(), 0);
  for (std::size_t f = 0; f < frame_t_ns.size(); ++f) {
    const InterpolatedPose pose = trajectory.at(frame_t_ns[f]);
    if (pose.status != PoseQueryStatus::kOk) continue;
    T_cam_base[f] = (pose.T_base_end * T_end_cam).inverse();
    known[f] = 1;
  }
  out.frame.reserve(cloud.size());
  out.points_cam_mm.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const std::uint32_t f = cloud.frame[i];
    if (f >= frame_t_ns.size() || !known[f]) continue;
    out.frame.push_back(f);
    out.points_cam_mm.push_back(T_cam_base[f] * cloud.points_base_mm[i]);
  }
  return out;
}

SweepReversal findSweepReversal(std::span<const calib::RobotSample> robot) {
  SweepReversal out;
  if (robot.size() < 8) {
    out.reason = "the robot stream has fewer than 8 samples";
    return out;
  }
  Eigen::Vector3d mean = Eigen::Vector3d::Zero();
  for (const auto& s : robot) mean += s.T_base_end.translation();
  mean /= static_cast<double>(robot.size());
  Eigen::Matrix3d C = Eigen::Matrix3d::Zero();
  for (const auto& s : robot) {
    const Eigen::Vector3d e = s.T_base_end.translation() - mean;
    C += e * e.transpose();
  }
  const Eigen::SelfAdjointEigenSolver<Eigen::Matrix3d> eig(C);
  Eigen::Vector3d d = eig.eigenvectors().col(2);
  std::vector<double> s;
  s.reserve(robot.size());
  for (const auto& r : robot) s.push_back(d.dot(r.T_base_end.translation() - mean));
  // Forward = from the first sample towards the farthest point.
  const auto [lo, hi] = std::minmax_element(s.begin(), s.end());
  out.travel_mm = *hi - *lo;
  if (!(out.travel_mm > 1e-6)) {
    out.reason = "the robot does not move";
    return out;
  }
  if (std::abs(*hi - s.front()) < std::abs(*lo - s.front())) {
    d = -d;
    for (double& x : s) x = -x;
  }
  out.direction_base = d;
  const auto far = std::max_element(s.begin(), s.end());
  const double quarter = 0.25 * out.travel_mm;
  if (*far - s.front() < quarter || *far - s.back() < quarter) {
    out.reason = "the sweep does not reverse: it ends " +
                 std::to_string(static_cast<int>(std::lround(*far - s.back()))) +
                 " mm back from its farthest point of " +
                 std::to_string(static_cast<int>(std::lround(out.travel_mm))) +
                 " mm (a back-and-forth sweep returns over at least a quarter of it)";
    return out;
  }
  out.t_robot_ns = robot[static_cast<std::size_t>(far - s.begin())].t_ns;
  out.found = true;
  return out;
}

SpeedProfile measureSpeedProfile(std::span<const calib::RobotSample> robot) {
  SpeedProfile out;
  const RobotMotion motion(robot);
  std::vector<double> speed;
  speed.reserve(motion.v_mm_s.size());
  for (const auto& v : motion.v_mm_s) speed.push_back(v.norm());
  if (speed.empty()) return out;
  out.median_mm_s = median(speed);
  out.min_mm_s = percentile(speed, 0.05);
  out.max_mm_s = percentile(speed, 0.95);
  out.relative_variation =
      out.median_mm_s > 0.0 ? (out.max_mm_s - out.min_mm_s) / out.median_mm_s : 0.0;
  return out;
}

ClockOffsetEstimate estimateClockOffsetBackAndForth(const TimedCameraPoints& points,
                                                    std::span<const calib::RobotSample> robot,
                                                    const Eigen::Isometry3d& T_end_cam,
                                                    std::int64_t initial_offset_ns,
                                                    const ClockOffsetOptions& options) {
  ClockOffsetEstimate out;
  out.initial_offset_ns = initial_offset_ns;
  out.offset_ns = initial_offset_ns;
  const SweepReversal reversal = findSweepReversal(robot);
  if (!reversal.found) {
    out.reason = reversal.reason;
    return out;
  }
  if (points.frame_t_ns.size() < 4) {
    out.reason = "fewer than 4 frames";
    return out;
  }
  const RobotMotion motion(robot);
  std::vector<double> speed;
  for (const auto& v : motion.v_mm_s) speed.push_back(v.norm());
  out.speed_mm_s = median(speed);
  std::vector<double> periods;
  for (std::size_t f = 1; f < points.frame_t_ns.size(); ++f) {
    periods.push_back(static_cast<double>(points.frame_t_ns[f] - points.frame_t_ns[f - 1]) * 1e-9);
  }
  const double frame_period_s = median(periods);
  if (!(out.speed_mm_s > 0.0) || !(frame_period_s > 0.0)) {
    out.reason = "the sweep has no speed or the frames no period";
    return out;
  }
  const double spacing_mm = out.speed_mm_s * frame_period_s;
  const Problem problem{points,  robot, T_end_cam, motion, reversal, options, out.speed_mm_s,
                        options.neighbour_radius_spacings * spacing_mm};

  double delta_ns = static_cast<double>(initial_offset_ns);
  Matches m;
  Fit fit;
  for (int it = 0; it < options.max_iterations; ++it) {
    m = match(problem, std::llround(delta_ns));
    if (it == 0) {
      std::vector<double> abs_r;
      for (std::size_t i = 0; i < m.r_mm.size(); ++i) {
        if (m.slope[i] >= options.min_slope) abs_r.push_back(std::abs(m.r_mm[i]));
      }
      out.rms_before_mm = kMadToSigma * median(abs_r);
    }
    fit = robustFit(m, options);
    if (!(fit.H > 0.0)) break;
    const double step_ns = fit.step_s * 1e9;
    delta_ns += step_ns;
    out.iterations = it + 1;
    if (std::abs(step_ns) < options.tolerance_ns) {
      out.converged = true;
      break;
    }
  }
  // The final matches at the estimate, and the fit there (its step is below the tolerance).
  m = match(problem, std::llround(delta_ns));
  fit = robustFit(m, options);
  out.rms_after_mm = fit.scale;
  out.forward_frames = m.forward_frames;
  out.back_frames = m.back_frames;
  out.overlap_points = static_cast<long>(m.r_mm.size());
  long informative = 0;
  double slope2 = 0.0;
  for (std::size_t i = 0; i < m.r_mm.size(); ++i) {
    slope2 += m.slope[i] * m.slope[i];
    if (m.slope[i] >= options.min_slope) ++informative;
    if (fit.w[i] > 0.0) ++out.used_points;
  }
  if (out.overlap_points > 0) {
    out.conditioning = std::sqrt(slope2 / static_cast<double>(out.overlap_points));
    out.informative_share =
        static_cast<double>(informative) / static_cast<double>(out.overlap_points);
  }
  out.offset_ns = std::llround(delta_ns + fit.step_s * 1e9);
  if (m.forward_frames == 0 || m.back_frames == 0) {
    out.reason = "one half of the sweep has no frames (" + std::to_string(m.forward_frames) +
                 " forward, " + std::to_string(m.back_frames) + " back)";
    return out;
  }
  if (out.used_points < options.min_points || !(fit.H > 0.0)) {
    out.reason = "the two halves overlap in " + std::to_string(out.overlap_points) +
                 " points, of which " + std::to_string(informative) +
                 " lie on surfaces sloping along the motion (|n.d| >= " +
                 std::to_string(options.min_slope).substr(0, 4) + "): fewer than " +
                 std::to_string(options.min_points) +
                 " usable; the offset is not observable from this scene";
    return out;
  }
  if (!out.converged) {
    out.reason = "Gauss-Newton did not converge in " + std::to_string(options.max_iterations) +
                 " iterations";
    return out;
  }
  // The 1-sigma with frame-correlated scores (see the header): u_f = g_f / H.
  const std::size_t frames = points.frame_t_ns.size();
  std::vector<double> score(frames, 0.0);
  std::vector<char> has(frames, 0);
  double sum_w = 0.0, sum_we2 = 0.0;
  Eigen::Vector3d drift_gain = Eigen::Vector3d::Zero();  // d(delta) / d(relative drift), s/mm
  // The same per frame: + at each back point's frame, - at its forward neighbours' mean frame.
  std::vector<Eigen::Vector3d> drift_gain_at(frames, Eigen::Vector3d::Zero());
  for (std::size_t i = 0; i < m.r_mm.size(); ++i) {
    if (fit.w[i] <= 0.0) continue;
    const Eigen::Vector3d c = -fit.w[i] * m.J_mm_s[i] * m.normal[i] / fit.H;
    drift_gain += c;
    drift_gain_at[m.frame[i]] += c;
    const auto fa = static_cast<std::size_t>(
        std::clamp(std::lround(m.forward_frame[i]), 0L, static_cast<long>(frames) - 1));
    drift_gain_at[fa] -= c;
    score[m.frame[i]] += fit.w[i] * fit.e[i] * m.J_mm_s[i] / fit.H;
    has[m.frame[i]] = 1;
    sum_w += fit.w[i];
    sum_we2 += fit.w[i] * fit.e[i] * fit.e[i];
  }
  std::vector<double> series;  // back frames in time order, from the first to the last used
  std::size_t first = frames, last = 0;
  for (std::size_t f = 0; f < frames; ++f) {
    if (has[f]) {
      first = std::min(first, f);
      last = f;
    }
  }
  for (std::size_t f = first; f <= last && first < frames; ++f) series.push_back(score[f]);
  // Batch means: the influences summed over consecutive runs of ceil(sqrt(n)) back frames, each
  // long enough to hold the correlation of neighbouring frames; var = K / (K - 1) sum U_b^2.
  const std::size_t n_series = series.size();
  const std::size_t batch = std::max<std::size_t>(
      1, static_cast<std::size_t>(std::ceil(std::sqrt(static_cast<double>(n_series)))));
  std::vector<double> batch_sums;
  for (std::size_t b0 = 0; b0 < n_series; b0 += batch) {
    double u = 0.0;
    for (std::size_t f = b0; f < std::min(n_series, b0 + batch); ++f) u += series[f];
    batch_sums.push_back(u);
  }
  const double K = static_cast<double>(batch_sums.size());
  double var = 0.0, var_frames = 0.0;
  for (double u : batch_sums) var += u * u;
  for (double u : series) var_frames += u * u;
  var = K > 1.0 ? var * K / (K - 1.0) : var;
  var = std::max(var, var_frames);  // never below the frames taken as independent
  out.batch_frames = static_cast<int>(batch);
  out.batches = static_cast<int>(batch_sums.size());
  out.sigma_noise_ns = std::sqrt(var) * 1e9;
  // The robot's drift: with its period, correlated as cos(2 pi dt / P) between the frames;
  // without, independent between the halves, so the relative drift has sqrt(2) x its 1-sigma.
  double drift_var = 2.0 * options.robot_drift_mm * options.robot_drift_mm *
                     drift_gain.squaredNorm();
  if (options.robot_drift_period_s > 0.0 && options.robot_drift_mm > 0.0) {
    std::vector<std::size_t> used;
    for (std::size_t f = 0; f < frames; ++f)
      if (drift_gain_at[f].squaredNorm() > 0.0) used.push_back(f);
    const double omega = 2.0 * std::numbers::pi / options.robot_drift_period_s;
    double sum = 0.0;
    for (std::size_t a : used) {
      for (std::size_t b : used) {
        const double dt = static_cast<double>(points.frame_t_ns[a] - points.frame_t_ns[b]) * 1e-9;
        sum += std::cos(omega * dt) * drift_gain_at[a].dot(drift_gain_at[b]);
      }
    }
    drift_var = options.robot_drift_mm * options.robot_drift_mm * std::max(0.0, sum);
  }
  out.sigma_drift_ns = std::sqrt(drift_var) * 1e9;
  out.sigma_ns = std::sqrt(var + drift_var) * 1e9;
  const double dof = sum_w - 1.0;
  const double sigma_e2 = dof > 0.0 ? sum_we2 / dof : 0.0;
  out.sigma_independent_ns = std::sqrt(sigma_e2 / fit.H) * 1e9;
  out.effective_points =
      out.sigma_noise_ns > 0.0 ? static_cast<double>(out.used_points) *
                                     (out.sigma_independent_ns * out.sigma_independent_ns) /
                                     (out.sigma_noise_ns * out.sigma_noise_ns)
                               : 0.0;
  out.valid = true;
  return out;
}

}  // namespace lscan::pipeline
