#pragma once
// Shared ICP test data: the notched prism sampled once, prepared once, plus pose helpers.

#include <Eigen/Geometry>
#include <random>
#include <vector>

#include "registration/model_sampling.hpp"
#include "registration/registration_model.hpp"
#include "test_shapes.hpp"

namespace lscan::registration::test {

struct PrismModel {
  TriangleMesh mesh = makeNotchedPrism();
  OrientedCloud cloud = sampleSurface(mesh, {.point_count = 20000, .seed = 1});
  RegistrationModel model{cloud};
};

inline const PrismModel& prismModel() {
  static const PrismModel kModel;
  return kModel;
}

/// Largest displacement between two poses over the corners of the model's box (mm): the error a
/// pose measurement makes anywhere on the part.
inline double maxDisplacementMm(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
                                const TriangleMesh& mesh) {
  const BoundingBox box = boundingBox(mesh);
  double worst = 0.0;
  for (int k = 0; k < 8; ++k) {
    const Eigen::Vector3d p((k & 1) ? box.max_mm.x() : box.min_mm.x(),
                            (k & 2) ? box.max_mm.y() : box.min_mm.y(),
                            (k & 4) ? box.max_mm.z() : box.min_mm.z());
    worst = std::max(worst, (a.inverse() * p - b.inverse() * p).norm());
  }
  return worst;
}

/// `T_model_scan` perturbed by `angle_rad` about a random axis through `centre_model` and moved by
/// `translation_mm`: a start that is that far off at the part's centre.
inline Eigen::Isometry3d perturbed(const Eigen::Isometry3d& T_model_scan, std::mt19937_64& rng,
                                   double angle_rad, double translation_mm,
                                   const Eigen::Vector3d& centre_model) {
  const Eigen::Isometry3d delta = randomPose(rng, angle_rad, translation_mm);
  Eigen::Isometry3d about_centre = Eigen::Isometry3d::Identity();
  about_centre.linear() = delta.linear();
  about_centre.translation() = centre_model - delta.linear() * centre_model + delta.translation();
  return about_centre * T_model_scan;
}

inline std::vector<Eigen::Vector3d> transformed(const std::vector<Eigen::Vector3d>& points,
                                                const Eigen::Isometry3d& T) {
  std::vector<Eigen::Vector3d> out;
  out.reserve(points.size());
  for (const auto& p : points) out.push_back(T * p);
  return out;
}

}  // namespace lscan::registration::test
