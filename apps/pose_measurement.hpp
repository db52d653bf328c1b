#pragma once
/// Measuring an object's pose in a scanned cloud (paper IV-D): the CAD model is sampled and
/// prepared once; each cloud is cropped of its support plane (the platform the object stands on),
/// checked for a unit mismatch against the model, aligned globally (no initial guess) or from a
/// given guess, and refined by ICP. Shared by `lscan pose` and `lscan experiment pose`.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "registration/global_alignment.hpp"
#include "registration/mesh.hpp"
#include "registration/model_symmetry.hpp"
#include "registration/model_sampling.hpp"
#include "registration/registration_model.hpp"

namespace lscan::apps {

/// The support (platform, table, belt, pallet) is the plane below the object, on the far side
/// from the sensor. Up to max_planes planes are found one after the other (RANSAC on what the
/// previous ones left); a plane is a support candidate when it holds min_share of the points,
/// min_above_share of the other points lie on the sensor's side of it, and its points reach past
/// the other points' footprint by min_margin_mm on at least min_sides of its 4 sides (a support
/// seen in front of, behind or beside the part, in one piece or several). Of the candidates the
/// one farthest from the sensor is the support: a large face of the part itself has the support
/// (or the rest of the part) below it and is never taken. Its points, and everything below it,
/// are removed. With `plane_base` the support is that plane (the cell's set-up) and no search
/// runs.
struct SupportPlaneOptions {
  bool enabled = true;
  double inlier_mm = 0.5;        ///< RANSAC inlier distance
  double keep_above_mm = 1.5;    ///< points closer to the plane than this (or below) are removed
  double min_share = 0.05;       ///< plane points / all points
  double min_margin_mm = 5.0;    ///< the plane's extent past the other points' footprint
  int min_sides = 1;             ///< sides (of 4) on which it must reach that far
  double min_above_share = 0.9;  ///< share of the other points on the sensor's side
  int max_planes = 3;            ///< planes tried
  int sample_points = 4000;      ///< RANSAC on a stride subset of this size
  /// The support given (config `plane: given`): plane_base = (n, d) with n . p = d on the plane
  /// (base frame, mm; n need not be unit, either sign). Otherwise `auto` (found as above).
  bool plane_given = false;
  Eigen::Vector4d plane_base = Eigen::Vector4d(0.0, 0.0, 1.0, 0.0);
};

/// Where the model's symmetry comes from: detected from the model (registration/model_symmetry.hpp)
/// or none (every pose distinct; a cylinder is then refused for its free rotation).
enum class SymmetrySource { kAuto, kNone };

struct PoseMeasurementOptions {
  registration::SurfaceSamplingOptions sampling;  ///< model cloud (50,000 points by default)
  registration::RegistrationModelOptions model;
  registration::GlobalAlignmentOptions global;  ///< its `icp` is the final ICP's settings
  SupportPlaneOptions support;
  SymmetrySource symmetry = SymmetrySource::kAuto;
  /// Robust extent of the cloud / the model's bounding-box diagonal above this (or below its
  /// inverse) is a unit mismatch (metres vs millimetres), an error.
  double max_extent_ratio = 30.0;
};

struct SupportPlaneCrop {
  bool found = false;
  Eigen::Vector3d normal_base = Eigen::Vector3d::UnitZ();  ///< towards the sensor
  double offset_mm = 0.0;                                  ///< n . p = offset on the plane
  std::size_t removed = 0;
  bool configured = false;  ///< the plane was given (plane_base, or the line's learned plane)
  int candidates = 0;       ///< planes that passed the support tests (auto)
  std::string note;  ///< why no plane was removed (empty when found or disabled)
};

struct PoseMeasurement {
  /// The pose is a measurement only if registered; otherwise `reason` says why not.
  bool registered = false;
  std::string reason;
  Eigen::Isometry3d T_base_object = Eigen::Isometry3d::Identity();
  registration::IcpResult icp;  ///< final ICP (fitness, RMSE, information, iterations)
  bool global = false;          ///< global alignment ran (no guess given)
  int hypotheses_scored = 0;
  int hypotheses_refined = 0;
  double runner_up_fitness = 0.0;
  /// Share of the model's expected visible surface the scan covers at the pose
  /// (registration/view_coverage.hpp); a pose below global.min_coverage is not registered.
  registration::ViewCoverage coverage;
  SupportPlaneCrop support;
  /// The model's symmetry: with one, T_base_object is the canonical pose of the equivalent ones
  /// (registration::canonicalPose) and, for an axial part, free_axis_base is the free rotation's
  /// axis in the base frame (unit, through free_point_base_mm).
  registration::ModelSymmetry symmetry;
  Eigen::Vector3d free_axis_base = Eigen::Vector3d::Zero();
  Eigen::Vector3d free_point_base_mm = Eigen::Vector3d::Zero();
  std::size_t points_in = 0;    ///< finite input points
  std::size_t points_used = 0;  ///< after the crop
  std::int64_t crop_ns = 0;
  std::int64_t global_ns = 0;  ///< voting and screening (0 with a guess)
  std::int64_t icp_ns = 0;     ///< final ICP on every point
};

/// The working buffers of a measurement. A caller that measures cloud after cloud (the production
/// line) keeps one and passes it to every call: the buffers then grow once and are reused, and
/// reserve() sizes them ahead, off a latency path, so that a measurement does not wait for fresh
/// memory to be mapped (page faults: about 30 ms for 7 MB on a loaded 2-core machine).
struct MeasurementWorkspace {
  std::vector<Eigen::Vector3d> points;  ///< the finite input points, cropped in place
  std::vector<double> signed_mm;        ///< the crop's point-to-plane distances
  std::vector<double> values;           ///< quantile scratch
  /// Capacity for clouds of `points` points, written once (mapped now). Allocates only when the
  /// capacity is below that.
  void reserve(std::size_t points_count);
};

class PoseMeasurer {
 public:
  /// Samples and prepares `mesh` (object frame, mm). `model_file` names it in errors.
  PoseMeasurer(const registration::TriangleMesh& mesh, std::string model_file,
               const PoseMeasurementOptions& options = {});
  ~PoseMeasurer();
  PoseMeasurer(const PoseMeasurer&) = delete;
  PoseMeasurer& operator=(const PoseMeasurer&) = delete;

