#include "calib/plane_fit.hpp"
#include "calib/dense_solvers.hpp"

#include <Eigen/Dense>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <random>

namespace lscan::calib {
namespace {

void setReason(std::string* reason, const std::string& text) {
  if (reason) *reason = text;
}

struct TlsPlane {
  Eigen::Vector3d normal;
  double distance_mm;
  Eigen::Vector3d singular_values;  ///< of the centred points, descending
  Eigen::Matrix3d V;                ///< right singular vectors (columns), descending
};

/// Total least squares: the plane through the centroid, normal = the right singular vector of the
/// smallest singular value of the centred points. Oriented so that d >= 0.
TlsPlane fitTls(std::span<const Eigen::Vector3d> points, const std::vector<unsigned char>* mask) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  Eigen::Index m = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (mask && !(*mask)[i]) continue;
    centroid += points[i];
    ++m;
  }
  centroid /= static_cast<double>(m);
  Eigen::MatrixXd Q(m, 3);
  Eigen::Index row = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (mask && !(*mask)[i]) continue;
    Q.row(row++) = (points[i] - centroid).transpose();
  }
  const Svd3 svd = svdOfRows(Q);
  TlsPlane plane;
  plane.singular_values = svd.singular_values;
  plane.V = svd.V;
  plane.normal = plane.V.col(2);
  plane.distance_mm = plane.normal.dot(centroid);
  if (plane.distance_mm < 0.0) {
    plane.normal = -plane.normal;
    plane.distance_mm = -plane.distance_mm;
  }
  return plane;
}

int markInliers(std::span<const Eigen::Vector3d> points, const Eigen::Vector3d& n, double d,
                double threshold_mm, std::vector<unsigned char>& mask) {
  int count = 0;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const bool in = std::abs(n.dot(points[i]) - d) <= threshold_mm;
    mask[i] = in ? 1 : 0;
    count += in ? 1 : 0;
  }
  return count;
}

/// Best RANSAC hypothesis (plane through 3 random points), by inlier count.
std::vector<unsigned char> ransacInliers(std::span<const Eigen::Vector3d> points,
                                         const PlaneFitOptions& options) {
  const std::size_t n = points.size();
  std::mt19937_64 rng(options.seed);
  std::uniform_int_distribution<std::size_t> pick(0, n - 1);
  std::vector<unsigned char> best(n, 0), mask(n, 0);
  int best_count = -1;
  int iterations = options.ransac_iterations;
  for (int it = 0; it < iterations; ++it) {
    const std::size_t a = pick(rng), b = pick(rng), c = pick(rng);
    if (a == b || b == c || a == c) continue;
    const Eigen::Vector3d normal = (points[b] - points[a]).cross(points[c] - points[a]);
    const double norm = normal.norm();
    if (!(norm > 0.0)) continue;
    const Eigen::Vector3d unit = normal / norm;
    const int count =
        markInliers(points, unit, unit.dot(points[a]), options.inlier_threshold_mm, mask);
    if (count > best_count) {
      best_count = count;
      best.swap(mask);
      // Adaptive stop: enough samples for 99.9 % confidence at the current inlier ratio.
      const double w = static_cast<double>(count) / static_cast<double>(n);
      const double p_fail = 1.0 - w * w * w;
      if (p_fail <= 0.0) break;
      const double needed = std::log(1e-3) / std::log(p_fail);
      if (needed < it + 1) break;
      iterations = std::min(iterations, static_cast<int>(std::ceil(needed)) + 1);
    }
  }
  return best;
}

}  // namespace

