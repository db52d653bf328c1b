#pragma once
/// The robot-camera clock offset estimated from a scan (docs/formats.md, "lscan timing"). The
/// offset delta is robot_clock_offset_ns of sequence.yaml: a robot stamp t_robot is on the camera
/// clock at t_robot + delta, so a frame at camera time t is placed with the robot pose of robot
/// time t - delta. A wrong delta moves every point by -v (error) along the motion (v: the
/// sensor's velocity then).
///
/// Back and forth (estimateClockOffsetBackAndForth): the sweep goes forward and back over the same
/// line. Its two halves, cut at the reversal of the robot's motion, see the same static scene;
/// with a wrong delta they disagree by 2 v (error) along the motion. Every point b of the back
/// half that lies in the forward half's cloud (the overlap) gets a plane fitted to its forward
/// neighbours (centre c, normal n) and the residual r = n . (b - c); moving delta moves b by
/// -v_b d(delta) and the plane by -v_a d(delta), so
///   dr/d(delta) = J = n . (v_a - v_b).
/// A fit of delta alone: r + J d(delta) = e by least squares with Tukey weights (c = tukey_c x
/// 1.4826 MAD of e; the start is the J^2-weighted median of the points' votes -r / J, which
/// needs no scale), re-matched after each step of delta.
/// Not modelled: the robot's slowly varying pose error (drift) between the two halves. Across the
/// motion (e.g. height) it projects onto sloped surfaces as n_perp . drift and is taken for
/// 2 v n_d (error): a bias of drift x (n_perp / n_d) / 2v that no residual shows (a scene whose
/// slopes face both ways along the motion, or walls, would separate it; the prism's glass face
/// alone does not).
/// Only surfaces that slope along the motion say anything (J = 0 on a floor swept along it): the
/// points with |n . d| >= min_slope (d: the motion's direction) are used; their share and RMS
/// |n . d| over the overlap are the conditioning.
///
/// 1-sigma: the points of one stripe are not independent (they share the frame's robot pose and
/// its jitter, and neighbouring frames share the forward planes they are matched to). Each back
/// frame's influence u_f = (sum over its points of w e J) / H, H = sum w J^2 (delta - truth ~
/// sum_f u_f), is summed over K batches of ceil(sqrt(n)) consecutive back frames (n: the back
/// frames used), long enough to hold the correlation of neighbouring frames (batch means):
///   var(delta) = K / (K - 1) sum_b U_b^2,   U_b = sum of u_f over batch b,
/// and never below sum_f u_f^2 (the frames taken as independent).
/// The robot's drift (see above) leaves no residual; given its 1-sigma per axis as configured
/// (robot_drift_mm, 0: not counted), it adds the variance of sum_i c_i . (D(t_b,i) - D(t_a,i)),
/// c_i = -w J n / H, D the drift at the back point's frame time t_b and at the mean time t_a of
/// its forward neighbours' frames, with the drift's correlation between two times dt apart
/// cos(2 pi dt / robot_drift_period_s) (as the pose covariance's): a drift whose period is about
/// twice the time between the halves is anti-correlated between them and its relative drift up
/// to 2 x its 1-sigma. robot_drift_period_s 0: the halves' drifts independent and each common
/// to its half (var = 2 robot_drift_mm^2 |sum c_i|^2).
/// effective_points = (points) x var_independent / var: how many independent points the overlap
/// is worth.

#include <Eigen/Geometry>
#include <cstdint>
#include <span>
#include <string>
#include <vector>

#include "calib/scan_recording.hpp"
#include "pipeline/point_cloud.hpp"
#include "pipeline/pose_interpolation.hpp"

