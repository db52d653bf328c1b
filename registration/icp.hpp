#pragma once
/// Point-to-plane ICP of a scan against a prepared model (paper IV-D: the scanned cloud is
/// registered to the target's CAD model; the result is the target's pose in the scan's frame).
///
/// Frames: the scan is in frame "scan" (the robot base in the pipeline), the model in the object
/// frame. The result T_model_scan maps scan points into the model: p_model = T_model_scan * p_scan,
/// so the measured object pose is T_base_object = T_model_scan.inverse().
///
/// Each iteration: correspondences q_i = closest model point to T p_i within a gate that shrinks
/// from max_correspondence_mm to its floor; residual r_i = n_i . (T p_i - q_i); robust weights
/// (IRLS); Gauss-Newton step on a left perturbation, solved from a 6x6 system reduced in parallel.
/// Stages: a quarter of a stride subset of the scan with grid-seed correspondences until the step
/// is small, the subset with exact closest points until the step is below the tolerances, then
/// every point (each descent starting from that point's previous answer, skipped while the pose
/// has moved the point less than that answer's margin) until the step is below them again. The
/// scan is visited in a spatial order (a copy bucketed by cells), which keeps model memory cached.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <span>
#include <string>

#include "registration/registration_model.hpp"

namespace lscan::registration {

enum class RobustKernel { kNone, kHuber, kTukey };
/// A residual's weight under the kernel of width `scale` (mm): kNone 1; kHuber 1 within the scale,
/// scale / |r| beyond; kTukey (1 - (r / scale)^2)^2 within, 0 beyond.
double robustWeight(RobustKernel kernel, double r, double scale);
/// kParallel reduces with TBB (deterministic for a given thread count); kSerial is the reference.
enum class Execution { kSerial, kParallel };

struct IcpOptions {
  int max_iterations = 60;
  /// Gate of the first iteration (mm); must not exceed the model's band_mm.
  double max_correspondence_mm = 15.0;
  /// Floor of the shrinking gate (mm); raised to 2 x the model spacing if that is larger.
  double min_correspondence_mm = 1.0;
  RobustKernel kernel = RobustKernel::kTukey;
  /// Huber threshold / Tukey width on the point-to-plane residual (mm) once the gate is at its
  /// floor; while the gate is wider the width is max(kernel_scale_mm, gate).
  double kernel_scale_mm = 1.0;
  /// Scan points used for the coarse iterations (a stride subset; its grid-seed stage uses a
  /// quarter of them); 0 = always all points.
  int coarse_point_count = 15000;
  /// Converged when one step moves less than both (translation measured at the model centroid),
  /// or when 4 successive steps each move less than 20 x both (a noisy scan whose closest points
  /// switch between model samples stalls there, far below its measurement noise), or when the
  /// pose comes back to within both of one of its last 8 poses (the closest-point assignment
  /// repeats: the iteration would cycle among them for ever).
  double translation_tolerance_mm = 1e-4;
  double rotation_tolerance_rad = 1e-6;
  /// A scan point is an inlier if its closest model point is within this distance (mm).
  double inlier_distance_mm = 2.0;
  /// The model's bounding region, the fitness's denominator: its bounding box grown by this on
  /// every side (mm; at least inlier_distance_mm); 0 = 5 % of the box's diagonal. Clutter
  /// beyond it does not count; a surface that goes on past the model's edges (another, larger
  /// object) does.
  double region_margin_mm = 0.0;
  /// Acceptance: fitness, conditioning and residual thresholds (see IcpResult). A correct pose
  /// puts nearly every scan point in the model's bounding region on the model; clutter outside
  /// that region does not count. Wrong poses that lay a large face on another reach ~0.7.
  double min_fitness = 0.75;
  double min_condition_ratio = 1e-3;
  /// The weakest direction of the information (same scaling as condition_ratio) must be held as
  /// strongly as this share of the gated points would hold it lying square to it; a pose held
  /// only by a few grazing walls (or by none, their residuals beyond the kernel) is refused.
  double min_weak_share = 2e-3;
  double max_inlier_rmse_mm = 1.0;
  Execution execution = Execution::kParallel;
  /// A rotation that leaves the model unchanged (a cylinder's axis, ModelSymmetry::axial): the
  /// steps do not move along it and the conditioning and weak-direction tests leave it out (the
  /// pose is a measurement up to it). Set by the caller from the model, not by configuration.
  bool free_rotation = false;
  Eigen::Vector3d free_axis_model = Eigen::Vector3d::UnitZ();        ///< unit
  Eigen::Vector3d free_point_model_mm = Eigen::Vector3d::Zero();     ///< on the axis
};

struct IcpResult {
  /// The estimate after the last iteration; a measurement only if `registered`.
  Eigen::Isometry3d T_model_scan = Eigen::Isometry3d::Identity();
  /// converged and every acceptance test passed; otherwise `reason` says which failed.
  bool registered = false;
  bool converged = false;
  int iterations = 0;
  int inlier_count = 0;
  /// Point-to-plane RMS over the inliers (mm).
  double inlier_rmse_mm = 0.0;
  /// Scan points inside the model's bounding region at the result (its bounding box, model
  /// frame, grown by region_margin_mm on every side), plus the points beyond it that lie on the
  /// plane of their closest model point (within inlier_distance_mm, closest point within the
  /// model's band): a surface that goes on past the model's edges belongs to a larger object.
  /// Other points beyond it (a fixture, a neighbour, the support) are not the model's business.
  int region_count = 0;
  /// inlier_count / region_count: the share of the scan points near the model that lie on it.
  double fitness = 0.0;
  /// Smallest / largest eigenvalue of the information with rotations scaled by the RMS radius of
  /// the inliers about their centroid (both blocks in mm); ~0 for a plane, a cylinder, a sphere.
  double condition_ratio = 0.0;
  /// Smallest eigenvalue of that scaled information / the gated point count, and its
  /// eigenvector [omega (rad, scaled by the radius), v (mm)] about the inliers' centroid, in the
  /// model frame: the least constrained motion of the pose. With a free rotation both (and
  /// condition_ratio) are taken over the motions orthogonal to it.
  double weak_share = 0.0;
  Eigen::Matrix<double, 6, 1> weak_direction = Eigen::Matrix<double, 6, 1>::Zero();
  /// sum_i w_i J_i^T J_i at the result for xi = [omega (rad), v (mm)], the left perturbation
  /// p -> exp(omega) p + v in the model frame. Divide by the residual variance for the Fisher
  /// information; its inverse then is the pose covariance.
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  std::string reason;  ///< empty when registered
};

/// The model's bounding region of the fitness (model frame): its bounding box grown by
/// IcpOptions::region_margin_mm (0: 5 % of its diagonal, at least inlier_distance_mm).
struct FitnessRegion {
  Eigen::Vector3d lo_mm = Eigen::Vector3d::Zero();
  Eigen::Vector3d hi_mm = Eigen::Vector3d::Zero();
  bool contains(const Eigen::Vector3d& p_model_mm) const {
    return (p_model_mm.array() >= lo_mm.array()).all() &&
           (p_model_mm.array() <= hi_mm.array()).all();
  }
};
FitnessRegion fitnessRegion(const RegistrationModel& model, const IcpOptions& options);

/// Registers the scan to the model starting from T_model_scan_guess. Never fails silently: a
/// result that is not `registered` carries the reason (non-finite scan points, too few
/// correspondences, no convergence, low fitness, ill-conditioned geometry, high residual).
IcpResult alignScanToModel(const RegistrationModel& model,
                           std::span<const Eigen::Vector3d> points_scan_mm,
                           const Eigen::Isometry3d& T_model_scan_guess,
                           const IcpOptions& options = {});

}  // namespace lscan::registration
