#include "calib/hand_eye.hpp"
#include "calib/dense_solvers.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <string>

namespace lscan::calib {
namespace {

constexpr double kRadToDeg = 57.295779513082320877;

Eigen::Matrix3d skew(const Eigen::Vector3d& v) {
  Eigen::Matrix3d S;
  S << 0.0, -v.z(), v.y(), v.z(), 0.0, -v.x(), -v.y(), v.x(), 0.0;
  return S;
}

/// Unit quaternion of R with w >= 0, so that the vector part is sin(theta/2) * axis with theta in
/// [0, pi] for every rotation (both members of a pair then use the same sign convention).
Eigen::Quaterniond positiveQuaternion(const Eigen::Matrix3d& R) {
  Eigen::Quaterniond q(R);
  q.normalize();
  if (q.w() < 0.0) q.coeffs() = -q.coeffs();
  return q;
}

double angleOf(const Eigen::Matrix3d& R) {
  const Eigen::Quaterniond q = positiveQuaternion(R);
  return 2.0 * std::atan2(q.vec().norm(), q.w());
}

/// Tsai & Lenz's modified Rodrigues vector P = 2 sin(theta/2) * axis.
Eigen::Vector3d modifiedRodrigues(const Eigen::Matrix3d& R) {
  return 2.0 * positiveQuaternion(R).vec();
}

Eigen::Isometry3d motionA(const std::vector<HandEyeView>& views, int i, int j) {
  // Eq. (17) of the paper / Tsai & Lenz eq. (6): flange motion from pose i to pose j.
  return views[j].T_base_end.inverse() * views[i].T_base_end;
}

Eigen::Isometry3d motionB(const std::vector<HandEyeView>& views, int i, int j) {
  // Eq. (17) / Tsai & Lenz eq. (7): camera motion from view i to view j.
  return views[j].T_cam_target * views[i].T_cam_target.inverse();
}

std::string formatAxis(const Eigen::Vector3d& a) {
  char buf[96];
  std::snprintf(buf, sizeof buf, "(%.2f, %.2f, %.2f)", a.x(), a.y(), a.z());
  return buf;
}

struct AxisSpread {
  double spread_rad = 0.0;
  Eigen::Vector3d dominant = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d weakest = Eigen::Vector3d::UnitX();
  int count = 0;
};

/// Spread of the unit flange rotation axes of the pairs (end frame), skipping pairs below
/// min_rotation_rad whose axes are mostly noise.
AxisSpread axisSpread(const std::vector<HandEyeView>& views, const std::vector<HandEyePair>& pairs,
                      double min_rotation_rad) {
  AxisSpread s;
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  for (const HandEyePair& p : pairs) {
    const Eigen::Vector3d P = modifiedRodrigues(motionA(views, p.i, p.j).rotation());
    if (p.rotation_rad < min_rotation_rad || P.norm() == 0.0) continue;
    const Eigen::Vector3d a = P.normalized();
    M += a * a.transpose();
    ++s.count;
  }
  if (s.count == 0) return s;
  const SymmetricEigen3 eig = symmetricEigen(M);  // ascending eigenvalues
  const Eigen::Vector3d l = eig.values.cwiseMax(0.0);
  s.dominant = eig.vectors.col(2);
  s.weakest = eig.vectors.col(0);
  s.spread_rad = l(2) > 0.0 ? 2.0 * std::atan(std::sqrt(l(1) / l(2))) : 0.0;
  return s;
}

std::vector<HandEyePair> allPairsOneGroup(const std::vector<HandEyeView>& views) {
  std::vector<HandEyePair> pairs;
  for (int i = 0; i < static_cast<int>(views.size()); ++i) {
    for (int j = i + 1; j < static_cast<int>(views.size()); ++j) {
      HandEyePair p;
      p.i = i;
      p.j = j;
      p.rotation_rad = angleOf(motionA(views, i, j).rotation());
      pairs.push_back(p);
    }
  }
  return pairs;
}

/// Conditioning of Tsai & Lenz eq. (12)'s stacked matrix [skew(Pg_ij + Pc_ij)].
void rotationSystemConditioning(const std::vector<HandEyeView>& views,
                                const std::vector<HandEyePair>& pairs, HandEyeResult& result) {
  if (pairs.empty()) return;
  Eigen::MatrixXd S(3 * pairs.size(), 3);
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const Eigen::Vector3d Pg = modifiedRodrigues(motionA(views, pairs[k].i, pairs[k].j).rotation());
    const Eigen::Vector3d Pc = modifiedRodrigues(motionB(views, pairs[k].i, pairs[k].j).rotation());
    S.block<3, 3>(3 * k, 0) = skew(Pg + Pc);
  }
  const Eigen::Vector3d sv = svdOfRows(S).singular_values;
  result.rotation_system_min_singular = sv(2);
  result.rotation_system_condition =
      sv(2) > 0.0 ? sv(0) / sv(2) : std::numeric_limits<double>::infinity();
}

/// Tsai & Lenz (1989), on the given pairs. Rotation: eq. (12) skew(Pg + Pc) P'cg = Pc - Pg in
/// linear least squares, P'cg = tan(theta/2) * axis; eq. (14) Pcg = 2 P'cg / sqrt(1 + |P'cg|^2),
/// i.e. the unit quaternion (1, P'cg) / sqrt(1 + |P'cg|^2). Translation: eq. (15)
/// (Rg - I) Tcg = Rcg Tc - Tg in linear least squares. Fails for a 180-degree rotation of X.
Eigen::Isometry3d solveTsaiLenz(const std::vector<HandEyeView>& views,
                                const std::vector<HandEyePair>& pairs) {
  const Eigen::Index rows = 3 * static_cast<Eigen::Index>(pairs.size());
  Eigen::MatrixXd S(rows, 3);
  Eigen::VectorXd r(rows);
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const Eigen::Vector3d Pg = modifiedRodrigues(motionA(views, pairs[k].i, pairs[k].j).rotation());
    const Eigen::Vector3d Pc = modifiedRodrigues(motionB(views, pairs[k].i, pairs[k].j).rotation());
    S.block<3, 3>(3 * k, 0) = skew(Pg + Pc);
    r.segment<3>(3 * k) = Pc - Pg;
  }
  const Eigen::Vector3d P_prime = leastSquares3(S, r);
  const Eigen::Quaterniond q(1.0, P_prime.x(), P_prime.y(), P_prime.z());
  const Eigen::Matrix3d R_end_cam = q.normalized().toRotationMatrix();

