#include "registration/mesh.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>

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

namespace {
/// atan2 to within 2e-6 rad (a degree-11 odd minimax polynomial for atan on [0, 1]), several
/// times faster than std::atan2: the winding number only needs to tell 0 from 1.
double fastAtan2(double y, double x) {
  const double ax = std::abs(x), ay = std::abs(y);
  const double hi = std::max(ax, ay);
  if (hi == 0.0) return 0.0;
  const double t = std::min(ax, ay) / hi;
  const double t2 = t * t;
  double a = t * (0.99997726 +
                  t2 * (-0.33262347 + t2 * (0.19354346 +
                                            t2 * (-0.11643287 + t2 * (0.05265332 - t2 * 0.01172120)))));
  if (ay > ax) a = 0.5 * std::numbers::pi - a;
  if (x < 0.0) a = std::numbers::pi - a;
  return y < 0.0 ? -a : a;
}
}  // namespace

double windingNumber(const TriangleMesh& mesh, const Eigen::Vector3d& point_mm) {
  double solid_angle = 0.0;
  for (const auto& f : mesh.faces) {
    const Eigen::Vector3d a = mesh.vertices_mm[static_cast<size_t>(f[0])] - point_mm;
    const Eigen::Vector3d b = mesh.vertices_mm[static_cast<size_t>(f[1])] - point_mm;
    const Eigen::Vector3d c = mesh.vertices_mm[static_cast<size_t>(f[2])] - point_mm;
    const double la = a.norm(), lb = b.norm(), lc = c.norm();
    // tan(Omega / 2) = a . (b x c) / (|a||b||c| + (a.b)|c| + (a.c)|b| + (b.c)|a|)
    const double numerator = a.dot(b.cross(c));
    const double denominator = la * lb * lc + a.dot(b) * lc + a.dot(c) * lb + b.dot(c) * la;
    solid_angle += 2.0 * fastAtan2(numerator, denominator);
  }
  return solid_angle / (4.0 * std::numbers::pi);
}

}  // namespace lscan::registration
