#pragma once
/// Laser-plane fitting (the paper's section III-C) and the stripe points it is fitted to.
///
/// fitLaserPlane: total least squares (the plane through the centroid whose normal is the
/// smallest singular direction of the centred points) inside RANSAC, then a final TLS refit on
/// the inliers. fitPaperPlane: the paper's ordinary least squares of eqs. (12)-(14),
/// z = l1 x + l2 y + l3, kept as the baseline (it minimises errors in z, not distances).
/// pointsOnBoardPlane: stripe pixels -> camera-frame points on the board plane z_target = 0
/// (eqs. 8-10, generalised to lens distortion by undistorting the ray first).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "calib/camera_model.hpp"
#include "calib/laser_plane.hpp"

namespace lscan::calib {

struct PlaneFitOptions {
  bool use_ransac = true;
  double inlier_threshold_mm = 0.1;  ///< |signed distance| below this counts as an inlier
  int ransac_iterations = 500;
  std::uint64_t seed = 42;  ///< fixed seed: the same input always gives the same fit
  /// Fewer inliers than this fraction of the input -> no fit.
  double min_inlier_fraction = 0.5;
  /// Points are collinear when the second singular value of the centred points is below this
  /// fraction of the first.
  double collinear_tolerance = 1e-6;
  /// For the per-view overload: at least two views with inliers whose board normals differ by
  /// at least this angle (one stripe per board is a line; parallel boards only add parallel lines).
  double min_board_angle_rad = 0.0872665;  ///< 5 degrees
  int min_points_per_view = 2;             ///< inliers a view needs to count in that check
};

struct PlaneFit {
  LaserPlane plane;     ///< |n| = 1, d >= 0, camera frame
  double rms_mm = 0.0;  ///< RMS point-to-plane distance of the inliers
  int inliers = 0;
  std::vector<unsigned char> inlier_mask;  ///< one entry per input point, 1 = inlier
  /// First-order covariance of (tilt about tangent_cam.col(0) [rad], tilt about
  /// tangent_cam.col(1) [rad], distance [mm]): sigma^2 (J^T J)^-1 with the residual
  /// r = n . p - d, sigma^2 = sum r^2 / (inliers - 3). Assumes independent isotropic noise.
  Eigen::Matrix3d covariance = Eigen::Matrix3d::Zero();
  Eigen::Matrix<double, 3, 2> tangent_cam = Eigen::Matrix<double, 3, 2>::Zero();  ///< in-plane axes
  double normal_sigma_rad = 0.0;  ///< 1-sigma tilt of the normal (largest direction)
  double distance_sigma_mm = 0.0;
};

/// TLS plane inside RANSAC. nullopt with `reason` (if given) when there are fewer than 3 points,
/// the points are collinear or not finite, or too few inliers.
std::optional<PlaneFit> fitLaserPlane(std::span<const Eigen::Vector3d> points_cam_mm,
                                      const PlaneFitOptions& options = {},
                                      std::string* reason = nullptr);

/// As above, and checks the stripe geometry: view_ids[i] is point i's view (0 <= id <
/// board_normals_cam.size()), board_normals_cam[id] that view's board normal (camera frame,
/// e.g. T_cam_target.linear().col(2)). nullopt when the inliers do not come from at least two
/// views with non-parallel boards. Precondition: view_ids.size() == points_cam_mm.size().
std::optional<PlaneFit> fitLaserPlane(std::span<const Eigen::Vector3d> points_cam_mm,
                                      std::span<const int> view_ids,
                                      std::span<const Eigen::Vector3d> board_normals_cam,
                                      const PlaneFitOptions& options = {},
                                      std::string* reason = nullptr);

/// The paper's eqs. (12)-(14): x = (A^T A)^-1 A^T b with rows (x, y, 1) and b = z, solved as
/// written (normal equations). nullopt when rank(A) < 3 or the plane is parallel to z.
std::optional<PaperPlane> fitPaperPlane(std::span<const Eigen::Vector3d> points_cam_mm,
                                        std::string* reason = nullptr);

/// Stripe pixels on the board of one view -> camera-frame points (mm): the undistorted ray
/// r = (x, y, 1) meets the board plane a . p = a . t, with a = T_cam_target.linear().col(2) and
/// t = T_cam_target.translation(), at p = r (a . t) / (a . r) (eq. 10). Pixels whose ray fails
/// to undistort, is within min_ray_board_angle_rad of the board plane, or hits it behind the
/// camera are dropped; source_index says which input pixel each point came from.
struct BoardPlanePoints {
  std::vector<Eigen::Vector3d> points_cam_mm;
  std::vector<std::size_t> source_index;
};
BoardPlanePoints pointsOnBoardPlane(const CameraModel& camera,
                                    const Eigen::Isometry3d& T_cam_target,
                                    std::span<const Eigen::Vector2d> pixels_uv,
                                    double min_ray_board_angle_rad = 0.0174533);

}  // namespace lscan::calib