  Eigen::MatrixXd C(rows, 3);
  Eigen::VectorXd d(rows);
  for (std::size_t k = 0; k < pairs.size(); ++k) {
    const Eigen::Isometry3d A = motionA(views, pairs[k].i, pairs[k].j);
    const Eigen::Isometry3d B = motionB(views, pairs[k].i, pairs[k].j);
    C.block<3, 3>(3 * k, 0) = A.rotation() - Eigen::Matrix3d::Identity();
    d.segment<3>(3 * k) = R_end_cam * B.translation() - A.translation();
  }
  const Eigen::Vector3d t_end_cam = leastSquares3(C, d);

  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  X.linear() = R_end_cam;
  X.translation() = t_end_cam;
  return X;
}

cv::Mat toCvRotation(const Eigen::Isometry3d& T) {
  cv::Mat R(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R.at<double>(r, c) = T.linear()(r, c);
  return R;
}

cv::Mat toCvTranslation(const Eigen::Isometry3d& T) {
  cv::Mat t(3, 1, CV_64F);
  for (int r = 0; r < 3; ++r) t.at<double>(r, 0) = T.translation()(r);
  return t;
}

cv::HandEyeCalibrationMethod toCvMethod(HandEyeMethod method) {
  switch (method) {
    case HandEyeMethod::kOpenCvPark:
      return cv::CALIB_HAND_EYE_PARK;
    case HandEyeMethod::kOpenCvHoraud:
      return cv::CALIB_HAND_EYE_HORAUD;
    case HandEyeMethod::kOpenCvAndreff:
      return cv::CALIB_HAND_EYE_ANDREFF;
    case HandEyeMethod::kOpenCvDaniilidis:
      return cv::CALIB_HAND_EYE_DANIILIDIS;
    case HandEyeMethod::kOpenCvTsai:
    case HandEyeMethod::kTsaiLenz:
      break;
  }
  return cv::CALIB_HAND_EYE_TSAI;
}

/// cv::calibrateHandEye: gripper2base = T_base_end, target2cam = T_cam_target, and its output
/// cam2gripper = T_end_cam. nullopt-like: returns false when OpenCV throws or gives non-finite.
bool solveOpenCv(const std::vector<HandEyeView>& views, HandEyeMethod method,
                 Eigen::Isometry3d& T_end_cam, std::string& error) {
  std::vector<cv::Mat> R_gripper2base, t_gripper2base, R_target2cam, t_target2cam;
  for (const HandEyeView& v : views) {
    R_gripper2base.push_back(toCvRotation(v.T_base_end));
    t_gripper2base.push_back(toCvTranslation(v.T_base_end));
    R_target2cam.push_back(toCvRotation(v.T_cam_target));
    t_target2cam.push_back(toCvTranslation(v.T_cam_target));
  }
  cv::Mat R_cam2gripper, t_cam2gripper;
  try {
    cv::calibrateHandEye(R_gripper2base, t_gripper2base, R_target2cam, t_target2cam, R_cam2gripper,
                         t_cam2gripper, toCvMethod(method));
  } catch (const cv::Exception& e) {
    error = std::string("cv::calibrateHandEye failed: ") + e.what();
    return false;
  }
  Eigen::Matrix3d R;
  Eigen::Vector3d t;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) R(r, c) = R_cam2gripper.at<double>(r, c);
    t(r) = t_cam2gripper.at<double>(r, 0);
  }
  if (!R.allFinite() || !t.allFinite()) {
    error = "cv::calibrateHandEye returned a non-finite solution";
    return false;
  }
  // Re-orthonormalise (OpenCV's methods return a rotation only to rounding).
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d Rn = svd.matrixU() * svd.matrixV().transpose();
  if (Rn.determinant() < 0.0) {
    error = "cv::calibrateHandEye returned a reflection";
    return false;
  }
  T_end_cam = Eigen::Isometry3d::Identity();
  T_end_cam.linear() = Rn;
  T_end_cam.translation() = t;
  return true;
}

