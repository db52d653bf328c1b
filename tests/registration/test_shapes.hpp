#pragma once
// Test geometry with known truth: an asymmetric notched, chamfered prism and pose perturbations.

#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <random>
#include <vector>

#include "registration/mesh.hpp"

namespace lscan::registration::test {

/// Closed prism (outward CCW faces) over an outline with a chamfer and a notch, extruded along z:
/// no rotation maps it onto itself. Outline 80 x 50 mm, height 30 mm, times `scale`.
inline TriangleMesh makeNotchedPrism(double scale = 1.0) {
  const std::vector<Eigen::Vector2d> outline = {{0, 0},   {80, 0},  {80, 30}, {60, 50}, {25, 50},
                                                {25, 35}, {15, 35}, {15, 50}, {0, 50}};
  // Hand triangulation of the (non-convex) outline, CCW.
  const std::vector<std::array<int, 3>> cap = {{0, 1, 2}, {0, 2, 5}, {2, 3, 4}, {2, 4, 5},
                                               {0, 5, 6}, {0, 6, 8}, {6, 7, 8}};
  const double height = 30.0;
  const int m = static_cast<int>(outline.size());
  TriangleMesh mesh;
  for (int z = 0; z < 2; ++z)
    for (const auto& p : outline)
      mesh.vertices_mm.push_back(scale * Eigen::Vector3d(p.x(), p.y(), z * height));
  for (const auto& t : cap) {
    mesh.faces.push_back({t[0], t[2], t[1]});              // bottom, facing -z
    mesh.faces.push_back({m + t[0], m + t[1], m + t[2]});  // top, facing +z
  }
  for (int i = 0; i < m; ++i) {
    const int j = (i + 1) % m;
    mesh.faces.push_back({i, j, m + j});
    mesh.faces.push_back({i, m + j, m + i});
  }
  return mesh;
}

/// Two triangles of area ratio 1 : 3 in the z = 0 plane, not touching.
inline TriangleMesh makeTwoTriangles() {
  TriangleMesh mesh;
  mesh.vertices_mm = {{0, 0, 0}, {10, 0, 0}, {0, 10, 0}, {20, 0, 0}, {50, 0, 0}, {20, 10, 0}};
  mesh.faces = {{0, 1, 2}, {3, 4, 5}};
  return mesh;
}

/// A pose with rotation angle `angle_rad` about a random axis and a random translation of length
/// `translation_mm`.
inline Eigen::Isometry3d randomPose(std::mt19937_64& rng, double angle_rad, double translation_mm) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::Vector3d axis(normal(rng), normal(rng), normal(rng));
  Eigen::Vector3d dir(normal(rng), normal(rng), normal(rng));
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(angle_rad, axis.normalized()).toRotationMatrix();
  T.translation() = translation_mm * dir.normalized();
  return T;
}

inline double translationError(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}
inline double rotationError(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
}

}  // namespace lscan::registration::test
