#pragma once
/// A part's symmetry, found from its model: the rotations that map the model's surface onto
/// itself. A part with a symmetry has a family of equally good poses; lscan reports one of them
/// (the canonical one, below) and names the freedom instead of picking one at random.
///
/// Detection: candidate axes through the model points' centroid are the principal axes of their
/// scatter and the model frame's x, y, z. A rotation R about an axis maps the model onto itself
/// when at least min_share of a subset of model points p land, as R p, within tolerance_mm of
/// the model's surface (point to the plane of the closest model point) with a closest-point
/// normal within 30 deg of R n. An axis is axial (continuous: a cylinder, a cone) when three
/// rotations by unrelated angles (49.3, 104.8, 154.8 deg) all do; otherwise its order is the
/// largest k <= max_order whose rotation by 360 / k deg does. The discrete group is closed
/// under products (a block's three 2-fold axes: 4 rotations; a square block: 8). For an axial
/// part only the flips about an axis perpendicular to the free one are kept (one of them: the
/// others differ from it by a free rotation).

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <string>
#include <vector>

#include "registration/registration_model.hpp"

namespace lscan::registration {

struct ModelSymmetry {
  /// Rigid motions of the model frame mapping the model onto itself, the identity first
  /// (p_model' = S p_model). For an axial part: the identity and at most one flip.
  std::vector<Eigen::Isometry3d> S_model_model{Eigen::Isometry3d::Identity()};
  /// A continuous rotation about this axis (model frame, unit, through point_model_mm) leaves
  /// the model unchanged: the pose is fixed only up to it.
  bool axial = false;
  Eigen::Vector3d axis_model = Eigen::Vector3d::UnitZ();
  Eigen::Vector3d point_model_mm = Eigen::Vector3d::Zero();

  bool none() const { return !axial && S_model_model.size() <= 1; }
  /// "none", "axial" (with " + flip" if it has one) or "discrete" (`order()` rotations).
  std::string name() const;
  int order() const { return static_cast<int>(S_model_model.size()); }
};

struct SymmetryOptions {
  /// Point-to-plane distance of a rotated model point to the model (mm); 0 = 2 x the model's
  /// point spacing (the sampling's own roughness).
  double tolerance_mm = 0.0;
  /// Share of the points that must match. A true symmetry matches 0.985-0.995 of a 30,000-point
  /// sampling (the misses lie along edges); turning an asymmetric part matches at most 0.9 of it
  /// (the box with a step and a boss), the notched prism 0.6.
  double min_share = 0.97;
  int max_order = 12;       ///< largest discrete order tried per axis
  int sample_points = 4000; ///< model points tested (a stride subset)
};

ModelSymmetry detectSymmetry(const RegistrationModel& model, const SymmetryOptions& options = {});

/// Share of the test subset that S maps onto the model (as detectSymmetry counts it).
double selfMatchShare(const RegistrationModel& model, const Eigen::Isometry3d& S_model_model,
                      const SymmetryOptions& options = {});

/// The pose among those equivalent under `symmetry` whose rotation is nearest to the identity
/// (largest trace of R_base_object; for an axial part the best angle about the axis in closed
/// form): a deterministic representative of the family.
Eigen::Isometry3d canonicalPose(const ModelSymmetry& symmetry,
                                const Eigen::Isometry3d& T_base_object);

struct SymmetricDifference {
  double translation_mm = 0.0;  ///< of the model's centroid (axial: of its point on the axis)
  double rotation_rad = 0.0;    ///< axial: the angle between the two axes
};
/// The smallest difference between T_a and any pose equivalent to T_b under `symmetry`
/// (both T_base_object). `centre_model_mm`: where translation is compared when not axial.
SymmetricDifference differenceUpToSymmetry(const ModelSymmetry& symmetry,
                                           const Eigen::Isometry3d& T_a,
                                           const Eigen::Isometry3d& T_b,
                                           const Eigen::Vector3d& centre_model_mm);

}  // namespace lscan::registration