  /// Pose of the model in the cloud's frame (the robot base). `viewpoint_base_mm`: where the
  /// sensor looked from (default: 1 m above the cloud's centroid along +z). With
  /// `T_base_object_guess` only ICP runs from it. `known_support` (found) is used as the support
  /// plane instead of the options' (the production line's plane learned from earlier sweeps).
  /// Throws InputError naming the model file on a unit mismatch; non-finite points are skipped.
  PoseMeasurement measure(std::span<const Eigen::Vector3d> points_base_mm,
                          const std::optional<Eigen::Vector3d>& viewpoint_base_mm = {},
                          const std::optional<Eigen::Isometry3d>& T_base_object_guess = {},
                          const SupportPlaneCrop* known_support = nullptr) const;
  /// The same with the caller's buffers (the same result; `points_base_mm` must not be
  /// `workspace.points`).
  PoseMeasurement measure(std::span<const Eigen::Vector3d> points_base_mm,
                          MeasurementWorkspace& workspace,
                          const std::optional<Eigen::Vector3d>& viewpoint_base_mm = {},
                          const std::optional<Eigen::Isometry3d>& T_base_object_guess = {},
                          const SupportPlaneCrop* known_support = nullptr) const;

  /// Time to sample the mesh and build the closest-point grids and the pair table (ns).
  std::int64_t preparation_ns() const { return preparation_ns_; }
  const registration::RegistrationModel& model() const { return *model_; }
  double model_diagonal_mm() const { return model_diagonal_mm_; }
  /// The symmetry the measurements use (none unless options.symmetry is auto and one is found).
  const registration::ModelSymmetry& symmetry() const { return options_.global.symmetry; }

 private:
  std::string model_file_;
  PoseMeasurementOptions options_;
  std::unique_ptr<registration::RegistrationModel> model_;
  std::unique_ptr<registration::GlobalAligner> aligner_;
  double model_diagonal_mm_ = 0.0;
  std::int64_t preparation_ns_ = 0;
};

/// Where PoseMeasurer::measure assumes the sensor looked from when not told: 1 m above the
/// centroid of the finite points along base +z (above the origin when there are none).
Eigen::Vector3d defaultViewpointBaseMm(std::span<const Eigen::Vector3d> points_base_mm);

/// Removes the points on and below the plane n . p = offset (n towards the sensor) in place.
SupportPlaneCrop cropBelowPlane(std::vector<Eigen::Vector3d>& points_base_mm,
                                const Eigen::Vector3d& normal_base, double offset_mm,
                                const Eigen::Vector3d& viewpoint_base_mm, double keep_above_mm);

/// Removes the support plane (see SupportPlaneOptions) from `points_base_mm` in place.
SupportPlaneCrop cropSupportPlane(std::vector<Eigen::Vector3d>& points_base_mm,
                                  const Eigen::Vector3d& viewpoint_base_mm,
                                  const SupportPlaneOptions& options = {});
/// The same with the scratch buffers of `workspace` (its `points` are not used).
SupportPlaneCrop cropSupportPlane(std::vector<Eigen::Vector3d>& points_base_mm,
                                  const Eigen::Vector3d& viewpoint_base_mm,
                                  const SupportPlaneOptions& options,
                                  MeasurementWorkspace& workspace);

}  // namespace lscan::apps
