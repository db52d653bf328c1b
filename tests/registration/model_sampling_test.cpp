// Surface sampling: area-uniform, on the surface, deterministic; visible-side crop.

#include "registration/model_sampling.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <utility>

#include "test_shapes.hpp"

namespace lscan::registration {
namespace {

TEST(ModelSampling, PointsFollowFaceAreas) {
  const TriangleMesh mesh = test::makeTwoTriangles();  // areas 50 and 150 mm^2
  ASSERT_NEAR(faceArea(mesh, 1) / faceArea(mesh, 0), 3.0, 1e-12);
  SurfaceSamplingOptions options;
  options.point_count = 40000;
  options.seed = 7;
  const OrientedCloud cloud = sampleSurface(mesh, options);
  ASSERT_EQ(cloud.size(), 40000u);
  int in_small = 0;
  Eigen::Vector3d mean_small = Eigen::Vector3d::Zero();
  for (size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d& p = cloud.points_mm[i];
    EXPECT_EQ(cloud.normals[i], Eigen::Vector3d(0, 0, 1));
    EXPECT_EQ(p.z(), 0.0);
    if (p.x() <= 10.0) {  // inside triangle 0: x, y >= 0, x + y <= 10
      ++in_small;
      mean_small += p;
      EXPECT_GE(p.x(), 0.0);
      EXPECT_GE(p.y(), 0.0);
      EXPECT_LE(p.x() + p.y(), 10.0 + 1e-12);
    } else {  // inside triangle 1: y >= 0, x >= 20, right of the edge (50,0)-(20,10)
      EXPECT_GE(p.x(), 20.0);
      EXPECT_GE(p.y(), 0.0);
      EXPECT_LE(p.y(), 10.0 * (50.0 - p.x()) / 30.0 + 1e-12);
    }
  }
  // Binomial(n = 40000, p = 1/4): sd = 86.6; 4 sd bound.
  EXPECT_NEAR(in_small, 10000, 4 * 86.6);
  // Uniform inside the triangle: the mean is the centroid (per-axis sd ~ 2.36 / sqrt(10000)).
  mean_small /= in_small;
  EXPECT_NEAR(mean_small.x(), 10.0 / 3.0, 0.1);
  EXPECT_NEAR(mean_small.y(), 10.0 / 3.0, 0.1);
}

TEST(ModelSampling, DeterministicPerSeed) {
  const TriangleMesh mesh = test::makeNotchedPrism();
  SurfaceSamplingOptions options;
  options.point_count = 1000;
  const OrientedCloud a = sampleSurface(mesh, options);
  const OrientedCloud b = sampleSurface(mesh, options);
  options.seed = 2;
  const OrientedCloud c = sampleSurface(mesh, options);
  EXPECT_EQ(a.points_mm, b.points_mm);
  EXPECT_NE(a.points_mm, c.points_mm);
}

TEST(ModelSampling, PrismSamplesLieOnFacesWithOutwardNormals) {
  const TriangleMesh mesh = test::makeNotchedPrism();
  const OrientedCloud cloud = sampleSurface(mesh, {.point_count = 5000, .seed = 3});
  const Eigen::Vector3d inside(40, 20, 15);  // a point inside the solid, in front of every face
  int outward = 0;
  for (size_t i = 0; i < cloud.size(); ++i) {
    EXPECT_NEAR(cloud.normals[i].norm(), 1.0, 1e-12);
    if (cloud.normals[i].dot(cloud.points_mm[i] - inside) > 0) ++outward;
  }
  // Only the notch's inner faces can face the interior point; they hold < 10 % of the area.
  EXPECT_GT(outward, 0.9 * 5000);
}

TEST(ModelSampling, CropKeepsTheSideFacingTheSensor) {
  const TriangleMesh mesh = test::makeNotchedPrism();
  const OrientedCloud cloud = sampleSurface(mesh, {.point_count = 20000, .seed = 4});
  const OrientedCloud top = cropToVisibleSide(cloud, Eigen::Vector3d(0, 0, -2));  // looking down
  ASSERT_FALSE(top.points_mm.empty());
  for (size_t i = 0; i < top.size(); ++i) {
    EXPECT_EQ(top.normals[i], Eigen::Vector3d(0, 0, 1));
    EXPECT_DOUBLE_EQ(top.points_mm[i].z(), 30.0);
  }
  // The top holds cap_area / total_area of the samples.
  const double cap = 80.0 * 50.0 - 20.0 * 20.0 / 2.0 - 10.0 * 15.0;
  const double share = cap / surfaceArea(mesh);
  const double sd = std::sqrt(20000 * share * (1 - share));
  EXPECT_NEAR(static_cast<double>(top.size()), 20000 * share, 4 * sd);
}

TEST(ModelSampling, WindingNumberCountsTheSolidsAroundAPoint) {
  // Two overlapping boxes in one mesh (a CAD union that was never merged).
  TriangleMesh mesh = test::makeBox(40, 20, 10);
  const TriangleMesh other = test::makeBox(20, 40, 20);
  const int offset = static_cast<int>(mesh.vertices_mm.size());
  mesh.vertices_mm.insert(mesh.vertices_mm.end(), other.vertices_mm.begin(), other.vertices_mm.end());
  for (const auto& f : other.faces) mesh.faces.push_back({f[0] + offset, f[1] + offset, f[2] + offset});
  // 24 faces, each within 2e-6 rad: well within 1e-4 of the integer.
  EXPECT_NEAR(windingNumber(mesh, {15, 0, 5}), 1.0, 1e-4);   // first box only
  EXPECT_NEAR(windingNumber(mesh, {0, 15, 15}), 1.0, 1e-4);  // second box only
  EXPECT_NEAR(windingNumber(mesh, {1, 2, 3}), 2.0, 1e-4);    // both
  EXPECT_NEAR(windingNumber(mesh, {30, 30, 30}), 0.0, 1e-4);
  EXPECT_NEAR(windingNumber(mesh, {0, 0, -0.01}), 0.0, 1e-4);  // just below the common bottom

  // Samples of the outer surface only: none inside either box, every face of the union's
  // outside sampled; keeping the interior faces (1200 of 6800 mm^2) puts ~18 % inside.
  const auto strictlyInside = [](const Eigen::Vector3d& p) {
    const bool a = std::abs(p.x()) < 20 - 1e-6 && std::abs(p.y()) < 10 - 1e-6 && p.z() > 1e-6 &&
                   p.z() < 10 - 1e-6;
    const bool b = std::abs(p.x()) < 10 - 1e-6 && std::abs(p.y()) < 20 - 1e-6 && p.z() > 1e-6 &&
                   p.z() < 20 - 1e-6;
    return a || b;
  };
  const OrientedCloud outer = sampleSurface(mesh, {.point_count = 20000, .seed = 3});
  ASSERT_EQ(outer.size(), 20000u);
  int inside = 0;
  for (const auto& p : outer.points_mm) inside += strictlyInside(p);
  EXPECT_EQ(inside, 0);
  const OrientedCloud all =
      sampleSurface(mesh, {.point_count = 20000, .seed = 3, .drop_interior = false});
  int inside_all = 0;
  for (const auto& p : all.points_mm) inside_all += strictlyInside(p);
  EXPECT_GT(inside_all, 2000);
  std::printf("[ interior ] %d of %zu samples inside without the winding test, 0 with it\n",
              inside_all, all.size());
}

TEST(ModelSampling, OpenOrInsideOutMeshesAreSampledWhole) {
  // An open surface keeps every sample (winding ~ -0.5 just outside a lone triangle)...
  const OrientedCloud open = sampleSurface(test::makeTwoTriangles(), {.point_count = 1000});
  EXPECT_EQ(open.size(), 1000u);
  // ...and so does an inside-out solid (every offset point would be "inside").
  TriangleMesh inverted = test::makeBox(10, 10, 10);
  for (auto& f : inverted.faces) std::swap(f[1], f[2]);
  EXPECT_NEAR(windingNumber(inverted, {0, 0, 5}), -1.0, 1e-4);
  EXPECT_EQ(sampleSurface(inverted, {.point_count = 1000}).size(), 1000u);
}

}  // namespace
}  // namespace lscan::registration
