#include "calib/eye_to_hand.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <map>

namespace lscan::calib {
namespace {

constexpr double kRadToDeg = 57.295779513082320877;

double angleOf(const Eigen::Matrix3d& R) { return Eigen::AngleAxisd(R).angle(); }

std::string fmt(double v, int precision) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", precision, v);
  return buf;
}

/// calibrateHandEye on the views with the camera frame turned by Q: T_cam_target_i -> Q^-1 *
/// T_cam_target_i turns B into Q^-1 B Q, whose solution is X Q (A X Q = X Q Q^-1 B Q); X Q is
/// returned as X again. Residual angles and translations are those of X (conjugation keeps them).
HandEyeResult solveTurned(std::vector<HandEyeView> views, const Eigen::Matrix3d& Q,
                          const HandEyeOptions& options) {
  Eigen::Isometry3d Q_inv = Eigen::Isometry3d::Identity();
  Q_inv.linear() = Q.transpose();
  for (HandEyeView& v : views) v.T_cam_target = Q_inv * v.T_cam_target;
  HandEyeResult r = calibrateHandEye(views, options);
  if (r.valid) r.T_end_cam = r.T_end_cam * Q_inv;
  return r;
}

/// AX = XB for X far from a half turn. Tsai-Lenz's tan(theta/2) parameters diverge as X nears
/// 180 degrees, and a fixed camera looking down is close to a half turn from the base frame (a
/// 0.9 deg error from 0.01 deg of noise on the twin). A first solve gives X roughly; the second
/// solves for X Q with Q = R(X)^T, near the identity, where the method is well conditioned.
HandEyeResult solveWellConditioned(const std::vector<HandEyeView>& views,
                                   const HandEyeOptions& options) {
  HandEyeResult first;
  // Exactly a half turn gives no finite first solution: start from a quarter-turned frame then.
  const Eigen::Matrix3d starts[3] = {
      Eigen::Matrix3d::Identity(),
      Eigen::AngleAxisd(0.5 * 3.14159265358979323846, Eigen::Vector3d::UnitX()).toRotationMatrix(),
      Eigen::AngleAxisd(0.5 * 3.14159265358979323846, Eigen::Vector3d::UnitY()).toRotationMatrix()};
  for (const Eigen::Matrix3d& Q0 : starts) {
    first = solveTurned(views, Q0, options);
    if (first.valid || first.reason.find("non-finite") == std::string::npos) break;
  }
  if (!first.valid) return first;
  HandEyeResult second = solveTurned(views, first.T_end_cam.linear().transpose(), options);
  return second.valid ? second : first;
}

}  // namespace

int countDistinctRotations(const std::vector<Eigen::Isometry3d>& T_base_end,
                           double min_angle_rad) {
  std::vector<Eigen::Matrix3d> distinct;
  for (const Eigen::Isometry3d& T : T_base_end) {
    const Eigen::Matrix3d R = T.linear();
    const bool near = std::any_of(distinct.begin(), distinct.end(), [&](const Eigen::Matrix3d& D) {
      return angleOf(D.transpose() * R) < min_angle_rad;
    });
    if (!near) distinct.push_back(R);
  }
  return static_cast<int>(distinct.size());
}