namespace lscan::pipeline {

/// A scan's points in the camera frame with the frame each came from.
struct TimedCameraPoints {
  std::vector<std::int64_t> frame_t_ns;       ///< per frame, camera clock (the recording's)
  std::vector<std::uint32_t> frame;           ///< per point: its frame
  std::vector<Eigen::Vector3d> points_cam_mm; ///< per point, camera frame
};

/// Takes the cloud (base frame) back into the camera frame with the poses that made it:
/// p_cam = (T_base_end(t_frame) T_end_cam)^-1 p_base, T_base_end from `trajectory`. Points whose
/// frame has no pose there are dropped.
TimedCameraPoints cloudToCameraFrame(const PointCloud& cloud,
                                     std::span<const std::int64_t> frame_t_ns,
                                     const RobotTrajectory& trajectory,
                                     const Eigen::Isometry3d& T_end_cam);

/// Where a sweep turns: the robot sample where the travel along the main direction of motion is
/// extreme, with both ends at least a quarter of the travel back from it.
struct SweepReversal {
  bool found = false;
  std::string reason;        ///< why not found
  std::int64_t t_robot_ns = 0;
  Eigen::Vector3d direction_base = Eigen::Vector3d::UnitX();  ///< the forward motion, unit
  double travel_mm = 0.0;    ///< extent of the motion along direction_base
};
SweepReversal findSweepReversal(std::span<const calib::RobotSample> robot);

/// How the speed varies over the sweep (robot stream, flange origin): the spread that makes the
/// offset observable against a model (a constant speed cannot tell an offset from a shift).
struct SpeedProfile {
  double median_mm_s = 0.0;
  double min_mm_s = 0.0, max_mm_s = 0.0;  ///< 5th and 95th percentiles
  /// (max - min) / median; ~0 for a constant-speed sweep.
  double relative_variation = 0.0;
};
SpeedProfile measureSpeedProfile(std::span<const calib::RobotSample> robot);

struct ClockOffsetOptions {
  /// Frames slower than this share of the sweep's median speed (the turn) are left out: they
  /// belong to neither half clearly and their points move little with delta.
  double min_speed_fraction = 0.5;
  /// Forward neighbours of a back point: within this many frame spacings (median speed / frame
  /// rate), so that they span more than one stripe.
  double neighbour_radius_spacings = 1.6;
  int min_neighbours = 6;
  /// The neighbourhood must be a plane: smallest eigenvalue <= this x the middle one, and not a
  /// line: middle >= line_ratio x largest.
  double planarity_ratio = 0.05;
  double line_ratio = 0.01;
  double min_slope = 0.2;        ///< |n . d| of the points used (see above)
  double tukey_c = 4.685;        ///< Tukey's constant, in units of the robust scale
  int max_iterations = 30;
  double tolerance_ns = 200.0;   ///< stop when a step is below this
  long min_points = 200;         ///< fewer informative overlap points: refused
  /// 1-sigma per axis of the robot's slowly varying error of the scanned points' positions
  /// (translation and rotation together), as configured; 0: not in the 1-sigma.
  double robot_drift_mm = 0.0;
  /// Period of that error (s): its correlation between two times dt apart is cos(2 pi dt / P);
  /// 0: independent between the two halves, common within each.
  double robot_drift_period_s = 0.0;
};

struct ClockOffsetEstimate {
  bool valid = false;
  std::string reason;  ///< why not valid
  std::int64_t initial_offset_ns = 0;
  std::int64_t offset_ns = 0;   ///< the estimate of robot_clock_offset_ns
  double sigma_ns = 0.0;        ///< its 1-sigma: noise and drift together
  double sigma_noise_ns = 0.0;  ///< the part the residuals show (frame-correlated, see above)
  double sigma_drift_ns = 0.0;  ///< the part of the configured robot drift
  double sigma_independent_ns = 0.0;  ///< the 1-sigma if every point were independent
  double rms_before_mm = 0.0;   ///< robust RMS (1.4826 MAD) of r at the initial offset
  double rms_after_mm = 0.0;    ///< the same at the estimate
  double conditioning = 0.0;    ///< RMS |n . d| over the whole overlap (0: no information)
  double informative_share = 0.0;  ///< share of the overlap points with |n . d| >= min_slope
  long overlap_points = 0;      ///< back points with a forward plane
  long used_points = 0;         ///< informative, with a non-zero weight
  double effective_points = 0.0;
  int batch_frames = 0;          ///< back frames per batch of the 1-sigma
  int batches = 0;               ///< K
  int forward_frames = 0, back_frames = 0;
  int iterations = 0;
  bool converged = false;
  double speed_mm_s = 0.0;      ///< median sweep speed
};

/// Estimates delta from a back-and-forth sweep, starting from `initial_offset_ns` (the
/// recording's). `robot`: the recording's stream on the robot clock (strictly increasing).
ClockOffsetEstimate estimateClockOffsetBackAndForth(const TimedCameraPoints& points,
                                                    std::span<const calib::RobotSample> robot,
                                                    const Eigen::Isometry3d& T_end_cam,
                                                    std::int64_t initial_offset_ns,
                                                    const ClockOffsetOptions& options = {});

}  // namespace lscan::pipeline