std::optional<PlaneFit> fitLaserPlane(std::span<const Eigen::Vector3d> points_cam_mm,
                                      const PlaneFitOptions& options, std::string* reason) {
  const std::size_t n = points_cam_mm.size();
  if (n < 3) {
    setReason(reason, "need at least 3 points, have " + std::to_string(n));
    return std::nullopt;
  }
  for (const Eigen::Vector3d& p : points_cam_mm) {
    if (!p.allFinite()) {
      setReason(reason, "a point is not finite");
      return std::nullopt;
    }
  }
  const TlsPlane all = fitTls(points_cam_mm, nullptr);
  if (!(all.singular_values(1) > options.collinear_tolerance * all.singular_values(0))) {
    setReason(reason, "the points are collinear (or coincide): a line does not fix a plane");
    return std::nullopt;
  }

  std::vector<unsigned char> mask(n, 1);
  TlsPlane tls = all;
  if (options.use_ransac) {
    mask = ransacInliers(points_cam_mm, options);
    // Final TLS refit on the inliers, re-selecting inliers with the refit until they settle.
    for (int round = 0; round < 5; ++round) {
      const int count = static_cast<int>(std::count(mask.begin(), mask.end(), 1));
      if (count < 3) break;
      tls = fitTls(points_cam_mm, &mask);
      std::vector<unsigned char> next(n, 0);
      markInliers(points_cam_mm, tls.normal, tls.distance_mm, options.inlier_threshold_mm, next);
      if (next == mask) break;
      if (std::count(next.begin(), next.end(), 1) < 3) break;
      mask.swap(next);
    }
  }
  const int inliers = static_cast<int>(std::count(mask.begin(), mask.end(), 1));
  if (inliers < 3 || inliers < options.min_inlier_fraction * static_cast<double>(n)) {
    char buf[128];
    std::snprintf(buf, sizeof buf, "only %d of %zu points lie within %.3f mm of one plane", inliers,
                  n, options.inlier_threshold_mm);
    setReason(reason, buf);
    return std::nullopt;
  }
  if (!(tls.singular_values(1) > options.collinear_tolerance * tls.singular_values(0))) {
    setReason(reason, "the inliers are collinear: a line does not fix a plane");
    return std::nullopt;
  }

  PlaneFit fit;
  fit.plane.normal_cam = tls.normal;
  fit.plane.distance_mm = tls.distance_mm;
  fit.inliers = inliers;
  fit.inlier_mask = std::move(mask);
  // In-plane axes, right-handed with the normal: e0 x e1 = n.
  const Eigen::Vector3d e0 = tls.V.col(0);
  const Eigen::Vector3d e1 = tls.normal.cross(e0);
  fit.tangent_cam.col(0) = e0;
  fit.tangent_cam.col(1) = e1;

  // Residual r = n . p - d; perturbing n -> n + a e0 + b e1, d -> d + delta gives the Jacobian
  // row (e0 . p, e1 . p, -1). Covariance sigma^2 (J^T J)^-1 (Gauss-Newton at the TLS optimum).
  double sum_r2 = 0.0;
  Eigen::Matrix3d JtJ = Eigen::Matrix3d::Zero();
  for (std::size_t i = 0; i < n; ++i) {
    if (!fit.inlier_mask[i]) continue;
    const Eigen::Vector3d& p = points_cam_mm[i];
    const double r = tls.normal.dot(p) - tls.distance_mm;
    sum_r2 += r * r;
    const Eigen::Vector3d J(e0.dot(p), e1.dot(p), -1.0);
    JtJ += J * J.transpose();
  }
  fit.rms_mm = std::sqrt(sum_r2 / inliers);
  if (inliers > 3) {
    const double sigma2 = sum_r2 / (inliers - 3);
    fit.covariance = sigma2 * JtJ.ldlt().solve(Eigen::Matrix3d::Identity());
    const SymmetricEigen2 tilt = symmetricEigen(Eigen::Matrix2d(fit.covariance.topLeftCorner<2, 2>()));
    fit.normal_sigma_rad = std::sqrt(std::max(0.0, tilt.values(1)));
    fit.distance_sigma_mm = std::sqrt(std::max(0.0, fit.covariance(2, 2)));
  }
  return fit;
}