EyeToHandResult calibrateEyeToHand(const std::vector<EyeToHandView>& views,
                                   const EyeToHandOptions& options) {
  EyeToHandResult result;
  // Distinct rotations per board mounting; the best mounting decides.
  std::map<int, std::vector<Eigen::Isometry3d>> poses_by_target;
  for (const EyeToHandView& v : views) poses_by_target[v.target].push_back(v.T_base_end);
  for (const auto& [target, poses] : poses_by_target) {
    result.distinct_rotations =
        std::max(result.distinct_rotations,
                 countDistinctRotations(poses, options.hand_eye.min_pair_rotation_rad));
  }
  if (result.distinct_rotations < 3) {
    result.reason =
        "eye_to_hand needs at least 3 distinct robot rotations of the board (at least " +
                    fmt(options.hand_eye.min_pair_rotation_rad * kRadToDeg, 1) +
                    " deg apart), have " + std::to_string(result.distinct_rotations) + " in " +
                    std::to_string(views.size()) +
                    " posed views: add robot poses that turn the board about two different axes";
    return result;
  }

  // AX = XB on the inverted poses: X = T_base_cam.
  std::vector<HandEyeView> inverted, as_given;
  for (const EyeToHandView& v : views) {
    inverted.push_back({v.T_base_end.inverse(), v.T_cam_board, v.target});
    as_given.push_back({v.T_base_end, v.T_cam_board, v.target});
  }
  result.solve = solveWellConditioned(inverted, options.hand_eye);
  if (!result.solve.valid) {
    result.reason = result.solve.reason;
    return result;
  }
  const Eigen::Isometry3d X = result.solve.T_end_cam;

  // Rotation noise from the mount-independent angle mismatch of each pair.
  double sum_sq = 0.0;
  for (const HandEyePair& p : result.solve.pairs_used) {
    const Eigen::Isometry3d A = inverted[p.j].T_base_end.inverse() * inverted[p.i].T_base_end;
    const Eigen::Isometry3d B = inverted[p.j].T_cam_target * inverted[p.i].T_cam_target.inverse();
    const double d = angleOf(A.linear()) - angleOf(B.linear());
    sum_sq += d * d;
  }
  const double pairs =
      static_cast<double>(std::max<std::size_t>(1, result.solve.pairs_used.size()));
  result.rotation_noise_rad = std::sqrt(sum_sq / pairs);

  const HandEyeResult alternative = solveWellConditioned(as_given, options.hand_eye);
  result.eye_in_hand_valid = alternative.valid;
  result.eye_in_hand_rms_rotation_rad = alternative.rms_rotation_rad;
  result.eye_in_hand_rms_translation_mm = alternative.rms_translation_mm;

  const double noise = std::max(result.rotation_noise_rad, options.min_rotation_noise_rad);
  const double limit = options.max_residual_to_noise * std::sqrt(3.0) * noise;
  if (result.solve.rms_rotation_rad > limit) {
    result.reason = "the robot poses do not fit a fixed camera with the board on the flange: the "
                    "eye_to_hand solution leaves residuals of " +
                    fmt(result.solve.rms_rotation_rad * kRadToDeg, 3) + " deg / " +
                    fmt(result.solve.rms_translation_mm, 2) + " mm RMS over " +
                    std::to_string(result.solve.pairs_used.size()) +
                    " pose pairs, while the pairs' rotation noise allows " +
                    fmt(limit * kRadToDeg, 4) + " deg";
    if (alternative.valid) {
      result.reason += "; read as a sensor on the arm (eye_in_hand) they fit with " +
                       fmt(alternative.rms_rotation_rad * kRadToDeg, 3) + " deg / " +
                       fmt(alternative.rms_translation_mm, 2) + " mm RMS";
      if (alternative.rms_rotation_rad <= limit) result.reason += ": is `mount` right?";
    }
    return result;
  }

  // T_end_board per mounting: mean of T_end_base_i * T_base_cam * T_cam_board_i.
  std::map<int, std::vector<Eigen::Isometry3d>> boards;
  for (const EyeToHandView& v : views) {
    boards[v.target].push_back(v.T_base_end.inverse() * X * v.T_cam_board);
  }
  double sq_t = 0.0, sq_r = 0.0;
  int count = 0;
  for (const auto& [target, list] : boards) {
    if (list.size() < 2) continue;
    const Eigen::Isometry3d mean = meanPose(list);
    result.T_end_board_by_target.emplace_back(target, mean);
    for (const Eigen::Isometry3d& T : list) {
      sq_t += (T.translation() - mean.translation()).squaredNorm();
      const double a = angleOf(mean.linear().transpose() * T.linear());
      sq_r += a * a;
      ++count;
    }
  }
  if (count > 0) {
    result.board_rms_translation_mm = std::sqrt(sq_t / count);
    result.board_rms_rotation_rad = std::sqrt(sq_r / count);
  }
  if (!result.T_end_board_by_target.empty()) {
    result.T_end_board = result.T_end_board_by_target.front().second;
  }
  result.T_base_cam = X;
  result.valid = true;
  return result;
}

}  // namespace lscan::calib
