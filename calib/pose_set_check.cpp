#include "calib/pose_set_check.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>

#include "calib/dense_solvers.hpp"
#include "calib/pose.hpp"

namespace lscan::calib {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();

/// Flange motion of pair (i, j), as in hand_eye.hpp: A = T_base_end_j^-1 * T_base_end_i.
Eigen::Matrix3d flangeRotation(const std::vector<HandEyeView>& views, int i, int j) {
  return views[j].T_base_end.linear().transpose() * views[i].T_base_end.linear();
}

/// (R_A - I)^T (R_A - I): the pair's contribution to H.
Eigen::Matrix3d pairInformation(const Eigen::Matrix3d& R_A) {
  const Eigen::Matrix3d M = R_A - Eigen::Matrix3d::Identity();
  return M.transpose() * M;
}

void fillEigen(const Eigen::Matrix3d& H, HandEyeConditioning& c) {
  const SymmetricEigen3 eig = symmetricEigen(H);  // ascending
  c.information_eigenvalues = eig.values.cwiseMax(0.0);
  const double l_min = c.information_eigenvalues(0), l_max = c.information_eigenvalues(2);
  // Relative threshold: below it the matrix is singular to rounding.
  c.information_condition = l_min > 1e-12 * std::max(l_max, 1e-300) ? l_max / l_min : kInf;
  if (l_max > 0.0) {
    c.weakest_direction_end = eig.vectors.col(0);
    c.least_excited_axis_end = eig.vectors.col(2);
  }
}

std::string fmt(double v, int precision) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", precision, v);
  return buf;
}

std::string axisText(const Eigen::Vector3d& a) {
  return "(" + fmt(a.x(), 2) + ", " + fmt(a.y(), 2) + ", " + fmt(a.z(), 2) + ")";
}

std::string conditionText(double c) { return std::isfinite(c) ? fmt(c, 1) : "infinite"; }

/// Rotation by `angle_rad` about unit `axis` through the point `pivot`.
Eigen::Isometry3d rotationAboutPoint(const Eigen::Vector3d& axis, double angle_rad,
                                     const Eigen::Vector3d& pivot) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle_rad, axis).toRotationMatrix();
  T.translation() = pivot - T.linear() * pivot;
  return T;
}

/// Better conditioned: larger lambda_min first, then smaller condition.
bool better(const HandEyeConditioning& a, const HandEyeConditioning& b) {
  const double la = a.information_eigenvalues(0), lb = b.information_eigenvalues(0);
  if (std::abs(la - lb) > 1e-9 * std::max(la, lb)) return la > lb;
  return a.information_condition < b.information_condition;
}

}  // namespace

HandEyeConditioning handEyeConditioning(const std::vector<HandEyeView>& views,
                                        const HandEyeOptions& options) {
  HandEyeOptions tsai = options;
  tsai.method = HandEyeMethod::kTsaiLenz;
  // The solver's own pair selection and Tsai-Lenz diagnostics, so that the numbers here are the
  // ones of the problem it solves.
  const HandEyeResult he = calibrateHandEye(views, tsai);
  HandEyeConditioning c;
  c.pairs_used = static_cast<int>(he.pairs_used.size());
  c.tsai_rotation_condition = he.pairs_used.empty() ? kInf : he.rotation_system_condition;
  c.axis_spread_rad = he.axis_spread_rad;
  Eigen::Matrix3d H = Eigen::Matrix3d::Zero();
  for (const HandEyePair& p : he.pairs_used) H += pairInformation(flangeRotation(views, p.i, p.j));
  fillEigen(H, c);
  return c;
}

