#include "registration/mesh.hpp"

#include <Eigen/Geometry>
#include <limits>

namespace lscan::registration {

BoundingBox boundingBox(const TriangleMesh& mesh) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  BoundingBox box{Eigen::Vector3d::Constant(kInf), Eigen::Vector3d::Constant(-kInf)};
  for (const Eigen::Vector3d& v : mesh.vertices_mm) {
    box.min_mm = box.min_mm.cwiseMin(v);
    box.max_mm = box.max_mm.cwiseMax(v);
  }
  return box;
}

namespace {
Eigen::Vector3d faceCross(const TriangleMesh& mesh, int face) {
  const auto& f = mesh.faces[static_cast<size_t>(face)];
  const Eigen::Vector3d& a = mesh.vertices_mm[static_cast<size_t>(f[0])];
  const Eigen::Vector3d& b = mesh.vertices_mm[static_cast<size_t>(f[1])];
  const Eigen::Vector3d& c = mesh.vertices_mm[static_cast<size_t>(f[2])];
  return (b - a).cross(c - a);
}
}  // namespace

double faceArea(const TriangleMesh& mesh, int face) { return 0.5 * faceCross(mesh, face).norm(); }

double surfaceArea(const TriangleMesh& mesh) {
  double area = 0.0;
  for (size_t i = 0; i < mesh.faces.size(); ++i) area += faceArea(mesh, static_cast<int>(i));
  return area;
}

Eigen::Vector3d faceNormal(const TriangleMesh& mesh, int face) {
  const Eigen::Vector3d n = faceCross(mesh, face);
  const double len = n.norm();
  return len > 0.0 ? Eigen::Vector3d(n / len) : Eigen::Vector3d::Zero();
}

}  // namespace lscan::registration
