#include "calib/camera_model.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <limits>

namespace lscan::calib {
namespace {

constexpr int kMaxUndistortIterations = 30;
constexpr double kUndistortTolerance = 1e-14;

/// The radial factor and its derivative with respect to r^2.
struct Radial {
  double factor;
  double d_factor_d_r2;
};

Radial radial(const std::array<double, 8>& k, double r2) {
  const double k1 = k[0], k2 = k[1], k3 = k[4], k4 = k[5], k5 = k[6], k6 = k[7];
  const double num = 1.0 + r2 * (k1 + r2 * (k2 + r2 * k3));
  const double d_num = k1 + r2 * (2.0 * k2 + r2 * 3.0 * k3);
  if (k4 == 0.0 && k5 == 0.0 && k6 == 0.0) return {num, d_num};  // no division for 5 terms
  const double den = 1.0 + r2 * (k4 + r2 * (k5 + r2 * k6));
  const double d_den = k4 + r2 * (2.0 * k5 + r2 * 3.0 * k6);
  const double inv_den = 1.0 / den;
  return {num * inv_den, (d_num * den - num * d_den) * inv_den * inv_den};
}

/// Distorted point and, optionally, its Jacobian d_xd_d_xy (OpenCV's formula, see the header).
Eigen::Vector2d distortWithJacobian(const std::array<double, 8>& k, const Eigen::Vector2d& xy,
                                    Eigen::Matrix2d* d_xd_d_xy) {
  const double x = xy.x(), y = xy.y();
  const double p1 = k[2], p2 = k[3];
  const double r2 = x * x + y * y;
  const Radial rad = radial(k, r2);
  const Eigen::Vector2d xd(x * rad.factor + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
                           y * rad.factor + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y);
  if (d_xd_d_xy != nullptr) {
    // d r2/dx = 2x, d r2/dy = 2y.
    const double cross = 2.0 * x * y * rad.d_factor_d_r2 + 2.0 * p1 * x + 2.0 * p2 * y;
    (*d_xd_d_xy)(0, 0) = rad.factor + 2.0 * x * x * rad.d_factor_d_r2 + 2.0 * p1 * y + 6.0 * p2 * x;
    (*d_xd_d_xy)(0, 1) = cross;
    (*d_xd_d_xy)(1, 0) = cross;
    (*d_xd_d_xy)(1, 1) = rad.factor + 2.0 * y * y * rad.d_factor_d_r2 + 6.0 * p1 * y + 2.0 * p2 * x;
  }
  return xd;
}

/// A lower bound of the radial factor and of d(r radial(r^2))/dr at r^2 = s, from the absolute
/// values of the coefficients. Both bounds decrease with s, so a positive value at s proves the
/// factor and the derivative positive on all of [0, s]: one evaluation instead of a scan.
bool radialBoundPositive(const std::array<double, 8>& k, double s) {
  const double a1 = std::abs(k[0]), a2 = std::abs(k[1]), a3 = std::abs(k[4]);
  const double a4 = std::abs(k[5]), a5 = std::abs(k[6]), a6 = std::abs(k[7]);
  const double num_lo = 1.0 - s * (a1 + s * (a2 + s * a3));
  const double num_hi = 1.0 + s * (a1 + s * (a2 + s * a3));
  // num + 2 s num' = 1 + 3 k1 s + 5 k2 s^2 + 7 k3 s^3.
  const double slope_num_lo = 1.0 - s * (3.0 * a1 + s * (5.0 * a2 + s * 7.0 * a3));
  const double den_lo = 1.0 - s * (a4 + s * (a5 + s * a6));
  const double den_hi = 1.0 + s * (a4 + s * (a5 + s * a6));
  const double d_den_hi = a4 + s * (2.0 * a5 + s * 3.0 * a6);
  if (!(num_lo > 0.0) || !(slope_num_lo > 0.0) || !(den_lo > 0.0)) return false;
  if (d_den_hi == 0.0) return true;  // k4 = k5 = k6 = 0: the bound is slope_num_lo
  // d(r num/den)/dr = (num + 2 s num') / den - 2 s num den' / den^2.
  return slope_num_lo / den_hi - 2.0 * s * num_hi * d_den_hi / (den_lo * den_lo) > 0.0;
}

/// Whether the radial part of the distortion, r -> r * radial(r^2), is increasing on [0, r] and its
/// factor positive: the lens is invertible out to r. Beyond the first fold of a strong distortion
/// further (wrong) preimages exist; this rejects them. Proved by radialBoundPositive for typical
/// lenses inside their field, else checked at kFoldSamples radii.
constexpr int kFoldSamples = 16;
bool radialMonotoneUpTo(const std::array<double, 8>& k, double r2) {
  if (radialBoundPositive(k, r2)) return true;
  for (int i = 1; i <= kFoldSamples; ++i) {
    const double s = r2 * i / kFoldSamples;
    const Radial rad = radial(k, s);
    // d(r radial(r^2))/dr = radial + 2 r^2 d_radial_d_r2.
    if (!(rad.factor > 0.0) || !(rad.factor + 2.0 * s * rad.d_factor_d_r2 > 0.0)) return false;
  }
  return true;
}

/// Newton's method on distort(x) = xd from x0. Converged when |distort(x) - xd|_inf is below
/// kUndistortTolerance * max(1, |xd|_inf), the Jacobian there is orientation-preserving and the
/// radial distortion is monotone out to the solution (it lies on the lens's invertible side, not
/// beyond the fold of a strong distortion).
std::optional<Eigen::Vector2d> undistortFrom(const std::array<double, 8>& k,
                                             const Eigen::Vector2d& xd, Eigen::Vector2d x) {
  if (!xd.allFinite() || !x.allFinite()) return std::nullopt;
  const double tolerance = kUndistortTolerance * std::max(1.0, xd.cwiseAbs().maxCoeff());
  Eigen::Matrix2d J;
  for (int iteration = 0; iteration < kMaxUndistortIterations; ++iteration) {
    const Eigen::Vector2d residual = distortWithJacobian(k, x, &J) - xd;
    if (!residual.allFinite()) return std::nullopt;
    const double det = J(0, 0) * J(1, 1) - J(0, 1) * J(1, 0);
    const bool converged = residual.cwiseAbs().maxCoeff() < tolerance;
    if (converged && (!(det > 0.0) || !radialMonotoneUpTo(k, x.squaredNorm()))) {
      return std::nullopt;
    }
    if (!(std::abs(det) > 1e-300)) return std::nullopt;
    // x -= J^-1 * residual, with the 2x2 inverse written out. Once converged, this last step
    // (quadratic convergence) takes the error from ~1e-14 to rounding level.
    const double inv_det = 1.0 / det;
    x.x() -= (J(1, 1) * residual.x() - J(0, 1) * residual.y()) * inv_det;
    x.y() -= (J(0, 0) * residual.y() - J(1, 0) * residual.x()) * inv_det;
    if (converged) return x;
  }
  return std::nullopt;
}

/// Start of the Newton iteration: one fixed-point step of x = (xd - tangential(xd)) / radial(xd),
/// the first step of OpenCV's undistortPoints. Close to the root for typical lenses.
Eigen::Vector2d initialGuess(const std::array<double, 8>& k, const Eigen::Vector2d& xd) {
  const double x = xd.x(), y = xd.y();
  const double p1 = k[2], p2 = k[3];
  const double r2 = x * x + y * y;
  const double factor = radial(k, r2).factor;
  const Eigen::Vector2d tangential(2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
                                   p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y);
  const Eigen::Vector2d guess = (xd - tangential) / factor;
  // A factor near 0 or negative (far beyond the field) gives a useless start; fall back to xd.
  return (factor > 0.1 && guess.allFinite()) ? guess : xd;
}

}  // namespace

Eigen::Matrix3d CameraModel::K() const {
  Eigen::Matrix3d k;
  k << fx, skew, cx, 0.0, fy, cy, 0.0, 0.0, 1.0;
  return k;
}

int CameraModel::distortionCount() const {
  return distortion_model == DistortionModel::kRational8 ? 8 : 5;
}

bool CameraModel::isValid() const {
  const bool finite =
      std::isfinite(fx) && std::isfinite(fy) && std::isfinite(cx) && std::isfinite(cy) &&
      std::isfinite(skew) &&
      std::all_of(distortion.begin(), distortion.end(), [](double c) { return std::isfinite(c); });
  const bool rational_terms_zero =
      distortion_model == DistortionModel::kRational8 ||
      (distortion[5] == 0.0 && distortion[6] == 0.0 && distortion[7] == 0.0);
  return finite && fx > 0.0 && fy > 0.0 && width > 0 && height > 0 && rational_terms_zero;
}

Eigen::Vector2d distortNormalized(const CameraModel& camera, const Eigen::Vector2d& xy) {
  return distortWithJacobian(camera.distortion, xy, nullptr);
}

Eigen::Matrix2d distortNormalizedJacobian(const CameraModel& camera, const Eigen::Vector2d& xy) {
  Eigen::Matrix2d d_xd_d_xy;
  distortWithJacobian(camera.distortion, xy, &d_xd_d_xy);
  return d_xd_d_xy;
}

std::optional<Eigen::Vector2d> undistortNormalized(const CameraModel& camera,
                                                   const Eigen::Vector2d& xy_distorted) {
  if (!xy_distorted.allFinite()) return std::nullopt;
  return undistortFrom(camera.distortion, xy_distorted,
                       initialGuess(camera.distortion, xy_distorted));
}

Eigen::Vector2d pixelFromNormalized(const CameraModel& camera,
                                    const Eigen::Vector2d& xy_distorted) {
  // Eq. (3): (u, v, 1) = K (xd, yd, 1).
  return {camera.fx * xy_distorted.x() + camera.skew * xy_distorted.y() + camera.cx,
          camera.fy * xy_distorted.y() + camera.cy};
}

Eigen::Vector2d normalizedFromPixel(const CameraModel& camera, const Eigen::Vector2d& uv) {
  // K^-1 for an upper-triangular K.
  const double yd = (uv.y() - camera.cy) / camera.fy;
  return {(uv.x() - camera.cx - camera.skew * yd) / camera.fx, yd};
}

std::optional<Eigen::Vector2d> project(const CameraModel& camera, const Eigen::Vector3d& p_cam_mm) {
  if (!(p_cam_mm.z() > 0.0)) return std::nullopt;
  const Eigen::Vector2d xy(p_cam_mm.x() / p_cam_mm.z(), p_cam_mm.y() / p_cam_mm.z());
  return pixelFromNormalized(camera, distortNormalized(camera, xy));
}

void projectPoints(const CameraModel& camera, std::span<const Eigen::Vector3d> points_cam_mm,
                   std::span<Eigen::Vector2d> uv, std::span<unsigned char> valid) {
  assert(uv.size() == points_cam_mm.size() && valid.size() == points_cam_mm.size());
  for (std::size_t i = 0; i < points_cam_mm.size(); ++i) {
    const std::optional<Eigen::Vector2d> pixel = project(camera, points_cam_mm[i]);
    valid[i] = pixel.has_value() ? 1 : 0;
    if (pixel) uv[i] = *pixel;
  }
}

std::optional<Eigen::Vector3d> unprojectRay(const CameraModel& camera, const Eigen::Vector2d& uv) {
  const std::optional<Eigen::Vector2d> xy =
      undistortNormalized(camera, normalizedFromPixel(camera, uv));
  if (!xy) return std::nullopt;
  return Eigen::Vector3d(xy->x(), xy->y(), 1.0);
}

RayTable::RayTable(const CameraModel& camera)
    : width_(std::max(camera.width, 0)), height_(std::max(camera.height, 0)), complete_(true) {
  xy_.assign(2 * static_cast<std::size_t>(width_) * static_cast<std::size_t>(height_),
             std::numeric_limits<double>::quiet_NaN());
  // Each entry is exactly unprojectRay's value (same start, same iteration), so a lookup at a pixel
  // centre and an exact unprojection agree bit for bit.
  for (int v = 0; v < height_; ++v) {
    for (int u = 0; u < width_; ++u) {
      const std::optional<Eigen::Vector2d> xy =
          undistortNormalized(camera, normalizedFromPixel(camera, Eigen::Vector2d(u, v)));
      if (!xy) {
        complete_ = false;
        continue;
      }
      const std::size_t i = 2 * (static_cast<std::size_t>(v) * width_ + u);
      xy_[i] = xy->x();
      xy_[i + 1] = xy->y();
    }
  }
}

Eigen::Vector2d RayTable::interpolate(double u, double v) const {
  assert(u >= 0.0 && v >= 0.0 && u <= width_ - 1 && v <= height_ - 1);
  // Cell (u0, v0)..(u0+1, v0+1); on the last row / column the cell is the one before it (t = 1).
  const int u0 = std::clamp(static_cast<int>(std::floor(u)), 0, std::max(width_ - 2, 0));
  const int v0 = std::clamp(static_cast<int>(std::floor(v)), 0, std::max(height_ - 2, 0));
  const int u1 = std::min(u0 + 1, width_ - 1);
  const int v1 = std::min(v0 + 1, height_ - 1);
  const double tu = u - u0, tv = v - v0;
  const Eigen::Vector2d top = (1.0 - tu) * at(u0, v0) + tu * at(u1, v0);
  const Eigen::Vector2d bottom = (1.0 - tu) * at(u0, v1) + tu * at(u1, v1);
  return (1.0 - tv) * top + tv * bottom;
}

}  // namespace lscan::calib
