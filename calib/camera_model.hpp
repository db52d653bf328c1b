#pragma once
/// The pinhole camera with skew (the paper's eq. 3) and OpenCV's lens distortion.
///
/// Pixel convention (OpenCV's): (u, v) = (0, 0) is the centre of the top-left pixel, u grows to the
/// right (columns), v grows down (rows). A point p_cam = (x, y, z) in mm, z > 0 in front of the
/// camera, has normalised coordinates (x/z, y/z); distortion maps them to (xd, yd) and
///   u = fx * xd + skew * yd + cx,   v = fy * yd + cy.
/// Distortion, with r^2 = x^2 + y^2 (k4..k6 only for the rational model, else 0):
///   radial = (1 + k1 r^2 + k2 r^4 + k3 r^6) / (1 + k4 r^2 + k5 r^4 + k6 r^6)
///   xd = x * radial + 2 p1 x y + p2 (r^2 + 2 x^2)
///   yd = y * radial + p1 (r^2 + 2 y^2) + 2 p2 x y
/// OpenCV's own functions ignore `skew`; lscan keeps it (paper eq. 3) and writes it into K(0,1).

#include <algorithm>
#include <array>
#include <optional>
#include <span>
#include <vector>

#include <Eigen/Core>

namespace lscan::calib {

enum class DistortionModel {
  kRadialTangential5,  ///< k1 k2 p1 p2 k3 (OpenCV's default 5 coefficients)
  kRational8,          ///< k1 k2 p1 p2 k3 k4 k5 k6 (OpenCV's CALIB_RATIONAL_MODEL)
};

struct CameraModel {
  int width = 0;              ///< image width in pixels
  int height = 0;             ///< image height in pixels
  double fx = 1.0, fy = 1.0;  ///< focal lengths in pixels (the paper's k_x, k_y)
  double cx = 0.0, cy = 0.0;  ///< principal point in pixels (u_0, v_0)
  double skew = 0.0;          ///< the paper's s, K(0,1)
  DistortionModel distortion_model = DistortionModel::kRadialTangential5;
  /// OpenCV order k1 k2 p1 p2 k3 k4 k5 k6; k4..k6 must be 0 for kRadialTangential5.
  std::array<double, 8> distortion{};

  /// The 3x3 intrinsic matrix (eq. 3).
  Eigen::Matrix3d K() const;
  /// Number of meaningful distortion coefficients (5 or 8).
  int distortionCount() const;
  /// True when the intrinsics are finite, fx, fy > 0 and the size positive.
  bool isValid() const;
};

/// Applies lens distortion to undistorted normalised coordinates.
Eigen::Vector2d distortNormalized(const CameraModel& camera, const Eigen::Vector2d& xy);

/// d_xd_d_xy: the 2x2 Jacobian of distortNormalized with respect to the undistorted (x, y).
Eigen::Matrix2d distortNormalizedJacobian(const CameraModel& camera, const Eigen::Vector2d& xy);

/// Inverts distortNormalized by Newton's method (analytic 2x2 Jacobian) to
/// |distort(x) - xy_distorted|_inf < 1e-14 * max(1, |xy_distorted|_inf), then one more step
/// (round trips agree to ~1e-16). Deterministic: the same input always gives the same bits.
/// nullopt when it does not converge within 30 iterations, when the input or result is not finite,
/// or when the solution lies beyond the fold of a strong distortion (det d_xd_d_xy <= 0 there, or
/// the radial part r * radial(r^2) not increasing with a positive factor on [0, r]), i.e. far
/// outside the lens's valid field.
std::optional<Eigen::Vector2d> undistortNormalized(const CameraModel& camera,
                                                   const Eigen::Vector2d& xy_distorted);

/// Pixel of distorted normalised coordinates, and back (K and its inverse, with skew).
Eigen::Vector2d pixelFromNormalized(const CameraModel& camera, const Eigen::Vector2d& xy_distorted);
Eigen::Vector2d normalizedFromPixel(const CameraModel& camera, const Eigen::Vector2d& uv);

/// Projects a point in the camera frame (mm) to a pixel; nullopt when z <= 0.
/// The pixel may lie outside the image: callers check bounds.
std::optional<Eigen::Vector2d> project(const CameraModel& camera, const Eigen::Vector3d& p_cam_mm);

/// Projects many points at once; `valid[i]` is 0 where z <= 0 (then uv[i] is unspecified).
/// Precondition: uv.size() == valid.size() == points_cam_mm.size().
void projectPoints(const CameraModel& camera, std::span<const Eigen::Vector3d> points_cam_mm,
                   std::span<Eigen::Vector2d> uv, std::span<unsigned char> valid);

/// The viewing ray of a pixel, undistorted, as (x, y, 1) in the camera frame; nullopt when
/// undistortion fails.
std::optional<Eigen::Vector3d> unprojectRay(const CameraModel& camera, const Eigen::Vector2d& uv);

/// Undistorted normalised coordinates (x, y) of every pixel centre, computed once per camera, so
/// that whole images unproject by lookup. at(u, v) is bit-identical to unprojectRay at that pixel.
/// Sub-pixel positions interpolate bilinearly; the error is set by the curvature of the lens's
/// undistortion: 2.4e-9 in normalised units (6e-6 px) at worst for the twin's lens on the paper's
/// camera, measured in tests/calib/camera_model_test.cpp. Use unprojectRay where that matters.
class RayTable {
 public:
  explicit RayTable(const CameraModel& camera);

  int width() const { return width_; }
  int height() const { return height_; }
  /// (x, y) of pixel centre (u, v), 0 <= u < width, 0 <= v < height.
  Eigen::Vector2d at(int u, int v) const {
    const std::size_t i = 2 * (static_cast<std::size_t>(v) * width_ + u);
    return {xy_[i], xy_[i + 1]};
  }
  /// Bilinear interpolation at a sub-pixel position; precondition: inside [0, w-1] x [0, h-1].
  Eigen::Vector2d interpolate(double u, double v) const;
  /// interpolate(u, v) in a whole pixel column u (a per-column stripe's points): the weight along
  /// u is then exactly 0 or 1, so the linear interpolation along v alone gives the same bits for
  /// less work. Preconditions: interpolate's, and complete() (a NaN neighbour would not cancel).
  Eigen::Vector2d interpolateInColumn(int u, double v) const {
    const int v0 = std::min(static_cast<int>(v), std::max(height_ - 2, 0));  // floor: v >= 0
    const int v1 = std::min(v0 + 1, height_ - 1);
    const double tv = v - v0;
    return (1.0 - tv) * at(u, v0) + tv * at(u, v1);
  }
  /// Whether every pixel undistorted (false entries hold NaN).
  bool complete() const { return complete_; }
  /// Interleaved x, y per pixel, row-major.
  const std::vector<double>& data() const { return xy_; }

 private:
  int width_;
  int height_;
  bool complete_;
  std::vector<double> xy_;
};

}  // namespace lscan::calib
