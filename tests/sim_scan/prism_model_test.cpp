// The prism target's CAD model: closed, positive area and volume, asymmetric, and its binary STL
// round trip (own reader and registration's loadMesh).
#include "sim/prism_model.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "calib/dense_solvers.hpp"
#include "registration/mesh.hpp"
#include "registration/mesh_io.hpp"
#include "sim/stl_io.hpp"
#include "support/temp_dir.hpp"

namespace lscan::sim {
namespace {

TEST(PrismModel, ClosedOutwardAndAsymmetric) {
  const Mesh m = prismTargetMesh();
  ASSERT_EQ(m.faces.size(), m.materials.size());
  EXPECT_EQ(countOpenEdges(m), 0);
  EXPECT_GT(meshArea(m), 1000.0);
  // Union of shells: base 57600 + wedge 14336 + knob ~2118 + step 1960, overlaps counted twice.
  EXPECT_GT(meshVolume(m), 60000.0);
  int glass = 0;
  for (auto mat : m.materials) glass += mat == SurfaceMaterial::kGlass;
  EXPECT_EQ(glass, 2);
  // Distinct principal moments: no rotational symmetry that would make the pose ambiguous.
  const Eigen::Vector3d ev = calib::symmetricEigen(surfaceInertia(m)).values;
  EXPECT_GT((ev[1] - ev[0]) / ev[2], 0.02) << ev.transpose();
  EXPECT_GT((ev[2] - ev[1]) / ev[2], 0.02) << ev.transpose();
  // No mirror symmetry either: the area centroid is off both vertical mid-planes.
  Eigen::Vector3d c = Eigen::Vector3d::Zero();
  double area = 0;
  for (const auto& f : m.faces) {
    const auto& a = m.vertices_mm[f[0]];
    const double w = 0.5 * (m.vertices_mm[f[1]] - a).cross(m.vertices_mm[f[2]] - a).norm();
    c += w * (a + m.vertices_mm[f[1]] + m.vertices_mm[f[2]]) / 3.0;
    area += w;
  }
  c /= area;
  EXPECT_GT(std::abs(c.x()), 0.5);
  EXPECT_GT(std::abs(c.y()), 0.5);
}

TEST(PrismModel, BinaryStlRoundTrip) {
  const auto dir = test::freshTempDir("stl");
  const Mesh m = prismTargetMesh();
  const auto path = dir / "prism.stl";
  writeBinaryStl(path, m);
  EXPECT_EQ(std::filesystem::file_size(path), 84u + 50u * m.faces.size());
  EXPECT_LT(std::filesystem::file_size(path), 200u * 1024u);

  const Mesh back = readBinaryStl(path);
  ASSERT_EQ(back.faces.size(), m.faces.size());
  EXPECT_EQ(back.vertices_mm.size(), m.vertices_mm.size());
  EXPECT_EQ(countOpenEdges(back), 0);
  for (std::size_t f = 0; f < m.faces.size(); ++f) {
    for (int k = 0; k < 3; ++k) {
      EXPECT_LT((back.vertices_mm[back.faces[f][k]] - m.vertices_mm[m.faces[f][k]]).norm(), 1e-5);
    }
  }
  EXPECT_NEAR(meshArea(back), meshArea(m), 1e-3);
  EXPECT_NEAR(meshVolume(back), meshVolume(m), 1e-2);

  const registration::TriangleMesh loaded = registration::loadMesh(path);
  EXPECT_EQ(loaded.faces.size(), m.faces.size());
  EXPECT_NEAR(registration::surfaceArea(loaded), meshArea(m), 1e-3);
  std::filesystem::remove_all(dir);
}

TEST(PrismModel, ShortStlIsRejected) {
  const auto dir = test::freshTempDir("stl-bad");
  const auto path = dir / "bad.stl";
  writeBinaryStl(path, prismTargetMesh());
  std::filesystem::resize_file(path, 84 + 50 * 3 + 7);
  EXPECT_THROW(readBinaryStl(path), InputError);
  EXPECT_THROW(readBinaryStl(dir / "missing.stl"), InputError);
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace lscan::sim