PoseSetCheck checkPoseSet(const PoseSetInput& input, const PoseSetCheckOptions& options) {
  PoseSetCheck out;
  const std::vector<HandEyeView>& views = input.views;
  const int n = static_cast<int>(views.size());
  out.posed_views = n;
  std::map<int, int> per_target;
  for (const HandEyeView& v : views) ++per_target[v.target];
  int most_poses = 0;
  for (const auto& [target, count] : per_target) {
    most_poses = std::max(most_poses, count);
    if (count >= 2) ++out.placements;
  }

  // Every pair within a placement, and which of them the solver uses.
  out.conditioning = handEyeConditioning(views, options.hand_eye);
  const std::vector<HandEyePair> used = selectHandEyePairs(views, options.hand_eye);
  Eigen::Matrix3d H_all = Eigen::Matrix3d::Zero(), H_used = Eigen::Matrix3d::Zero();
  std::vector<double> angles;
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if (views[i].target != views[j].target) continue;
      const Eigen::Matrix3d R_A = flangeRotation(views, i, j);
      PosePair p;
      p.i = i;
      p.j = j;
      const Eigen::Vector3d w = rotationVector(R_A);
      p.rotation_rad = w.norm();
      if (p.rotation_rad > 0.0) p.axis_end = w / p.rotation_rad;
      p.used = std::any_of(used.begin(), used.end(),
                           [&](const HandEyePair& u) { return u.i == i && u.j == j; });
      H_all += pairInformation(R_A);
      if (p.used) H_used += pairInformation(R_A);
      angles.push_back(p.rotation_rad);
      out.pairs.push_back(p);
    }
  }
  if (!angles.empty()) {
    std::sort(angles.begin(), angles.end());
    out.min_rotation_rad = angles.front();
    out.max_rotation_rad = angles.back();
    const std::size_t m = angles.size();
    out.median_rotation_rad = m % 2 ? angles[m / 2] : 0.5 * (angles[m / 2 - 1] + angles[m / 2]);
  }

  // Findings.
  const HandEyeConditioning& c = out.conditioning;
  const double kDeg = radToDeg(1.0);
  if (n > 0 && most_poses < 3) {
    out.warnings.push_back("hand-eye: at most " + std::to_string(most_poses) +
                           " robot poses of one target placement; at least 3 are needed (the "
                           "paper uses 6)");
  }
  if (!out.pairs.empty() && out.max_rotation_rad < options.min_largest_rotation_rad) {
    out.warnings.push_back("hand-eye: the largest flange rotation between two poses is " +
                           fmt(out.max_rotation_rad * kDeg, 1) + " deg (< " +
                           fmt(options.min_largest_rotation_rad * kDeg, 0) +
                           " deg): rotations this small leave T_end_cam poorly determined");
  }
  if (!out.pairs.empty() && c.pairs_used == 0) {
    out.warnings.push_back("hand-eye: no pose pair rotates the flange by >= " +
                           fmt(options.hand_eye.min_pair_rotation_rad * kDeg, 1) + " deg");
  } else if (c.pairs_used > 0 && !(c.information_condition <= options.max_information_condition)) {
    out.warnings.push_back(
        "hand-eye: the poses determine end-frame direction " + axisText(c.weakest_direction_end) +
        " poorly (information condition " + conditionText(c.information_condition) + " > " +
        fmt(options.max_information_condition, 0) + "): rotate about axis " +
        axisText(c.least_excited_axis_end) + " as well");
  }
  if (c.pairs_used > 0 && c.axis_spread_rad < options.min_axis_spread_rad) {
    out.warnings.push_back("hand-eye: the pairs' rotation axes spread only " +
                           fmt(c.axis_spread_rad * kDeg, 1) + " deg (< " +
                           fmt(options.min_axis_spread_rad * kDeg, 0) + " deg)");
  }
  out.hand_eye_weak = !out.warnings.empty();

  // Laser-plane coverage over depth.
  double z_min = kInf, z_max = -kInf;
  for (double z : input.stripe_depths_mm) {
    if (!std::isfinite(z)) continue;
    z_min = std::min(z_min, z);
    z_max = std::max(z_max, z);
    ++out.depth_points;
  }
  if (out.depth_points > 0) {
    out.depth_min_mm = z_min;
    out.depth_max_mm = z_max;
    out.depth_span_mm = z_max - z_min;
    if (out.depth_span_mm < options.min_depth_span_mm) {
      out.depth_weak = true;
      out.warnings.push_back("laser plane: the stripe points span only " +
                             fmt(out.depth_span_mm, 1) + " mm in depth (< " +
                             fmt(options.min_depth_span_mm, 0) +
                             " mm); add views with the board nearer or farther, or tilted more");
    }
  }

  // Suggested extra pose (see the header): search over reference views, axes, angles, signs.
  if (!out.hand_eye_weak || !input.T_end_cam || n == 0) return out;
  const Eigen::Isometry3d& X = *input.T_end_cam;
  // Candidate axes: eigenvectors of lambda_max and lambda_mid of H (of all pairs when the solver
  // would use none, e.g. rotations below its minimum).
  const SymmetricEigen3 eig = symmetricEigen(c.pairs_used == 0 ? H_all : H_used);
  std::vector<Eigen::Vector3d> candidate_axes;
  if (eig.values(2) > 1e-12) {
    candidate_axes.push_back(eig.vectors.col(2));
    candidate_axes.push_back(eig.vectors.col(1));
  } else {
    // No rotation at all: any two axes perpendicular to the optical axis of the first view.
    const Eigen::Vector3d z_end = X.linear().col(2);
    const Eigen::Vector3d a = z_end.unitOrthogonal();
    candidate_axes.push_back(a);
    candidate_axes.push_back(z_end.cross(a).normalized());
  }
  std::optional<SuggestedPose> best;
  std::vector<HandEyeView> augmented = views;
  augmented.emplace_back();
  for (int r = 0; r < n; ++r) {
    const HandEyeView& ref = views[r];
    const Eigen::Isometry3d T_base_target = ref.T_base_end * X * ref.T_cam_target;
    const Eigen::Vector3d pivot_end = X * (ref.T_cam_target * input.board_centre_target_mm);
    for (const Eigen::Vector3d& axis : candidate_axes) {
      for (const double angle : options.suggestion_angles_rad) {
        for (const double sign : {1.0, -1.0}) {
          SuggestedPose s;
          s.reference_view = r;
          s.rotation_axis_end = axis;
          s.rotation_rad = sign * angle;
          s.T_base_end = ref.T_base_end * rotationAboutPoint(axis, s.rotation_rad, pivot_end);
          s.T_cam_target = (s.T_base_end * X).inverse() * T_base_target;
          const double cos_tilt = std::clamp(s.T_cam_target.linear()(2, 2), -1.0, 1.0);
          s.view_tilt_rad = std::acos(cos_tilt);
          if (s.view_tilt_rad > options.max_view_tilt_rad) continue;
          augmented.back() = {s.T_base_end, s.T_cam_target, ref.target};
          s.after = handEyeConditioning(augmented, options.hand_eye);
          if (!best || better(s.after, best->after)) best = s;
        }
      }
    }
  }
  if (best && better(best->after, c)) out.suggestion = best;
  return out;
}

}  // namespace lscan::calib