std::optional<PlaneFit> fitLaserPlane(std::span<const Eigen::Vector3d> points_cam_mm,
                                      std::span<const int> view_ids,
                                      std::span<const Eigen::Vector3d> board_normals_cam,
                                      const PlaneFitOptions& options, std::string* reason) {
  assert(view_ids.size() == points_cam_mm.size());
  std::optional<PlaneFit> fit = fitLaserPlane(points_cam_mm, options, reason);
  if (!fit) return fit;
  std::vector<int> inliers_per_view(board_normals_cam.size(), 0);
  for (std::size_t i = 0; i < view_ids.size(); ++i) {
    assert(view_ids[i] >= 0 && static_cast<std::size_t>(view_ids[i]) < board_normals_cam.size());
    if (fit->inlier_mask[i]) ++inliers_per_view[static_cast<std::size_t>(view_ids[i])];
  }
  double widest_rad = 0.0;
  int views_counted = 0;
  for (std::size_t a = 0; a < board_normals_cam.size(); ++a) {
    if (inliers_per_view[a] < options.min_points_per_view) continue;
    ++views_counted;
    for (std::size_t b = a + 1; b < board_normals_cam.size(); ++b) {
      if (inliers_per_view[b] < options.min_points_per_view) continue;
      const double c =
          std::abs(board_normals_cam[a].normalized().dot(board_normals_cam[b].normalized()));
      widest_rad = std::max(widest_rad, std::acos(std::min(1.0, c)));
    }
  }
  if (views_counted < 2 || widest_rad < options.min_board_angle_rad) {
    char buf[200];
    std::snprintf(buf, sizeof buf,
                  "the stripe points come from %d view(s) whose boards differ by at most %.2f deg "
                  "(need 2 views >= %.2f deg apart): add a view with the board tilted",
                  views_counted, widest_rad * 57.295779513082320877,
                  options.min_board_angle_rad * 57.295779513082320877);
    setReason(reason, buf);
    return std::nullopt;
  }
  return fit;
}

std::optional<PaperPlane> fitPaperPlane(std::span<const Eigen::Vector3d> points_cam_mm,
                                        std::string* reason) {
  if (points_cam_mm.size() < 3) {
    setReason(reason, "need at least 3 points, have " + std::to_string(points_cam_mm.size()));
    return std::nullopt;
  }
  // Eq. (13): rows (x, y, 1), right-hand side z; eq. (14): x = (A^T A)^-1 A^T b.
  Eigen::Matrix3d AtA = Eigen::Matrix3d::Zero();
  Eigen::Vector3d Atb = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points_cam_mm) {
    const Eigen::Vector3d row(p.x(), p.y(), 1.0);
    AtA += row * row.transpose();
    Atb += row * p.z();
  }
  const Eigen::Vector3d ev = symmetricEigen(AtA).values;  // ascending
  if (!AtA.allFinite() || !(ev(0) > 1e-12 * ev(2))) {
    setReason(reason,
              "rank(A) < 3 in eq. (13): the points are collinear or the plane is parallel to z");
    return std::nullopt;
  }
  const Eigen::Vector3d l = AtA.ldlt().solve(Atb);
  return PaperPlane{l(0), l(1), l(2)};
}

BoardPlanePoints pointsOnBoardPlane(const CameraModel& camera,
                                    const Eigen::Isometry3d& T_cam_target,
                                    std::span<const Eigen::Vector2d> pixels_uv,
                                    double min_ray_board_angle_rad) {
  BoardPlanePoints out;
  out.points_cam_mm.reserve(pixels_uv.size());
  out.source_index.reserve(pixels_uv.size());
  // Board plane in the camera frame (eq. 9, third row): a . p = a . t with a the target's z axis.
  const Eigen::Vector3d a = T_cam_target.linear().col(2);
  const double a_dot_t = a.dot(T_cam_target.translation());
  const double min_sin = std::sin(min_ray_board_angle_rad);
  for (std::size_t i = 0; i < pixels_uv.size(); ++i) {
    const std::optional<Eigen::Vector3d> ray = unprojectRay(camera, pixels_uv[i]);
    if (!ray) continue;
    const double a_dot_r = a.dot(*ray);
    if (!(std::abs(a_dot_r) > min_sin * ray->norm())) continue;
    const double z = a_dot_t / a_dot_r;  // eq. (10) with the undistorted ray
    if (!(z > 0.0)) continue;
    out.points_cam_mm.push_back(*ray * z);
    out.source_index.push_back(i);
  }
  return out;
}

}  // namespace lscan::calib
