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

/// Closed box x in [-sx/2, sx/2], y in [-sy/2, sy/2], z in [0, sz] (outward CCW faces).
inline TriangleMesh makeBox(double sx, double sy, double sz) {
  TriangleMesh box;
  for (int i = 0; i < 8; ++i)
    box.vertices_mm.push_back(Eigen::Vector3d((i & 1) ? sx / 2 : -sx / 2,
                                              (i & 2) ? sy / 2 : -sy / 2, (i & 4) ? sz : 0));
  box.faces = {{0, 2, 1}, {1, 2, 3}, {4, 5, 6}, {5, 7, 6}, {0, 1, 4}, {1, 5, 4},
               {2, 6, 3}, {3, 6, 7}, {0, 4, 2}, {2, 4, 6}, {1, 3, 5}, {3, 7, 5}};
  return box;
}

/// Closed cylinder of radius r about the z axis, z in [0, h], `segments` sides.
inline TriangleMesh makeCylinder(double r, double h, int segments = 48) {
  TriangleMesh cylinder;
  const double step = 2.0 * 3.14159265358979323846 / segments;
  for (int z = 0; z < 2; ++z)
    for (int i = 0; i < segments; ++i)
      cylinder.vertices_mm.push_back(
          Eigen::Vector3d(r * std::cos(step * i), r * std::sin(step * i), h * z));
  cylinder.vertices_mm.push_back({0, 0, 0});
  cylinder.vertices_mm.push_back({0, 0, h});
  const int n = segments;
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    cylinder.faces.push_back({i, j, n + j});
    cylinder.faces.push_back({i, n + j, n + i});
    cylinder.faces.push_back({2 * n, j, i});
    cylinder.faces.push_back({2 * n + 1, n + i, n + j});
  }
  return cylinder;
}

/// A 70 x 45 x 30 box (makeBox) with a 20 x 17.5 x 12 block on its +x, +y top corner and a
/// round boss (r 8, 10 high) at (-20, -8) on top: overlapping closed shells. Turned upside down
/// its body fits the same cloud; only the step and the boss tell the two apart.
inline TriangleMesh makeFeaturedBox() {
  TriangleMesh mesh = makeBox(70, 45, 30);
  const auto append = [&mesh](const TriangleMesh& part, const Eigen::Vector3d& offset) {
    const int base = static_cast<int>(mesh.vertices_mm.size());
    for (const auto& v : part.vertices_mm) mesh.vertices_mm.push_back(v + offset);
    for (const auto& f : part.faces) mesh.faces.push_back({base + f[0], base + f[1], base + f[2]});
  };
  append(makeBox(20, 17.5, 12), Eigen::Vector3d(25, 13.75, 30));
  append(makeCylinder(8, 10), Eigen::Vector3d(-20, -8, 30));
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
