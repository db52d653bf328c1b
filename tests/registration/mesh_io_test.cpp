// Mesh loaders: round trips through every supported format and every rejected input.

#include "registration/mesh_io.hpp"

#include <gtest/gtest.h>

#include <algorithm>

#include <cstdint>
#include <cstring>
#include <fstream>
#include <random>
#include <string>

#include "registration/mesh.hpp"
#include "test_shapes.hpp"

namespace lscan::registration {
namespace {

namespace fs = std::filesystem;

class MeshIoTest : public ::testing::Test {
 protected:
  void SetUp() override {
    std::random_device rd;
    dir_ = fs::temp_directory_path() /
           ("lscan_mesh_io_" + std::to_string(rd()) + "_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name());
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path write(const std::string& name, const std::string& content) {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << content;
    return p;
  }
  fs::path dir_;
};

std::string asciiStl(const TriangleMesh& mesh, bool with_end = true) {
  std::string s = "solid test part\n";
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const Eigen::Vector3d n = faceNormal(mesh, static_cast<int>(f));
    s += "  facet normal " + std::to_string(n.x()) + " " + std::to_string(n.y()) + " " +
         std::to_string(n.z()) + "\n    outer loop\n";
    for (int idx : mesh.faces[f]) {
      const auto& v = mesh.vertices_mm[static_cast<size_t>(idx)];
      char line[160];
      std::snprintf(line, sizeof(line), "      vertex %.17g %.17g %.17g\n", v.x(), v.y(), v.z());
      s += line;
    }
    s += "    endloop\n  endfacet\n";
  }
  if (with_end) s += "endsolid test part\n";
  return s;
}

// Cube of side a as 8 vertices and 6 quads (CCW from outside).
const char* kCubeQuads[] = {"0 3 2 1", "4 5 6 7", "0 1 5 4", "1 2 6 5", "2 3 7 6", "3 0 4 7"};
std::vector<Eigen::Vector3d> cubeVertices(double a) {
  return {{0, 0, 0}, {a, 0, 0}, {a, a, 0}, {0, a, 0}, {0, 0, a}, {a, 0, a}, {a, a, a}, {0, a, a}};
}

TEST_F(MeshIoTest, BinaryStlRoundTrip) {
  const TriangleMesh mesh = test::makeNotchedPrism();
  const fs::path p = dir_ / "part.stl";
  saveBinaryStl(p, mesh);
  EXPECT_EQ(fs::file_size(p), 84u + 50u * mesh.faces.size());
  const TriangleMesh back = loadMesh(p);
  ASSERT_EQ(back.faces.size(), mesh.faces.size());
  EXPECT_EQ(back.vertices_mm.size(), mesh.vertices_mm.size());  // shared vertices merged again
  EXPECT_NEAR(surfaceArea(back), surfaceArea(mesh), 1e-9 * surfaceArea(mesh));
  for (size_t f = 0; f < mesh.faces.size(); ++f)
    for (int k = 0; k < 3; ++k)
      EXPECT_TRUE(back.vertices_mm[static_cast<size_t>(back.faces[f][k])].isApprox(
          mesh.vertices_mm[static_cast<size_t>(mesh.faces[f][k])], 1e-7));
}

TEST_F(MeshIoTest, BinaryStlWhoseHeaderStartsWithSolidIsStillBinary) {
  const TriangleMesh mesh = test::makeNotchedPrism();
  const fs::path p = dir_ / "tricky.stl";
  saveBinaryStl(p, mesh);
  {
    std::fstream f(p, std::ios::in | std::ios::out | std::ios::binary);
    f.write("solid exported by a CAD tool", 28);
  }
  const TriangleMesh back = loadMesh(p);
  EXPECT_EQ(back.faces.size(), mesh.faces.size());
  EXPECT_NEAR(surfaceArea(back), surfaceArea(mesh), 1e-6);
}

TEST_F(MeshIoTest, AsciiStl) {
  const TriangleMesh mesh = test::makeNotchedPrism();
  const TriangleMesh back = loadMesh(write("part.STL", asciiStl(mesh)));
  EXPECT_EQ(back.faces.size(), mesh.faces.size());
  EXPECT_EQ(back.vertices_mm.size(), mesh.vertices_mm.size());
  EXPECT_NEAR(surfaceArea(back), surfaceArea(mesh), 1e-9);
}

TEST_F(MeshIoTest, AsciiPlyWithQuadsIsFanTriangulated) {
  std::string s =
      "ply\nformat ascii 1.0\ncomment cube\nelement vertex 8\nproperty float x\n"
      "property float y\nproperty float z\nelement face 6\n"
      "property list uchar int vertex_indices\nend_header\n";
  for (const auto& v : cubeVertices(20))
    s += std::to_string(v.x()) + " " + std::to_string(v.y()) + " " + std::to_string(v.z()) + "\n";
  for (const char* q : kCubeQuads) s += std::string("4 ") + q + "\n";
  const TriangleMesh mesh = loadMesh(write("cube.ply", s));
  EXPECT_EQ(mesh.faces.size(), 12u);
  EXPECT_NEAR(surfaceArea(mesh), 6 * 400.0, 1e-9);
  // Outward winding kept: normals point away from the centre.
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    const Eigen::Vector3d a = mesh.vertices_mm[static_cast<size_t>(mesh.faces[f][0])];
    EXPECT_GT(faceNormal(mesh, static_cast<int>(f)).dot(a - Eigen::Vector3d(10, 10, 10)), 0.0);
  }
}

std::string binaryPlyCube(double a, size_t drop_bytes = 0) {
  std::string s =
      "ply\nformat binary_little_endian 1.0\nelement vertex 8\nproperty double x\n"
      "property double y\nproperty double z\nproperty uchar red\nelement face 6\n"
      "property list uchar int vertex_indices\nproperty int flags\nend_header\n";
  for (const auto& v : cubeVertices(a)) {
    s.append(reinterpret_cast<const char*>(v.data()), 24);
    s.push_back(static_cast<char>(200));
  }
  for (const char* q : kCubeQuads) {
    s.push_back(4);
    int idx[4];
    std::sscanf(q, "%d %d %d %d", &idx[0], &idx[1], &idx[2], &idx[3]);
    s.append(reinterpret_cast<const char*>(idx), 16);
    const int flags = 7;
    s.append(reinterpret_cast<const char*>(&flags), 4);
  }
  s.erase(s.size() - std::min(drop_bytes, s.size()));  // (resize: a GCC 12 stringop false positive)
  return s;
}

TEST_F(MeshIoTest, BinaryLittleEndianPlySkipsExtraProperties) {
  const TriangleMesh mesh = loadMesh(write("cube.ply", binaryPlyCube(20)));
  EXPECT_EQ(mesh.vertices_mm.size(), 8u);
  EXPECT_EQ(mesh.faces.size(), 12u);
  EXPECT_NEAR(surfaceArea(mesh), 2400.0, 1e-9);
  EXPECT_EQ(mesh.vertices_mm[6], Eigen::Vector3d(20, 20, 20));
}

TEST_F(MeshIoTest, ObjPolygonsSlashesAndNegativeIndices) {
  std::string s = "# cube\no cube\n";
  for (const auto& v : cubeVertices(20))
    s += "v " + std::to_string(v.x()) + " " + std::to_string(v.y()) + " " + std::to_string(v.z()) +
         "\n";
  s += "vn 0 0 1\nvt 0 0\n";
  s += "f 1//1 4//1 3//1 2//1\n";      // 0 3 2 1 with v//vn references
  s += "f 5/1/1 6/1/1 7/1/1 8/1/1\n";  // v/vt/vn
  s += "f -8 -7 -3 -4\n";              // 0 1 5 4, relative
  s += "f 2 3 7 6\nf 3 4 8 7\r\nf 4 1 5 8\n";
  const TriangleMesh mesh = loadMesh(write("cube.obj", s));
  EXPECT_EQ(mesh.faces.size(), 12u);
  EXPECT_NEAR(surfaceArea(mesh), 2400.0, 1e-9);
}

// ---- bad inputs

std::string loadError(const fs::path& p, const MeshLoadOptions& options = {}) {
  try {
    loadMesh(p, options);
  } catch (const ModelLoadError& e) {
    EXPECT_EQ(e.file(), p.string());
    return e.what();
  }
  ADD_FAILURE() << "no ModelLoadError for " << p;
  return {};
}

TEST_F(MeshIoTest, RejectsTruncatedFiles) {
  const TriangleMesh mesh = test::makeNotchedPrism();
  const fs::path bin = dir_ / "cut.stl";
  saveBinaryStl(bin, mesh);
  fs::resize_file(bin, fs::file_size(bin) - 20);
  EXPECT_NE(loadError(bin).find("truncated"), std::string::npos) << loadError(bin);

  std::string ascii = asciiStl(mesh, /*with_end=*/true);
  const std::string cut = ascii.substr(0, ascii.find("endloop", ascii.size() / 2));
  EXPECT_NE(loadError(write("cut_ascii.stl", cut)).find("truncated"), std::string::npos);
  EXPECT_NE(loadError(write("noend.stl", asciiStl(mesh, false))).find("endsolid"),
            std::string::npos);
  EXPECT_NE(loadError(write("cut.ply", binaryPlyCube(20, 5))).find("truncated"), std::string::npos);
  EXPECT_NE(loadError(write("tiny.stl", "\x01\x02\x03")).find("not an STL"), std::string::npos);
  EXPECT_NE(loadError(write("empty.stl", "")).find("empty"), std::string::npos);
}

TEST_F(MeshIoTest, RejectsUnknownFormats) {
  EXPECT_NE(loadError(write("part.step", "ISO-10303-21;")).find("unknown model format"),
            std::string::npos);
  EXPECT_NE(loadError(write("notply.ply", "solid x\n")).find("not a PLY"), std::string::npos);
  EXPECT_NE(loadError(write("bigendian.ply", "ply\nformat binary_big_endian 1.0\nend_header\n"))
                .find("big_endian"),
            std::string::npos);
  EXPECT_NE(loadError(write("points.ply",
                            "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\n"
                            "property float y\nproperty float z\nend_header\n1 2 3\n"))
                .find("no face"),
            std::string::npos);
  EXPECT_NE(loadError(write("bad.obj", "v 0 0 0\nv 1 0 0\nf 1 2 3\n")).find("out of range"),
            std::string::npos);
}

TEST_F(MeshIoTest, RejectsZeroAreaAndNonFiniteVertices) {
  TriangleMesh flat;
  flat.vertices_mm = {{0, 0, 0}, {10, 0, 0}, {20, 0, 0}};
  flat.faces = {{0, 1, 2}};
  const fs::path p = dir_ / "flat.stl";
  saveBinaryStl(p, flat);
  EXPECT_NE(loadError(p).find("zero surface area"), std::string::npos);

  TriangleMesh bad = test::makeNotchedPrism();
  std::string s = asciiStl(bad);
  s.replace(s.find("vertex ") + 7, 1, "nan ");
  EXPECT_NE(loadError(write("nan.stl", s)).find("not finite"), std::string::npos);
}

TEST_F(MeshIoTest, ModelInMetresIsDetectedAndScaledWhenDeclared) {
  const fs::path p = dir_ / "metres.stl";
  saveBinaryStl(p, test::makeNotchedPrism(0.001));  // 80 x 50 x 30 mm written in metres
  const std::string what = loadError(p);
  EXPECT_NE(what.find("metres"), std::string::npos) << what;
  EXPECT_NE(what.find("1000"), std::string::npos) << what;
  MeshLoadOptions metres;
  metres.file_unit = LengthUnit::kMetre;
  const TriangleMesh mesh = loadMesh(p, metres);
  EXPECT_NEAR(boundingBox(mesh).diagonal_mm(), std::sqrt(80.0 * 80 + 50 * 50 + 30 * 30), 1e-4);
}

}  // namespace
}  // namespace lscan::registration
