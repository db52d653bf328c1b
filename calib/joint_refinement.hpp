#pragma once
/// Joint refinement of the whole sensor model, and its uncertainty: where lscan goes past the
/// paper, which solves camera, laser plane and hand-eye one after another.
///
/// One least-squares problem (Ceres, Levenberg-Marquardt) over
///   intrinsics (fx, fy, cx, cy), distortion, T_end_cam, the laser plane (unit normal n, d),
///   T_base_target of every placement seen from several robot poses (the paper's step 2),
///   T_cam_target of every other view (the paper's step 1: one robot pose, several placements),
///   and a small correction of each reported robot pose (robot pose error is real: UR5
///   repeatability is 0.1 mm), held near zero by a prior of the stated robot accuracy,
/// minimising together, each whitened by its noise level and under a Huber loss:
///   - board-feature reprojection error (px): for a posed view
///       T_cam_target = (T_base_end * dT_i * T_end_cam)^-1 * T_base_target,
///   - stripe-point-to-laser-plane distance (mm): the stripe pixel's undistorted ray meets the
///     view's board plane at p; residual n . p - d (eqs. 8-11 of the paper, jointly),
///   - the robot-pose priors.
/// The noise levels are estimated from the residuals (feature and stripe noise: robust spreads,
/// two rounds; the robot's pose accuracy: variance components from the pose corrections and their
/// redundancy, iterated to convergence), and the covariance is the inverse Gauss-Newton Hessian
/// at the solution, so the reported 1-sigma values follow the data.
/// Poses are parametrised by rotation vectors; rotation sigmas are reported as small rotations
/// about the axes of the left frame (the end frame for T_end_cam).
///
/// Eye-to-hand (initial.mount == Mount::kEyeToHand: the camera fixed, the board on the flange):
/// the same problem with T_base_cam in place of T_end_cam and T_end_board (the board in the
/// flange, per board mounting `target`) in place of T_base_target; a posed view's board is
///   T_cam_board = T_base_cam^-1 * T_base_end * dT_i * T_end_board,
/// with the same pose corrections dT_i and priors. Then the T_end_cam fields of JointSigmas are
/// those of T_base_cam (rotations about base-frame axes), point_end_mm is in the base frame, and
/// JointRefinementResult::T_base_target holds T_end_board.

#include <array>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "calib/camera_model.hpp"
#include "calib/camera_prior.hpp"
#include "calib/laser_plane.hpp"
#include "calib/sensor_model.hpp"

