#pragma once
// Twin-like scenes with known truth: the prism target (models/prism.stl) standing on a platform,
// seen from above (its visible side with noise), the platform around it, in the base frame.

#include <Eigen/Geometry>
#include <cstdint>
#include <random>
#include <vector>

#include "registration/mesh.hpp"
#include "registration/mesh_io.hpp"
#include "registration/model_sampling.hpp"

namespace lscan::apps::test {

inline const registration::TriangleMesh& prismTarget() {
  static const registration::TriangleMesh kMesh =
      registration::loadMesh(std::string(LSCAN_SOURCE_DIR) + "/models/prism.stl");
  return kMesh;
}

/// The twin's set-up: platform top centred at (50, -200, 240), turned by `angle_rad` about z.
inline Eigen::Isometry3d platformPose(double angle_rad) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(50, -200, 240);
  T.linear() = Eigen::AngleAxisd(angle_rad, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  return T;
}

struct Scene {
  std::vector<Eigen::Vector3d> points_base_mm;
  std::size_t object_points = 0;
  std::size_t platform_points = 0;
};

/// `mesh` at T_base_object (standing on z = 0 of its frame) seen from a camera 330 mm above the
/// object's origin (perspective: the faces turned towards the camera, outer walls at grazing
/// angles included; no occlusion), plus
/// `platform_points` on the platform plane z_object = 0 over `half_size_mm` around the object
/// (the object's footprint excluded), Gaussian noise `sigma_mm` on everything.
inline Scene sceneOnPlatform(const registration::TriangleMesh& mesh,
                             const Eigen::Isometry3d& T_base_object, int object_points,
                             int platform_points, double half_size_mm, double sigma_mm,
                             std::uint64_t seed) {
  const Eigen::Vector3d camera_object(0, 0, 330);
  const registration::OrientedCloud all =
      registration::sampleSurface(mesh, {.point_count = object_points * 3, .seed = seed});
  registration::OrientedCloud visible;
  for (std::size_t i = 0; i < all.size(); ++i) {
    const Eigen::Vector3d to_camera = camera_object - all.points_mm[i];
    if (all.normals[i].dot(to_camera) > 0.02 * to_camera.norm()) {
      visible.points_mm.push_back(all.points_mm[i]);
      visible.normals.push_back(all.normals[i]);
    }
  }
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_mm);
  const auto jitter = [&] { return Eigen::Vector3d(noise(rng), noise(rng), noise(rng)); };
  Scene scene;
  for (std::size_t i = 0; i < visible.size() && scene.object_points < static_cast<std::size_t>(object_points); ++i) {
    if (visible.points_mm[i].z() < 0.5) continue;  // the bottom face stands on the platform
    scene.points_base_mm.push_back(T_base_object * visible.points_mm[i] + jitter());
    ++scene.object_points;
  }
  const registration::BoundingBox box = registration::boundingBox(mesh);
  std::uniform_real_distribution<double> u(-half_size_mm, half_size_mm);
  while (scene.platform_points < static_cast<std::size_t>(platform_points)) {
    const Eigen::Vector3d p(u(rng), u(rng), 0.0);
    if (p.x() > box.min_mm.x() - 1 && p.x() < box.max_mm.x() + 1 && p.y() > box.min_mm.y() - 1 &&
        p.y() < box.max_mm.y() + 1)
      continue;  // hidden under the object
    scene.points_base_mm.push_back(T_base_object * p + jitter());
    ++scene.platform_points;
  }
  return scene;
}

inline registration::TriangleMesh scaled(const registration::TriangleMesh& mesh, double s) {
  registration::TriangleMesh out = mesh;
  for (auto& v : out.vertices_mm) v *= s;
  return out;
}

}  // namespace lscan::apps::test