std::string suggestion(const AxisSpread& s) {
  return "add a pose whose flange rotation (>= 15 deg) is about the end-frame axis " +
         formatAxis(s.weakest) + ", perpendicular to the axis the poses rotate about so far " +
         formatAxis(s.dominant);
}

}  // namespace

void evaluateHandEyePairs(const std::vector<HandEyeView>& views, const Eigen::Isometry3d& T_end_cam,
                          std::vector<HandEyePair>& pairs) {
  for (HandEyePair& p : pairs) {
    const Eigen::Isometry3d AX = motionA(views, p.i, p.j) * T_end_cam;
    const Eigen::Isometry3d XB = T_end_cam * motionB(views, p.i, p.j);
    p.residual_rotation_rad = angleOf(AX.rotation().transpose() * XB.rotation());
    p.residual_translation_mm = (AX.translation() - XB.translation()).norm();
  }
}

std::vector<HandEyePair> selectHandEyePairs(const std::vector<HandEyeView>& views,
                                            const HandEyeOptions& options) {
  std::vector<HandEyePair> pairs;
  const int n = static_cast<int>(views.size());
  for (int i = 0; i < n; ++i) {
    for (int j = i + 1; j < n; ++j) {
      if (views[i].target != views[j].target) continue;
      HandEyePair p;
      p.i = i;
      p.j = j;
      p.rotation_rad = angleOf(motionA(views, i, j).rotation());
      if (p.rotation_rad >= options.min_pair_rotation_rad) pairs.push_back(p);
    }
  }
  // Largest flange rotation first (the paper's Fig. 4), ties by index for determinism.
  std::stable_sort(pairs.begin(), pairs.end(), [](const HandEyePair& a, const HandEyePair& b) {
    return a.rotation_rad > b.rotation_rad;
  });
  if (options.max_pairs > 0 && static_cast<int>(pairs.size()) > options.max_pairs)
    pairs.resize(static_cast<std::size_t>(options.max_pairs));
  std::sort(pairs.begin(), pairs.end(), [](const HandEyePair& a, const HandEyePair& b) {
    return a.i != b.i ? a.i < b.i : a.j < b.j;
  });
  return pairs;
}

