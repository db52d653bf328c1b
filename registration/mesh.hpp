#pragma once
/// A triangle mesh in the object (model) frame, in millimetres: the target's CAD model.

#include <Eigen/Core>
#include <array>
#include <vector>

namespace lscan::registration {

/// Indexed triangle mesh. Faces are counter-clockwise seen from outside (STL convention), so the
/// right-hand normal (b - a) x (c - a) points out of the solid.
struct TriangleMesh {
  std::vector<Eigen::Vector3d> vertices_mm;
  std::vector<std::array<int, 3>> faces;
};

/// Axis-aligned bounding box of the vertices (mm). Empty mesh: min > max.
struct BoundingBox {
  Eigen::Vector3d min_mm;
  Eigen::Vector3d max_mm;
  double diagonal_mm() const { return (max_mm - min_mm).norm(); }
};
BoundingBox boundingBox(const TriangleMesh& mesh);

/// Area of face `face` (mm^2). Precondition: 0 <= face < faces.size(), indices valid.
double faceArea(const TriangleMesh& mesh, int face);

/// Total surface area (mm^2).
double surfaceArea(const TriangleMesh& mesh);

/// Unit outward normal of face `face`; zero vector for a degenerate face.
Eigen::Vector3d faceNormal(const TriangleMesh& mesh, int face);

/// Generalised winding number of the mesh about `point_mm`: sum of the faces' signed solid angles
/// / 4 pi (Van Oosterom & Strackee 1983). 1 inside a closed outward-oriented solid, 0 outside; a
/// union of overlapping solids counts each one, so > 0.5 means inside at least one of them.
/// O(faces); each face's angle to within 2e-6 rad (a polynomial atan2): within 1e-6 x faces.
double windingNumber(const TriangleMesh& mesh, const Eigen::Vector3d& point_mm);

}  // namespace lscan::registration
