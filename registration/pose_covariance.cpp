#include "registration/pose_covariance.hpp"

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <algorithm>
#include <cmath>
#include <numbers>
#include <numeric>
#include <sstream>

namespace lscan::registration {

namespace {

/// One gated scan point at the pose.
struct GatedPoint {
  Eigen::Vector3d p;       // base frame
  Eigen::Vector3d n;       // model normal in the base frame
  Eigen::Vector3d n_own;   // normal of the point's own face (RegistrationModel::planePoint)
  double r = 0.0;          // n . (p - q)
  double w = 0.0;          // robust weight
  std::uint32_t frame = 0;
  std::uint16_t line = 0;
  std::size_t index = 0;  // into the scan
};

/// A 6-vector direction [t; r] of the pose as what a warning names: a rotation or a translation
/// (whichever part dominates), its unit axis, and the 1-sigma of `covariance` along it
/// (translation mm, rotation rad).
struct Direction {
  bool rotation = false;
  Eigen::Vector3d axis;
  double sigma = 0.0;
};

Direction directionOf(const Vector6d& d, const Matrix6d& covariance) {
  Direction out;
  out.rotation = d.tail<3>().norm() > d.head<3>().norm();
  out.axis = (out.rotation ? d.tail<3>() : d.head<3>()).normalized();
  const Eigen::Matrix3d block =
      out.rotation ? covariance.bottomRightCorner<3, 3>() : covariance.topLeftCorner<3, 3>();
  out.sigma = std::sqrt(std::max(0.0, out.axis.dot(block * out.axis)));
  return out;
}

Vector6d gradient(const Eigen::Vector3d& p, const Eigen::Vector3d& n, const Eigen::Vector3d& centre) {
  Vector6d g;
  g.head<3>() = n;
  g.tail<3>() = (p - centre).cross(n);
  return g;
}

Eigen::Matrix3d expRotation(const Eigen::Vector3d& w) {
  const double a = w.norm();
  return a > 0.0 ? Eigen::AngleAxisd(a, w / a).toRotationMatrix() : Eigen::Matrix3d::Identity();
}

/// Autocorrelation of the residuals r (mean removed) at lags 1..: pairs with the same `major`
/// key whose `minor` keys differ by exactly k. `order` sorts the points by (major, minor).
double correlationTime(const std::vector<GatedPoint>& pts, const std::vector<std::size_t>& order,
                       bool along_line, double mean, double variance) {
  if (pts.size() < 10 || !(variance > 0.0)) return 1.0;
  auto major = [&](std::size_t i) -> long {
    return along_line ? static_cast<long>(pts[i].frame) : static_cast<long>(pts[i].line);
  };
  auto minor = [&](std::size_t i) -> long {
    return along_line ? static_cast<long>(pts[i].line) : static_cast<long>(pts[i].frame);
  };
  constexpr long kMinPairs = 30;
  std::vector<double> rho;
  std::vector<long> pairs;
  // Lags are computed while Geyer's sequence may still go on: up to the first pair that is not
  // positive (or lacks pairs); a hard bound keeps a pathological scan from running long.
  const long max_lag = 1000;
  for (long k = 1; k <= max_lag; ++k) {
    double sum = 0.0;
    long count = 0;
    std::size_t j = 0;
    for (std::size_t a = 0; a < order.size(); ++a) {
      const std::size_t i = order[a];
      const long want_major = major(i), want_minor = minor(i) + k;
      if (j < a) j = a;
      while (j < order.size() && (major(order[j]) < want_major ||
                                  (major(order[j]) == want_major && minor(order[j]) < want_minor)))
        ++j;
      if (j < order.size() && major(order[j]) == want_major && minor(order[j]) == want_minor) {
        sum += (pts[i].r - mean) * (pts[order[j]].r - mean);
        ++count;
      }
    }
    rho.push_back(count > 0 ? sum / static_cast<double>(count) / variance : 0.0);
    pairs.push_back(count);
    // Geyer's pairs are (rho0 + rho1), (rho2 + rho3), ...: after an odd lag a pair is complete.
    if (k % 2 == 1) {
      const double pair = (k == 1 ? 1.0 : rho[static_cast<std::size_t>(k - 2)]) + rho.back();
      const long pair_count = k == 1 ? count : std::min(count, pairs[static_cast<std::size_t>(k - 2)]);
      if (!(pair > 0.0) || pair_count < kMinPairs) break;
    }
  }
  return integratedCorrelationTime(rho, pairs, kMinPairs);
}

}  // namespace

bool CalibrationUncertainty::any() const {
  return T_end_cam_rotation_sigma_rad.maxCoeff() > 0.0 ||
         T_end_cam_translation_sigma_mm.maxCoeff() > 0.0 || plane_normal_sigma_rad > 0.0 ||
         plane_distance_sigma_mm > 0.0;
}

CalibrationUncertainty calibrationSigmasFromNames(const std::map<std::string, double>& sigmas) {
  CalibrationUncertainty c;
  auto get = [&](const std::string& name) {
    const auto it = sigmas.find(name);
    return it == sigmas.end() || !std::isfinite(it->second) ? 0.0 : std::max(0.0, it->second);
  };
  const char* axes[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    c.T_end_cam_rotation_sigma_rad[a] = get(std::string("T_end_cam_r") + axes[a] + "_rad");
    c.T_end_cam_translation_sigma_mm[a] = get(std::string("T_end_cam_t") + axes[a] + "_mm");
  }
  c.plane_normal_sigma_rad = get("plane_normal_rad");
  c.plane_distance_sigma_mm = get("plane_distance_mm");
  return c;
}

double integratedCorrelationTime(std::span<const double> rho, std::span<const long> pairs,
                                 long min_pairs) {
  // Gamma_0 = rho0 + rho1 (rho0 = 1), Gamma_m = rho(2m) + rho(2m + 1); tau = -1 + 2 sum Gamma.
  double tau = -1.0;
  for (std::size_t m = 0;; ++m) {
    const std::size_t k_even = 2 * m, k_odd = 2 * m + 1;  // lags
    if (k_odd > rho.size()) break;
    const double even = k_even == 0 ? 1.0 : rho[k_even - 1];
    const long even_pairs = k_even == 0 ? pairs[0] : pairs[k_even - 1];
    const double gamma = even + rho[k_odd - 1];
    if (!(gamma > 0.0) || std::min(even_pairs, pairs[k_odd - 1]) < min_pairs) break;
    tau += 2.0 * gamma;
  }
  return std::max(1.0, tau);
}

Vector6d poseErrorVector(const Eigen::Isometry3d& T, const Eigen::Isometry3d& T_true) {
  Vector6d e;
  e.head<3>() = T_true.translation() - T.translation();
  const Eigen::AngleAxisd aa(Eigen::Matrix3d(T_true.linear() * T.linear().transpose()));
  e.tail<3>() = aa.angle() * aa.axis();
  return e;
}

PoseCovariance poseCovariance(const RegistrationModel& model, const Eigen::Isometry3d& T_base_object,
                              const ScanObservations& scan, const IcpOptions& icp,
                              const CalibrationUncertainty& calibration,
                              const RobotPoseNoise& robot) {
  PoseCovariance out;
  const std::size_t n_scan = scan.points_base_mm.size();
  const bool have_ids = scan.frame.size() == n_scan && scan.line.size() == n_scan;
  const Eigen::Isometry3d T_object_base = T_base_object.inverse();
  const Eigen::Matrix3d R = T_base_object.linear();
  const Eigen::Vector3d t = T_base_object.translation();
  const double gate = std::max(icp.min_correspondence_mm, 2.0 * model.spacing_mm());
  const auto& model_points = model.points_mm();
  const auto& model_normals = model.normals();

  std::vector<GatedPoint> pts;
  pts.reserve(n_scan);
  for (std::size_t i = 0; i < n_scan; ++i) {
    const Eigen::Vector3d& p = scan.points_base_mm[i];
    if (!p.allFinite()) continue;
    if (scan.keep_above_plane &&
        !(scan.keep_above_plane->head<3>().dot(p) - (*scan.keep_above_plane)(3) > 0.0))
      continue;
    const Eigen::Vector3d x = T_object_base * p;
    const int j = model.closestPoint(x);
    if (j < 0) continue;
    const Eigen::Vector3d& q = model_points[static_cast<std::size_t>(j)];
    if ((x - q).squaredNorm() > gate * gate) continue;
    const Eigen::Vector3d& n_obj = model_normals[static_cast<std::size_t>(j)];
    GatedPoint g;
    g.p = p;
    g.n = R * n_obj;
    g.n_own = R * model_normals[static_cast<std::size_t>(model.planePoint(x, j))];
    g.r = n_obj.dot(x - q);
    g.w = robustWeight(icp.kernel, g.r, icp.kernel_scale_mm);
    if (!(g.w > 0.0)) continue;
    g.frame = have_ids ? scan.frame[i] : 0;
    g.line = have_ids ? scan.line[i] : static_cast<std::uint16_t>(0);
    g.index = i;
    pts.push_back(g);
  }
  out.points = static_cast<long>(pts.size());
  if (pts.size() < 12) {
    out.reason = "only " + std::to_string(pts.size()) + " scan points within " +
                 std::to_string(gate) + " mm of the model at the pose (< 12)";
    return out;
  }

  // (a) registration.
  Matrix6d H = Matrix6d::Zero();
  double sum_w = 0.0, sum_wr2 = 0.0, sum_r = 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const GatedPoint& g : pts) {
    const Vector6d gi = gradient(g.p, g.n, t);
    H.noalias() += g.w * gi * gi.transpose();
    sum_w += g.w;
    sum_wr2 += g.w * g.r * g.r;
    sum_r += g.r;
    centroid += g.p;
  }
  const double count = static_cast<double>(pts.size());
  centroid /= count;
  const double s2 = sum_wr2 / std::max(1.0, sum_w - 6.0);
  out.residual_sigma_mm = std::sqrt(s2);
  if (have_ids) {
    const double mean = sum_r / count;
    double variance = 0.0;
    for (const GatedPoint& g : pts) variance += (g.r - mean) * (g.r - mean);
    variance /= count;
    std::vector<std::size_t> order(pts.size());
    std::iota(order.begin(), order.end(), std::size_t{0});
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return pts[a].frame != pts[b].frame ? pts[a].frame < pts[b].frame : pts[a].line < pts[b].line;
    });
    out.tau_line = correlationTime(pts, order, true, mean, variance);
    std::sort(order.begin(), order.end(), [&](std::size_t a, std::size_t b) {
      return pts[a].line != pts[b].line ? pts[a].line < pts[b].line : pts[a].frame < pts[b].frame;
    });
    out.tau_frame = correlationTime(pts, order, false, mean, variance);
  }
  const double tau = out.tau_line * out.tau_frame;
  out.effective_points = count / tau;
  const double diagonal = std::max(1e-9, (model.bounds_hi_mm() - model.bounds_lo_mm()).norm());
  Vector6d prior;
  prior << Eigen::Vector3d::Constant(1.0 / (diagonal * diagonal)),
      Eigen::Vector3d::Constant(1.0 / (std::numbers::pi * std::numbers::pi));
  const double noise = std::max(s2 * tau, 1e-300);
  const Matrix6d information = H / noise + Matrix6d(prior.asDiagonal());
  const Eigen::LDLT<Matrix6d> solver(information);
  out.registration = solver.solve(Matrix6d::Identity());
  out.registration = 0.5 * (out.registration + out.registration.transpose()).eval();
  // The pose's response to a shift dp_i of every point: one Gauss-Newton step from the pose.
  std::vector<Eigen::Vector3d> dp(pts.size());
  auto response = [&]() -> Vector6d {
    Vector6d b = Vector6d::Zero();
    for (std::size_t k = 0; k < pts.size(); ++k) {
      const GatedPoint& g = pts[k];
      b += (g.w * g.n.dot(dp[k])) * gradient(g.p, g.n, t);
    }
    return solver.solve(b / noise);
  };
  const bool have_poses = have_ids && !scan.T_base_end.empty() &&
                          std::all_of(pts.begin(), pts.end(), [&](const GatedPoint& g) {
                            return g.frame < scan.T_base_end.size();
                          });
  auto flangeOf = [&](const GatedPoint& g) -> Eigen::Vector3d {
    return have_poses ? scan.T_base_end[g.frame].translation() : scan.viewpoint_base_mm;
  };

  // (b) calibration: central differences of the re-triangulated points per parameter.
  if (have_poses && calibration.any()) {
    out.calibration_included = true;
    const Eigen::Vector3d n0 = calibration.plane_normal_cam.normalized();
    const Eigen::Vector3d u1 = n0.unitOrthogonal(), u2 = n0.cross(u1);
    std::vector<Eigen::Vector3d> ray(pts.size());
    for (std::size_t k = 0; k < pts.size(); ++k) {
      const Eigen::Isometry3d T_base_cam = scan.T_base_end[pts[k].frame] * calibration.T_end_cam;
      ray[k] = T_base_cam.inverse() * pts[k].p;
    }
    // Parameter j moved by h (its sigma): the point of ray k.
    auto pointAt = [&](std::size_t k, int j, double h) -> Eigen::Vector3d {
      Eigen::Vector3d n = n0;
      double d = calibration.plane_distance_mm;
      Eigen::Isometry3d T_end_cam = calibration.T_end_cam;
      if (j < 3) {
        // The refinement's parametrisation: R = Exp(delta) R, the translation its own block.
        T_end_cam.linear() = expRotation(h * Eigen::Vector3d::Unit(j)) * T_end_cam.linear();
      } else if (j < 6) {
        T_end_cam.translation() += h * Eigen::Vector3d::Unit(j - 3);
      } else if (j < 8) {
        n = (n0 + h * (j == 6 ? u1 : u2)).normalized();
      } else {
        d += h;
      }
      const Eigen::Vector3d& u = ray[k];
      const double denom = n.dot(u);
      const Eigen::Vector3d x = std::abs(denom) > 1e-12 ? Eigen::Vector3d(u * (d / denom)) : u;
      return scan.T_base_end[pts[k].frame] * T_end_cam * x;
    };
    const double sig[9] = {calibration.T_end_cam_rotation_sigma_rad.x(),
                           calibration.T_end_cam_rotation_sigma_rad.y(),
                           calibration.T_end_cam_rotation_sigma_rad.z(),
                           calibration.T_end_cam_translation_sigma_mm.x(),
                           calibration.T_end_cam_translation_sigma_mm.y(),
                           calibration.T_end_cam_translation_sigma_mm.z(),
                           calibration.plane_normal_sigma_rad,
                           calibration.plane_normal_sigma_rad,
                           calibration.plane_distance_sigma_mm};
    for (int j = 0; j < 9; ++j) {
      if (!(sig[j] > 0.0)) continue;
      for (std::size_t k = 0; k < pts.size(); ++k)
        dp[k] = 0.5 * (pointAt(k, j, sig[j]) - pointAt(k, j, -sig[j]));
      const Vector6d xi = response();
      out.calibration += xi * xi.transpose();
    }
  }

  // (c) robot: per axis, each frame's response to a unit error, then the double sum over
  // frames with the error's correlation.
  {
    std::vector<std::uint32_t> frames;
    for (const GatedPoint& g : pts) frames.push_back(g.frame);
    std::sort(frames.begin(), frames.end());
    frames.erase(std::unique(frames.begin(), frames.end()), frames.end());
    const auto F = static_cast<Eigen::Index>(frames.size());
    std::vector<Eigen::Index> slot(pts.size());
    for (std::size_t k = 0; k < pts.size(); ++k)
      slot[k] = std::lower_bound(frames.begin(), frames.end(), pts[k].frame) - frames.begin();
    const bool have_times = have_ids && std::all_of(frames.begin(), frames.end(), [&](std::uint32_t f) {
      return f < scan.frame_t_ns.size();
    });
    // Drift correlation between the frames (all ones: common to the sweep).
    Eigen::MatrixXd K_drift = Eigen::MatrixXd::Ones(F, F);
    if (have_times && robot.drift_period_s > 0.0) {
      const double omega = 2.0 * std::numbers::pi / (robot.drift_period_s * 1e9);
      for (Eigen::Index a = 0; a < F; ++a)
        for (Eigen::Index b = 0; b < F; ++b)
          K_drift(a, b) = std::cos(omega * static_cast<double>(scan.frame_t_ns[frames[a]] -
                                                               scan.frame_t_ns[frames[b]]));
    }
    Eigen::MatrixXd U(6, F);
    for (int axis = 0; axis < 6; ++axis) {
      const double drift = axis < 3 ? robot.drift_translation_sigma_mm : robot.drift_rotation_sigma_rad;
      const double jitter =
          axis < 3 ? robot.jitter_translation_sigma_mm : robot.jitter_rotation_sigma_rad;
      if (!(drift > 0.0) && !(jitter > 0.0)) continue;
      U.setZero();
      for (std::size_t k = 0; k < pts.size(); ++k) {
        const GatedPoint& g = pts[k];
        const Eigen::Vector3d d = axis < 3 ? Eigen::Vector3d(Eigen::Vector3d::Unit(axis))
                                           : Eigen::Vector3d(Eigen::Vector3d::Unit(axis - 3).cross(
                                                 g.p - flangeOf(g)));
        U.col(slot[k]) += (g.w * g.n.dot(d) / noise) * gradient(g.p, g.n, t);
      }
      Matrix6d S = Matrix6d::Zero();
      if (drift > 0.0) S += drift * drift * (U * K_drift * U.transpose());
      if (jitter > 0.0) S += jitter * jitter * (U * U.transpose());
      const Matrix6d M = solver.solve(Matrix6d::Identity());
      out.robot += M * S * M.transpose();
    }
    out.robot = 0.5 * (out.robot + out.robot.transpose()).eval();
  }

  out.covariance = out.registration + out.calibration + out.robot;
  out.sigma = out.covariance.diagonal().cwiseMax(0.0).cwiseSqrt();

  // Weak directions, scaled as the ICP scales them (about the gated points' centroid); the same
  // with the planes of the points' own faces (outlines).
  Matrix6d H_m = Matrix6d::Zero(), H_own = Matrix6d::Zero();
  double radius2 = 0.0;
  for (const GatedPoint& g : pts) {
    const Vector6d gi = gradient(g.p, g.n, centroid);
    H_m.noalias() += g.w * gi * gi.transpose();
    const Vector6d go = gradient(g.p, g.n_own, centroid);
    H_own.noalias() += g.w * go * go.transpose();
    radius2 += (g.p - centroid).squaredNorm();
  }
  const double L = std::sqrt(std::max(radius2 / count, 1e-300));
  H_m.bottomRows<3>() /= L;
  H_m.rightCols<3>() /= L;
  H_own.bottomRows<3>() /= L;
  H_own.rightCols<3>() /= L;
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(H_m);
  const double lmax = eig.eigenvalues()(5);
  for (int e = 0; e < 6; ++e) {
    const double lambda = std::max(eig.eigenvalues()(e), 0.0);
    const double ratio = lmax > 0.0 ? lambda / lmax : 0.0;
    const double share = lambda / count;
    if (ratio >= icp.min_condition_ratio && share >= icp.min_weak_share) continue;
    const auto [rotation, axis, sigma] = directionOf(eig.eigenvectors().col(e), out.covariance);
    std::ostringstream why;
    why.precision(3);
    why << (ratio < icp.min_condition_ratio ? "ill-conditioned: " : "") << "weak direction: "
        << (rotation ? "rotation about (" : "translation along (") << axis.x() << ", " << axis.y()
        << ", " << axis.z() << ") [base frame] held by " << share << " of the points (min "
        << icp.min_weak_share << "), information eigenvalue ratio " << ratio << " (min "
        << icp.min_condition_ratio << "): the scanned surface does not constrain all 6 degrees "
        << "of freedom; 1-sigma there "
        << (rotation ? sigma * 180.0 / std::numbers::pi : sigma) << (rotation ? " deg" : " mm");
    out.warnings.push_back(why.str());
  }
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig_own(H_own);
  for (int e = 0; e < 6; ++e) {
    const double share_own = std::max(eig_own.eigenvalues()(e), 0.0) / count;
    if (share_own >= icp.min_weak_share) continue;
    const Vector6d d = eig_own.eigenvectors().col(e);
    const double share = d.dot(H_m * d) / count;
    if (share < icp.min_weak_share) continue;  // weak with the nearest samples too: named above
    const auto [rotation, axis, sigma] = directionOf(d, out.covariance);
    std::ostringstream why;
    why.precision(3);
    why << "held only by the outlines of faces: "
        << (rotation ? "rotation about (" : "translation along (") << axis.x() << ", " << axis.y()
        << ", " << axis.z() << ") [base frame] is held by " << share_own
        << " of the points on their own faces' planes (" << share
        << " with the planes of their nearest model samples, which near an edge lie on the other "
        << "face); its 1-sigma " << (rotation ? sigma * 180.0 / std::numbers::pi : sigma)
        << (rotation ? " deg" : " mm") << " leaves out where the model's sampling (spacing "
        << model.spacing_mm() << " mm) puts the edges";
    out.warnings.push_back(why.str());
    ++out.outline_directions;
  }
  out.valid = true;
  return out;
}

}  // namespace lscan::registration