HandEyeResult calibrateHandEye(const std::vector<HandEyeView>& views,
                               const HandEyeOptions& options) {
  HandEyeResult result;
  std::map<int, int> views_per_target;
  for (const HandEyeView& v : views) ++views_per_target[v.target];
  int most_poses = 0;
  for (const auto& [target, count] : views_per_target) most_poses = std::max(most_poses, count);
  const bool use_opencv = options.method != HandEyeMethod::kTsaiLenz;

  if (use_opencv && views_per_target.size() > 1) {
    result.reason = "OpenCV's hand-eye methods take views of one target placement; got " +
                    std::to_string(views_per_target.size()) + " placements";
    return result;
  }

  // The pairs the solution is evaluated on (and, for Tsai-Lenz, solved from).
  result.pairs_used = use_opencv ? allPairsOneGroup(views) : selectHandEyePairs(views, options);
  const std::vector<HandEyePair>& diagnostic_pairs = result.pairs_used;
  const AxisSpread spread = axisSpread(views, diagnostic_pairs, options.min_pair_rotation_rad);
  result.axis_spread_rad = spread.spread_rad;
  result.weakest_axis_end = spread.count > 0 ? spread.weakest : Eigen::Vector3d::Zero();
  rotationSystemConditioning(views, result.pairs_used, result);

  char buf[160];
  if (most_poses < 3) {
    result.reason =
        "need at least 3 robot poses of one target placement, have " + std::to_string(most_poses);
    if (spread.count > 0) result.reason += "; " + suggestion(spread);
    return result;
  }
  int rotating_pairs = 0;
  for (const HandEyePair& p : diagnostic_pairs)
    if (p.rotation_rad >= options.min_pair_rotation_rad) ++rotating_pairs;
  if (rotating_pairs < 2) {
    std::snprintf(buf, sizeof buf, "only %d pose pairs rotate the flange by >= %.1f deg (need 2)",
                  rotating_pairs, options.min_pair_rotation_rad * kRadToDeg);
    result.reason = buf;
    result.reason += spread.count > 0
                         ? "; " + suggestion(spread)
                         : std::string(
                               "; add poses that rotate the flange by >= 15 deg about two "
                               "non-parallel axes");
    return result;
  }
  if (spread.spread_rad < options.min_axis_spread_rad) {
    std::snprintf(buf, sizeof buf,
                  "the flange rotation axes are nearly parallel (spread %.2f deg < %.2f deg): ",
                  spread.spread_rad * kRadToDeg, options.min_axis_spread_rad * kRadToDeg);
    result.reason = buf + suggestion(spread);
    return result;
  }

  Eigen::Isometry3d X = Eigen::Isometry3d::Identity();
  if (use_opencv) {
    std::string error;
    if (!solveOpenCv(views, options.method, X, error)) {
      result.reason = error;
      return result;
    }
  } else {
    X = solveTsaiLenz(views, result.pairs_used);
    if (!X.matrix().allFinite()) {
      result.reason = "Tsai-Lenz gave a non-finite solution (X rotating by 180 deg?)";
      return result;
    }
  }

  evaluateHandEyePairs(views, X, result.pairs_used);
  double sum_r = 0.0, sum_t = 0.0;
  for (const HandEyePair& p : result.pairs_used) {
    sum_r += p.residual_rotation_rad * p.residual_rotation_rad;
    sum_t += p.residual_translation_mm * p.residual_translation_mm;
    result.max_rotation_rad = std::max(result.max_rotation_rad, p.residual_rotation_rad);
    result.max_translation_mm = std::max(result.max_translation_mm, p.residual_translation_mm);
  }
  const double n = static_cast<double>(result.pairs_used.size());
  result.rms_rotation_rad = std::sqrt(sum_r / n);
  result.rms_translation_mm = std::sqrt(sum_t / n);
  result.T_end_cam = X;
  result.valid = true;
  return result;
}

Eigen::Isometry3d meanPose(const std::vector<Eigen::Isometry3d>& poses) {
  Eigen::Vector3d t = Eigen::Vector3d::Zero();
  Eigen::Vector4d q_sum = Eigen::Vector4d::Zero();
  const Eigen::Quaterniond q0(poses.front().linear());
  for (const auto& T : poses) {
    t += T.translation();
    Eigen::Quaterniond q(T.linear());
    if (q.dot(q0) < 0) q.coeffs() = -q.coeffs();
    q_sum += q.coeffs();
  }
  Eigen::Isometry3d mean = Eigen::Isometry3d::Identity();
  mean.translation() = t / static_cast<double>(poses.size());
  mean.linear() = Eigen::Quaterniond(q_sum.normalized()).toRotationMatrix();
  return mean;
}

}  // namespace lscan::calib
