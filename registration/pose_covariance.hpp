#pragma once
/// The 6x6 covariance of a registered object pose T_base_object (docs/conventions.md, "Pose
/// covariance"): what the scan itself, the sensor's calibration and the robot's reported poses
/// leave uncertain.
///
/// Parametrisation xi = [tx, ty, tz (mm), rx, ry, rz (rad)], in the base frame: the true pose is
///   t_true = t + [tx ty tz],   R_true = Exp([rx ry rz]) R
/// (a small rotation vector applied on the left, about the base axes, through the object's origin:
/// the translation error is the error of the object origin's position). The per-axis 1-sigma are
/// the square roots of the diagonal.
///
/// Three independent parts are summed:
/// (a) registration: point-to-plane residuals r_i = n_i . (p_i - q_i) of the gated scan points at
///     the pose (closest model point q_i within the ICP's final gate, Tukey weights w_i as the
///     ICP's last pass), information H = sum w_i g_i g_i^T with g_i = [n_i; (p_i - t) x n_i]
///     (base frame), residual variance s^2 = sum w_i r_i^2 / (sum w_i - 6). Neighbouring points of
///     one stripe (and the same image column in neighbouring frames) are not independent: the
///     residuals' autocorrelation rho(k) is estimated along each stripe (lag k in image lines)
///     and across stripes (lag k in frames, same line) and summed with Geyer's initial positive
///     sequence (pairs rho(2m) + rho(2m+1) while positive, lags with >= 30 pairs), giving the
///     integrated correlation times tau_line, tau_frame; the effective sample size is
///     N_eff = N / (tau_line tau_frame) (a separable correlation), and
///     C_a = (H / (s^2 tau_line tau_frame) + P)^-1 with P a prior that keeps unconstrained
///     directions finite: 1 / D^2 per translation axis and 1 / pi^2 per rotation axis (D the
///     model's bounding-box diagonal), negligible wherever the scan constrains the pose.
/// (b) calibration: each sensor-model parameter with a stated 1-sigma (T_end_cam's rotation about
///     and translation along the end-frame axes, the laser plane's tilt about two axes normal to
///     it and its distance) is moved by its sigma, every point is re-triangulated (its camera ray
///     is kept, it meets the moved plane and is mapped through the moved T_end_cam and its frame's
///     T_base_end) and the pose re-registered from the converged one by one Gauss-Newton step
///     (xi_k = H^-1 sum w_i g_i (n_i . dp_ik)); C_b = sum_k xi_k xi_k^T. The sensor model stores
///     per-parameter sigmas only (no correlations), so the parameters are taken as independent.
///     The intrinsics' and distortion's sigmas are not propagated.
/// (c) robot: the reported flange pose's error e(t) per base axis (translation added, rotation
///     about the flange origin, as the twin's robot stream error), a stationary process of two
///     parts: a drift of 1-sigma drift_* whose correlation between times t and t' is
///     cos(2 pi (t - t') / drift_period_s) (a slowly varying error: over a sweep it moves and
///     tilts the cloud, which the registration turns into a pose error), and a jitter of 1-sigma
///     jitter_* independent between frames. Each frame's points move with the error at the
///     frame's time; the pose's response is linear in them (as in (b)), so with u_f,a the
///     response to a unit error on axis a in frame f: C_c = sum_a sum_f,f' k_a(t_f, t_f')
///     u_f,a u_f',a^T. Without frame times the drift is taken as common to the sweep.
///
/// Weak directions: the information H scaled as the ICP scales it (rotations by the RMS radius of
/// the gated points about their centroid) is decomposed; an eigen-direction held by less than
/// the ICP's min_weak_share of the points, or an eigenvalue ratio below min_condition_ratio, is
/// named in `warnings` with the ICP's words ("weak direction: rotation about (...)").
/// Outlines: the same decomposition with each point's own face's plane (RegistrationModel::
/// planePoint) instead of its nearest sample's: a direction that only the nearest samples' planes
/// hold (within a sample spacing of an edge they belong to the other face) is held by the faces'
/// outlines alone, and where the pose settles along it depends on where the model's sampling puts
/// the edges, which the residuals do not show and the covariance does not contain. Each such
/// direction is named in `warnings` ("held only by the outlines of faces: ...") and counted in
/// `outline_directions`.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "registration/icp.hpp"
#include "registration/registration_model.hpp"

