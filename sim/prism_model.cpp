#include "sim/prism_model.hpp"

#include <Eigen/Geometry>
#include <cmath>
#include <map>
#include <utility>

namespace lscan::sim {
namespace {

/// Appends a closed prism: the polygon `xz` (counter-clockwise with x right, z up, convex)
/// extruded along y from y0 to y1. Side face i (edge xz[i] -> xz[i+1]) gets side_material(i).
template <typename SideMaterial>
void addExtrusionY(Mesh& m, const std::vector<Eigen::Vector2d>& xz, double y0, double y1,
                   SurfaceMaterial cap_material, SideMaterial side_material) {
  const int n = static_cast<int>(xz.size());
  const int base = static_cast<int>(m.vertices_mm.size());
  for (const auto& q : xz) m.vertices_mm.emplace_back(q.x(), y0, q.y());
  for (const auto& q : xz) m.vertices_mm.emplace_back(q.x(), y1, q.y());
  auto add = [&](int a, int b, int c, SurfaceMaterial mat) {
    m.faces.push_back({base + a, base + b, base + c});
    m.materials.push_back(mat);
  };
  // The CCW (x, z) orientation has normal x cross z = -y: the y0 cap as is, the y1 cap reversed.
  for (int i = 1; i + 1 < n; ++i) {
    add(0, i, i + 1, cap_material);
    add(n, n + i + 1, n + i, cap_material);
  }
  for (int i = 0; i < n; ++i) {
    const int j = (i + 1) % n;
    const SurfaceMaterial mat = side_material(i);
    add(i, n + i, n + j, mat);
    add(i, n + j, j, mat);
  }
}

std::vector<Eigen::Vector2d> rectangle(double x0, double x1, double z0, double z1) {
  return {{x0, z0}, {x1, z0}, {x1, z1}, {x0, z1}};
}

}  // namespace

Mesh prismTargetMesh() {
  Mesh m;
  const auto housing = [](int) { return SurfaceMaterial::kHousing; };
  // Base block 60 x 40 x 24.
  addExtrusionY(m, rectangle(-30, 30, 0, 24), -20, 20, SurfaceMaterial::kHousing, housing);
  // Prism wedge on top, offset to -x; its sloped face (edge 1) is the glass, rising 28 mm over
  // 32 mm (41 deg), facing +x and up. Its bottom is sunk 2 mm into the base.
  addExtrusionY(m, {{-28, 22}, {4, 22}, {-28, 50}}, -16, 16, SurfaceMaterial::kHousing,
                [](int i) { return i == 1 ? SurfaceMaterial::kGlass : SurfaceMaterial::kHousing; });
  // Cylindrical knob on the +y side (axis along y, radius 7, 12 mm proud of the face).
  std::vector<Eigen::Vector2d> circle;
  constexpr int kSegments = 20;
  for (int i = 0; i < kSegments; ++i) {
    const double a = 2.0 * M_PI * i / kSegments;
    circle.emplace_back(12.0 + 7.0 * std::cos(a), 12.0 + 7.0 * std::sin(a));
  }
  addExtrusionY(m, circle, 18, 32, SurfaceMaterial::kHousing, housing);
  // Step block on the +x, -y corner of the top.
  addExtrusionY(m, rectangle(16, 30, 22, 32), -20, -6, SurfaceMaterial::kHousing, housing);
  return m;
}

double meshArea(const Mesh& mesh) {
  double area = 0.0;
  for (const auto& f : mesh.faces) {
    const Eigen::Vector3d& a = mesh.vertices_mm[f[0]];
    area += 0.5 * (mesh.vertices_mm[f[1]] - a).cross(mesh.vertices_mm[f[2]] - a).norm();
  }
  return area;
}

double meshVolume(const Mesh& mesh) {
  double six_v = 0.0;
  for (const auto& f : mesh.faces) {
    six_v += mesh.vertices_mm[f[0]].dot(mesh.vertices_mm[f[1]].cross(mesh.vertices_mm[f[2]]));
  }
  return six_v / 6.0;
}

int countOpenEdges(const Mesh& mesh) {
  std::map<std::pair<int, int>, int> count;
  for (const auto& f : mesh.faces) {
    for (int k = 0; k < 3; ++k) {
      const int a = f[k], b = f[(k + 1) % 3];
      ++count[{std::min(a, b), std::max(a, b)}];
    }
  }
  int open = 0;
  for (const auto& kv : count) open += kv.second != 2;
  return open;
}

Eigen::Matrix3d surfaceInertia(const Mesh& mesh) {
  double area = 0.0;
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& f : mesh.faces) {
    const Eigen::Vector3d& a = mesh.vertices_mm[f[0]];
    const Eigen::Vector3d& b = mesh.vertices_mm[f[1]];
    const Eigen::Vector3d& c = mesh.vertices_mm[f[2]];
    const double w = 0.5 * (b - a).cross(c - a).norm();
    area += w;
    centroid += w * (a + b + c) / 3.0;
  }
  centroid /= area;
  // Exact second moment of a triangle: (A / 12) (sum v_i v_i^T + (sum v_i)(sum v_i)^T).
  Eigen::Matrix3d M = Eigen::Matrix3d::Zero();
  for (const auto& f : mesh.faces) {
    const Eigen::Vector3d a = mesh.vertices_mm[f[0]] - centroid;
    const Eigen::Vector3d b = mesh.vertices_mm[f[1]] - centroid;
    const Eigen::Vector3d c = mesh.vertices_mm[f[2]] - centroid;
    const double w = 0.5 * (b - a).cross(c - a).norm();
    const Eigen::Vector3d s = a + b + c;
    M += w / 12.0 * (a * a.transpose() + b * b.transpose() + c * c.transpose() + s * s.transpose());
  }
  return M.trace() * Eigen::Matrix3d::Identity() - M;
}

}  // namespace lscan::sim
