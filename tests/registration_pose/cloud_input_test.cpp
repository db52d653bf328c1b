// Cloud file input through PCL's readers: what lscan scan writes (binary PCD and PLY), ordinary
// ASCII files, and every bad input named by its file.

#include "apps/cloud_input.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>
#include <string>

#include "calib/input_error.hpp"
#include "pipeline/point_cloud.hpp"

namespace lscan::apps {
namespace {

namespace fs = std::filesystem;

class CloudInputTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("lscan_cloud_input_" + std::to_string(std::random_device{}()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p, std::ios::binary) << text;
    return p;
  }
  /// The reason of the InputError reading `p` throws (fails the test if none).
  std::string errorOf(const fs::path& p, const CloudInputOptions& options = {}) {
    try {
      (void)readCloudInput(p, options);
    } catch (const InputError& e) {
      EXPECT_EQ(e.file(), p.string());
      return e.what();
    }
    ADD_FAILURE() << "no error for " << p;
    return "";
  }
  fs::path dir_;
};

pipeline::PointCloud someCloud(std::size_t n) {
  pipeline::PointCloud c;
  std::mt19937 rng(5);
  std::uniform_real_distribution<double> u(-300.0, 300.0);
  for (std::size_t i = 0; i < n; ++i) {
    c.points_base_mm.emplace_back(u(rng), u(rng), u(rng));
    c.frame.push_back(static_cast<std::uint32_t>(i / 100));
    c.line.push_back(static_cast<std::uint16_t>(i % 1280));
    c.intensity.push_back(static_cast<std::uint8_t>(i % 256));
    c.width_px.push_back(3.5f);
  }
  return c;
}

TEST_F(CloudInputTest, ReadsWhatTheFramePipelineWrites) {
  const pipeline::PointCloud cloud = someCloud(1000);
  for (const char* name : {"scan.pcd", "scan.ply", "SCAN.PLY"}) {
    const fs::path p = dir_ / name;
    pipeline::writePointCloud(p, cloud, *pipeline::cloudFormatFromPath(p));
    const CloudInput in = readCloudInput(p);
    ASSERT_EQ(in.points_mm.size(), cloud.size()) << name;
    EXPECT_EQ(in.non_finite_dropped, 0u);
    for (std::size_t i = 0; i < cloud.size(); ++i) {
      // float32 in the file
      ASSERT_LT((in.points_mm[i] - cloud.points_base_mm[i]).norm(), 1e-4) << name << " " << i;
    }
  }
}

std::string asciiPcd(const std::vector<std::string>& rows) {
  std::string s = "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";
  s += "WIDTH " + std::to_string(rows.size()) + "\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS " +
       std::to_string(rows.size()) + "\nDATA ascii\n";
  for (const auto& r : rows) s += r + "\n";
  return s;
}

TEST_F(CloudInputTest, AsciiPcdAndPlyWithHoles) {
  std::vector<std::string> rows;
  for (int i = 0; i < 200; ++i) rows.push_back(std::to_string(i) + " 2.5 -3");
  rows[7] = "nan nan nan";  // an organised cloud's hole
  const CloudInput pcd = readCloudInput(write("a.pcd", asciiPcd(rows)));
  EXPECT_EQ(pcd.points_in_file, 200u);
  EXPECT_EQ(pcd.non_finite_dropped, 1u);
  ASSERT_EQ(pcd.points_mm.size(), 199u);
  EXPECT_EQ(pcd.points_mm[7], Eigen::Vector3d(8, 2.5, -3));

  std::string ply = "ply\nformat ascii 1.0\nelement vertex 150\nproperty float x\nproperty float y\n"
                    "property float z\nproperty uchar red\nend_header\n";
  for (int i = 0; i < 150; ++i) ply += "1 " + std::to_string(i) + " 2 255\n";
  const CloudInput in = readCloudInput(write("a.ply", ply));
  ASSERT_EQ(in.points_mm.size(), 150u);
  EXPECT_EQ(in.points_mm[149], Eigen::Vector3d(1, 149, 2));
}

TEST_F(CloudInputTest, BadInputs) {
  EXPECT_NE(errorOf(dir_ / "missing.pcd").find("not found"), std::string::npos);
  EXPECT_NE(errorOf(write("cloud.xyz", "1 2 3\n")).find("unknown cloud format"), std::string::npos);
  EXPECT_NE(errorOf(write("empty.pcd", "")).find("empty"), std::string::npos);
  EXPECT_NE(errorOf(write("garbage.ply", "this is not a ply file\n")).find("not a readable"),
            std::string::npos);
  // NaN-laden: most points are NaN.
  std::vector<std::string> rows(300, "nan nan nan");
  for (int i = 0; i < 100; ++i) rows[static_cast<std::size_t>(i)] = "1 2 3";
  EXPECT_NE(errorOf(write("nan.pcd", asciiPcd(rows))).find("NaN"), std::string::npos);
  // No points / too few.
  EXPECT_NE(errorOf(write("none.pcd", asciiPcd({}))).find("no points"), std::string::npos);
  EXPECT_NE(errorOf(write("few.pcd", asciiPcd({"1 2 3", "4 5 6"}))).find("finite points"),
            std::string::npos);
  // No z field.
  const std::string xy =
      "VERSION 0.7\nFIELDS x y\nSIZE 4 4\nTYPE F F\nCOUNT 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\n"
      "DATA ascii\n1 2\n";
  EXPECT_NE(errorOf(write("xy.pcd", xy)).find("no field 'z'"), std::string::npos);
  // A binary PCD cut in the middle of its data.
  const fs::path full = dir_ / "full.pcd";
  pipeline::writePointCloud(full, someCloud(1000), pipeline::CloudFormat::kPcd);
  std::ifstream f(full, std::ios::binary);
  std::string bytes((std::istreambuf_iterator<char>(f)), std::istreambuf_iterator<char>());
  const fs::path cut = write("cut.pcd", bytes.substr(0, bytes.size() / 2));
  EXPECT_FALSE(errorOf(cut).empty());
  const fs::path cut_ply = dir_ / "cut.ply";
  pipeline::writePointCloud(cut_ply, someCloud(1000), pipeline::CloudFormat::kPly);
  std::ifstream g(cut_ply, std::ios::binary);
  std::string ply_bytes((std::istreambuf_iterator<char>(g)), std::istreambuf_iterator<char>());
  EXPECT_FALSE(errorOf(write("cut2.ply", ply_bytes.substr(0, ply_bytes.size() / 3))).empty());
}

}  // namespace
}  // namespace lscan::apps