namespace lscan::registration {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

/// The scan as measured: points (base frame, mm), and per point the frame it came from and its
/// image line (the position along the stripe). `T_base_end` per frame index (the flange pose the
/// point was mapped with) is needed for (b) and (c); when empty, (b) is left out and (c) turns
/// about `viewpoint_base_mm`.
struct ScanObservations {
  std::span<const Eigen::Vector3d> points_base_mm;
  std::span<const std::uint32_t> frame;
  std::span<const std::uint16_t> line;
  std::span<const Eigen::Isometry3d> T_base_end;
  /// Exposure time per frame index (ns, any clock), for the robot drift's correlation; empty:
  /// the drift is common to the sweep.
  std::span<const std::int64_t> frame_t_ns;
  Eigen::Vector3d viewpoint_base_mm = Eigen::Vector3d::Zero();
  /// Points with plane.head<3>() . p - plane(3) <= 0 are left out (the cropped support: pass the
  /// crop's normal and offset + keep_above_mm); none when unset.
  std::optional<Eigen::Vector4d> keep_above_plane;
};

/// The sensor model's calibration and its 1-sigma per parameter (calib::CalibrationInfo::sigmas:
/// T_end_cam_rx_rad ... T_end_cam_tz_mm, plane_normal_rad, plane_distance_mm). A zero sigma is
/// not propagated.
struct CalibrationUncertainty {
  Eigen::Isometry3d T_end_cam = Eigen::Isometry3d::Identity();
  Eigen::Vector3d plane_normal_cam = Eigen::Vector3d::UnitZ();  ///< n . x = d, camera frame
  double plane_distance_mm = 0.0;
  Eigen::Vector3d T_end_cam_rotation_sigma_rad = Eigen::Vector3d::Zero();  ///< end-frame axes
  Eigen::Vector3d T_end_cam_translation_sigma_mm = Eigen::Vector3d::Zero();
  double plane_normal_sigma_rad = 0.0;  ///< tilt, about each of two axes normal to n
  double plane_distance_sigma_mm = 0.0;
  bool any() const;
};

/// The sigmas of a sensor model file's `sigmas:` map (missing names: 0). Values only; the
/// calibration itself (T_end_cam, plane) is the caller's.
CalibrationUncertainty calibrationSigmasFromNames(const std::map<std::string, double>& sigmas);

/// The robot's reported-pose error (see (c) above), per base axis.
struct RobotPoseNoise {
  double drift_translation_sigma_mm = 0.0;
  double drift_rotation_sigma_rad = 0.0;
  double drift_period_s = 0.0;  ///< 0: common to the sweep (no change within it)
  double jitter_translation_sigma_mm = 0.0;
  double jitter_rotation_sigma_rad = 0.0;
};

struct PoseCovariance {
  bool valid = false;
  std::string reason;  ///< why not valid (too few gated points)
  Matrix6d covariance = Matrix6d::Zero();  ///< a + b + c, [t (mm), r (rad)]
  Matrix6d registration = Matrix6d::Zero();
  Matrix6d calibration = Matrix6d::Zero();
  Matrix6d robot = Matrix6d::Zero();
  Vector6d sigma = Vector6d::Zero();  ///< sqrt of the diagonal (mm, rad)
  long points = 0;                    ///< gated points used
  double residual_sigma_mm = 0.0;     ///< s
  double tau_line = 1.0, tau_frame = 1.0;  ///< integrated correlation times (samples)
  double effective_points = 0.0;           ///< N / (tau_line tau_frame)
  bool calibration_included = false;
  std::vector<std::string> warnings;  ///< weak directions, directions held only by outlines
  int outline_directions = 0;         ///< directions held only by the faces' outlines (above)
};

/// The covariance of `T_base_object` (a converged registration of `scan` to `model`).
/// `icp` gives the gate floor, kernel and acceptance thresholds the ICP used.
PoseCovariance poseCovariance(const RegistrationModel& model, const Eigen::Isometry3d& T_base_object,
                              const ScanObservations& scan, const IcpOptions& icp,
                              const CalibrationUncertainty& calibration,
                              const RobotPoseNoise& robot);

/// The error of `T_base_object` against `T_base_object_true` in the covariance's parametrisation:
/// [t_true - t, log(R_true R^T)] (mm, rad).
Vector6d poseErrorVector(const Eigen::Isometry3d& T_base_object,
                         const Eigen::Isometry3d& T_base_object_true);

/// Integrated correlation time 1 + 2 sum rho(k) of a lagged autocorrelation sequence rho(1..K)
/// with its pair counts, by Geyer's initial positive sequence (see above); at least 1.
double integratedCorrelationTime(std::span<const double> rho, std::span<const long> pairs,
                                 long min_pairs = 30);

}  // namespace lscan::registration
