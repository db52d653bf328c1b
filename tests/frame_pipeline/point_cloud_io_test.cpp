// PCD and PLY writers: read back with a small independent parser, field by field, and the
// atomic-write and bad-path behaviour.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <random>
#include <sstream>
#include <string>

#include "calib/input_error.hpp"
#include "pipeline/point_cloud.hpp"
#include "synthetic_scan.hpp"

namespace lscan::pipeline {
namespace {

namespace fs = std::filesystem;

PointCloud randomCloud(std::size_t n) {
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> coord(-500.0, 500.0);
  PointCloud c;
  for (std::size_t i = 0; i < n; ++i) {
    c.points_base_mm.emplace_back(coord(rng), coord(rng), coord(rng));
    c.frame.push_back(static_cast<std::uint32_t>(rng()));
    c.line.push_back(static_cast<std::uint16_t>(rng()));
    c.intensity.push_back(static_cast<std::uint8_t>(rng()));
    c.width_px.push_back(static_cast<float>(coord(rng) * 0.01));
  }
  return c;
}

struct ParsedFile {
  std::vector<std::string> header;  // lines up to and including the data marker
  std::string data;                 // the bytes after it
};

ParsedFile parse(const fs::path& path, const std::string& last_header_line) {
  std::ifstream in(path, std::ios::binary);
  EXPECT_TRUE(in.good());
  ParsedFile f;
  std::string line;
  while (std::getline(in, line)) {
    f.header.push_back(line);
    if (line == last_header_line) break;
  }
  std::ostringstream rest;
  rest << in.rdbuf();
  f.data = rest.str();
  return f;
}

bool hasLine(const ParsedFile& f, const std::string& line) {
  return std::find(f.header.begin(), f.header.end(), line) != f.header.end();
}

// Records are x y z (float), frame (uint32), line (uint16), intensity (uint8), width (float),
// packed little-endian.
void expectRecords(const std::string& data, const PointCloud& c) {
  constexpr std::size_t kRecord = 23;
  ASSERT_EQ(data.size(), c.size() * kRecord);
  for (std::size_t i = 0; i < c.size(); ++i) {
    const char* r = data.data() + i * kRecord;
    float xyz[3], width;
    std::uint32_t frame;
    std::uint16_t line;
    std::uint8_t intensity;
    std::memcpy(xyz, r, 12);
    std::memcpy(&frame, r + 12, 4);
    std::memcpy(&line, r + 16, 2);
    std::memcpy(&intensity, r + 18, 1);
    std::memcpy(&width, r + 19, 4);
    for (int k = 0; k < 3; ++k) {
      ASSERT_EQ(xyz[k], static_cast<float>(c.points_base_mm[i][k]));
    }
    ASSERT_EQ(frame, c.frame[i]);
    ASSERT_EQ(line, c.line[i]);
    ASSERT_EQ(intensity, c.intensity[i]);
    ASSERT_EQ(width, c.width_px[i]);
  }
}

TEST(PointCloudIo, FormatFromExtension) {
  EXPECT_EQ(cloudFormatFromPath("a/b/cloud.pcd"), CloudFormat::kPcd);
  EXPECT_EQ(cloudFormatFromPath("cloud.PLY"), CloudFormat::kPly);
  EXPECT_FALSE(cloudFormatFromPath("cloud.xyz").has_value());
  EXPECT_FALSE(cloudFormatFromPath("cloud").has_value());
}

TEST(PointCloudIo, PcdRoundTrip) {
  const fs::path dir = test::freshTempDir("pcd");
  const PointCloud c = randomCloud(1234);
  writePointCloud(dir / "c.pcd", c, CloudFormat::kPcd);
  const ParsedFile f = parse(dir / "c.pcd", "DATA binary");
  EXPECT_TRUE(hasLine(f, "VERSION 0.7"));
  EXPECT_TRUE(hasLine(f, "FIELDS x y z frame line intensity width"));
  EXPECT_TRUE(hasLine(f, "SIZE 4 4 4 4 2 1 4"));
  EXPECT_TRUE(hasLine(f, "TYPE F F F U U U F"));
  EXPECT_TRUE(hasLine(f, "COUNT 1 1 1 1 1 1 1"));
  EXPECT_TRUE(hasLine(f, "WIDTH 1234"));
  EXPECT_TRUE(hasLine(f, "HEIGHT 1"));
  EXPECT_TRUE(hasLine(f, "POINTS 1234"));
  ASSERT_EQ(f.header.back(), "DATA binary");
  expectRecords(f.data, c);
  EXPECT_EQ(std::distance(fs::directory_iterator(dir), fs::directory_iterator()), 1);  // no temp
  fs::remove_all(dir);
}

TEST(PointCloudIo, PlyRoundTrip) {
  const fs::path dir = test::freshTempDir("ply");
  const PointCloud c = randomCloud(777);
  writePointCloud(dir / "c.ply", c, CloudFormat::kPly);
  const ParsedFile f = parse(dir / "c.ply", "end_header");
  ASSERT_GE(f.header.size(), 3u);
  EXPECT_EQ(f.header[0], "ply");
  EXPECT_EQ(f.header[1], "format binary_little_endian 1.0");
  EXPECT_TRUE(hasLine(f, "element vertex 777"));
  const std::vector<std::string> props = {"property float x",   "property float y",
                                          "property float z",   "property uint frame",
                                          "property ushort line", "property uchar intensity",
                                          "property float width"};
  std::vector<std::string> seen;
  for (const auto& l : f.header) {
    if (l.rfind("property", 0) == 0) seen.push_back(l);
  }
  EXPECT_EQ(seen, props);  // in record order
  expectRecords(f.data, c);
  fs::remove_all(dir);
}

TEST(PointCloudIo, EmptyCloudIsAValidFile) {
  const fs::path dir = test::freshTempDir("empty_cloud");
  writePointCloud(dir / "e.pcd", PointCloud{}, CloudFormat::kPcd);
  const ParsedFile f = parse(dir / "e.pcd", "DATA binary");
  EXPECT_TRUE(hasLine(f, "POINTS 0"));
  EXPECT_TRUE(f.data.empty());
  fs::remove_all(dir);
}

TEST(PointCloudIo, UnwritablePathIsAnInputErrorAndLeavesNothing) {
  const fs::path dir = test::freshTempDir("unwritable");
  const fs::path target = dir / "missing_dir" / "c.ply";
  EXPECT_THROW(writePointCloud(target, randomCloud(3), CloudFormat::kPly), InputError);
  EXPECT_FALSE(fs::exists(dir / "missing_dir"));
  fs::remove_all(dir);
}

TEST(PointCloudIo, OverwritesAnExistingFile) {
  const fs::path dir = test::freshTempDir("overwrite");
  writePointCloud(dir / "c.pcd", randomCloud(50), CloudFormat::kPcd);
  const PointCloud c = randomCloud(20);
  writePointCloud(dir / "c.pcd", c, CloudFormat::kPcd);
  expectRecords(parse(dir / "c.pcd", "DATA binary").data, c);
  fs::remove_all(dir);
}

}  // namespace
}  // namespace lscan::pipeline
