#pragma once
/// The CAD model of the scanned object: a prism target for a total station (paper Fig. 10), a
/// housing with a glass prism face, as a triangle mesh in mm. Object frame: origin at the centre
/// of the bottom face of the base block, x along its long side, z up; the object stands on its
/// bottom face (z = 0). Made of closed shells (each edge shared by exactly two faces of its
/// shell), counter-clockwise seen from outside; shells may overlap (a union, not a boolean).
/// Asymmetric, so its pose is unique: a 60 x 40 x 24 mm base block, a tilted prism wedge on top
/// offset to -x whose sloped face is the glass, a cylindrical knob on the +y side, and a step
/// block on the +x, -y corner.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <vector>

namespace lscan::sim {

enum class SurfaceMaterial : std::uint8_t {
  kHousing = 0,   ///< matte painted housing
  kGlass = 1,     ///< the shiny prism face (spurious reflections)
  kPlatform = 2,  ///< the matte rotary platform (scene only, not in the model)
};

/// Indexed triangle mesh with one material per face.
struct Mesh {
  std::vector<Eigen::Vector3d> vertices_mm;
  std::vector<std::array<int, 3>> faces;
  std::vector<SurfaceMaterial> materials;  ///< per face
};

/// The prism target described above (about 100 faces).
Mesh prismTargetMesh();

/// Total surface area (mm^2).
double meshArea(const Mesh& mesh);

/// Enclosed volume (mm^3) by the divergence theorem: positive for outward-facing closed shells
/// (overlapping shells count twice).
double meshVolume(const Mesh& mesh);

/// Number of edges not shared by exactly two faces (0 for closed, manifold shells).
int countOpenEdges(const Mesh& mesh);

/// Second moment of the surface about its area centroid (mm^4, area-weighted, thin shell).
Eigen::Matrix3d surfaceInertia(const Mesh& mesh);

}  // namespace lscan::sim