namespace lscan::calib {

/// One view's observations and starting pose.
struct JointView {
  int view = 0;    ///< caller's id
  int target = 0;  ///< placement id
  std::optional<Eigen::Isometry3d> T_base_end;  ///< reported robot pose (mm)
  std::vector<Eigen::Vector2d> features_px;     ///< board features, same order as board points
  /// Partial views (ChArUco): the index into board_points_target_mm of each feature; empty:
  /// features_px[f] is board point f.
  std::vector<int> feature_ids;
  Eigen::Isometry3d T_cam_target = Eigen::Isometry3d::Identity();  ///< starting value
  std::vector<Eigen::Vector2d> stripe_px;  ///< laser stripe pixels that lie on the board
};

struct JointRefinementInput {
  SensorModel initial;  ///< closed-form camera, laser plane and T_end_cam (or T_base_cam)
  std::vector<Eigen::Vector3d> board_points_target_mm;  ///< feature positions, z = 0
  std::vector<JointView> views;
  /// Starting T_base_target per placement (placements seen from >= 2 robot poses); a missing one
  /// is computed from the first view of the placement.
  std::vector<std::pair<int, Eigen::Isometry3d>> T_base_target;
};

struct JointRefinementOptions {
  bool refine_intrinsics = true;
  bool refine_distortion = true;
  /// Hold k3 (and k4..k6) at their initial values; on by default like
  /// CameraCalibrationOptions::fix_k3 (k3 is poorly observable with long lenses).
  bool fix_k3 = true;
  bool zero_tangential = false;  ///< hold p1, p2 at their initial values
  /// Distortion coefficients held at their initial values, OpenCV order k1 k2 p1 p2 k3 k4 k5 k6
  /// (in addition to fix_k3 and zero_tangential).
  std::array<bool, 8> fix_distortion{};
  /// Prior on the intrinsics: one residual (value - prior) / sigma per parameter with a sigma.
  std::optional<CameraPrior> prior;
  /// Starting noise levels; re-estimated from the residuals (0: take them from the data).
  double feature_sigma_px = 0.0;
  double stripe_sigma_mm = 0.0;
  /// Robot pose accuracy per axis (the prior on the pose corrections); 0 treats poses as exact
  /// (no corrections, nothing estimated). With estimate_robot_sigma (the default) these are only
  /// starting values: the refinement estimates both from the data (variance components, below);
  /// with estimate_robot_sigma false they are used as given (an explicit override).
  double robot_translation_sigma_mm = 0.05;
  double robot_rotation_sigma_rad = 8.7266e-5;  ///< 0.005 degree
  /// Variance-component estimation of the robot's pose accuracy (Foerstner's iteration): after
  /// each solve, the redundancy of the translation and of the rotation group of the pose
  /// corrections, r_g = n_g - tr(N^-1 N_g) (the group's observations minus what the parameters
  /// absorb; N the whitened Gauss-Newton normal matrix, N_g its part from the group), then both
  /// sigmas scaled by one factor f, f^2 = (sum of the whitened squared corrections of both
  /// groups) / (r_t + r_r), and solved again, until f is within 1 % of 1 (at most
  /// robot_sigma_rounds solves). One factor keeps the ratio of the starting values (the robot's
  /// translation-to-rotation accuracy): the rotation group alone is often checked by only a few
  /// observations, and a separate component with little redundancy collapses towards zero. Below
  /// kMinRobotRedundancy in total the starting values are kept (the data cannot tell the noise).
  bool estimate_robot_sigma = true;
  int robot_sigma_rounds = 12;
  double huber_threshold_sigmas = 3.0;  ///< Huber loss beyond this many sigmas
  int max_iterations = 100;
  int reweighting_rounds = 2;  ///< solves with re-estimated noise levels
  double working_distance_mm = 250.0;  ///< where the predicted point uncertainty is evaluated
  int threads = 2;  ///< Ceres threads (Jacobian evaluation, covariance)
};

/// Below this total redundancy the robot-pose variance factor is not estimated (see
/// JointRefinementOptions::estimate_robot_sigma): fewer than 2 checked observations give a
/// variance estimate with a relative spread of 100 % or more.
constexpr double kMinRobotRedundancy = 2.0;

/// 1-sigma of the refined parameters.
struct JointSigmas {
  double fx_px = 0, fy_px = 0, cx_px = 0, cy_px = 0;
  std::array<double, 8> distortion{};
  Eigen::Vector3d T_end_cam_rotation_rad = Eigen::Vector3d::Zero();   ///< about end-frame axes
  Eigen::Vector3d T_end_cam_translation_mm = Eigen::Vector3d::Zero();
  double plane_normal_rad = 0;  ///< largest tilt sigma of the normal
  /// Covariance of the unit normal in the camera frame (rank 2: nothing along the normal).
  Eigen::Matrix3d plane_normal_covariance_cam = Eigen::Matrix3d::Zero();
  double plane_distance_mm = 0;
  /// Predicted 1-sigma (x, y, z) of a measured point at the working distance, image centre
  /// column: in the camera frame (camera + plane only) and in the end frame (with T_end_cam).
  Eigen::Vector3d point_cam_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d point_end_mm = Eigen::Vector3d::Zero();
};

struct JointRefinementResult {
  bool converged = false;
  std::string reason;  ///< why not converged / no covariance; empty when fine
  SensorModel model;
  std::vector<std::pair<int, Eigen::Isometry3d>> T_base_target;  ///< per placement
  std::vector<Eigen::Isometry3d> T_cam_target;  ///< per input view, refined
  double feature_rms_px = 0;  ///< RMS reprojection error (both axes together, like OpenCV)
  double stripe_rms_mm = 0;   ///< RMS stripe-point-to-plane distance
  double feature_sigma_px = 0, stripe_sigma_mm = 0;  ///< final noise levels used
  /// The robot pose accuracy per axis used in the final solve (0: poses taken as exact), whether
  /// each was estimated from the data (else the starting value was kept or imposed), and the
  /// redundancy of each group at the solution (how many of its observations the data check).
  double robot_translation_sigma_mm = 0, robot_rotation_sigma_rad = 0;
  bool robot_translation_estimated = false, robot_rotation_estimated = false;
  double robot_translation_redundancy = 0, robot_rotation_redundancy = 0;
  int iterations = 0;
  int residual_count = 0;
  int parameter_count = 0;
  bool has_covariance = false;
  JointSigmas sigmas;
};

/// Refines everything jointly. Needs at least one placement seen from >= 2 robot poses (for
/// T_end_cam) and stripe pixels in views of >= 2 non-parallel board poses (for the plane); with
/// less the result is not converged and says why.
JointRefinementResult refineJointly(const JointRefinementInput& input,
                                    const JointRefinementOptions& options = {});

}  // namespace lscan::calib
