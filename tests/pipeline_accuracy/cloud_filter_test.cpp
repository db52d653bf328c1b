// Cloud-level filters on a cloud with known outliers: a noisy scanned plane (profiles of points
// like the pipeline's) plus points scattered off it. Each filter removes the outliers, keeps the
// surface, and the surviving records keep their own frame, line and quality. The outlier
// removals keep exactly the points PCL's own filter classes keep.
#include "pipeline/cloud_filter.hpp"

#include <gtest/gtest.h>
#include <pcl/filters/radius_outlier_removal.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <cmath>
#include <iostream>
#include <random>
#include <set>
#include <tuple>

namespace lscan::pipeline {
namespace {

struct Known {
  PointCloud cloud;
  std::vector<bool> outlier;  ///< per point, in cloud order
};

/// 200 profiles of 300 points, 0.2 mm apart, on z = 0.1 x (noise 0.01 mm), and `outliers` points
/// 3-15 mm off the plane, mixed in at random positions of the frame order.
Known knownCloud(int outliers) {
  Known k;
  std::mt19937 rng(3);
  std::normal_distribution<double> noise(0.0, 0.01);
  std::uniform_real_distribution<double> off(3.0, 15.0), xy(0.0, 60.0), coin(0.0, 1.0);
  const long total = 200 * 300 + outliers;
  std::set<long> where;
  while (static_cast<int>(where.size()) < outliers) {
    where.insert(static_cast<long>(coin(rng) * static_cast<double>(total)));
  }
  int frame = 0, line = 0;
  for (long n = 0; n < total; ++n) {
    Eigen::Vector3d p;
    const bool bad = where.count(n) > 0;
    if (bad) {
      const double x = xy(rng), y = xy(rng);
      p = Eigen::Vector3d(x, y, 0.1 * x + (coin(rng) < 0.5 ? -1 : 1) * off(rng));
    } else {
      const double x = 0.2 * line, y = 0.2 * frame;
      p = Eigen::Vector3d(x, y, 0.1 * x + noise(rng));
      if (++line == 300) {
        line = 0;
        ++frame;
      }
    }
    k.cloud.points_base_mm.push_back(p);
    k.cloud.frame.push_back(static_cast<std::uint32_t>(n));  // unique: identifies the record
    k.cloud.line.push_back(static_cast<std::uint16_t>(n % 1280));
    k.cloud.intensity.push_back(static_cast<std::uint8_t>(n % 251));
    k.cloud.width_px.push_back(static_cast<float>(n % 17) * 0.25f);
    k.outlier.push_back(bad);
  }
  return k;
}

/// Every kept record is an unmodified input record, in input order.
void expectRecordsIntact(const Known& in, const PointCloud& out) {
  std::uint32_t previous = 0;
  for (std::size_t j = 0; j < out.size(); ++j) {
    const std::uint32_t n = out.frame[j];
    ASSERT_LT(n, in.cloud.size());
    if (j > 0) {
      EXPECT_GT(n, previous);
    }
    previous = n;
    EXPECT_EQ(out.points_base_mm[j], in.cloud.points_base_mm[n]);
    EXPECT_EQ(out.line[j], in.cloud.line[n]);
    EXPECT_EQ(out.intensity[j], in.cloud.intensity[n]);
    EXPECT_EQ(out.width_px[j], in.cloud.width_px[n]);
  }
}

void expectOutliersGone(const Known& k, OutlierFilter method) {
  CloudFilterOptions options;
  options.outlier = method;
  PointCloud cloud = k.cloud;
  const CloudFilterStats stats = filterCloud(cloud, options);
  long outliers_left = 0, inliers_kept = 0, inliers = 0;
  for (std::size_t j = 0; j < cloud.size(); ++j) {
    outliers_left += k.outlier[cloud.frame[j]];
    inliers_kept += !k.outlier[cloud.frame[j]];
  }
  for (bool b : k.outlier) inliers += !b;
  std::cout << "[ measured ] " << (method == OutlierFilter::kStatistical ? "statistical" : "radius")
            << " outlier removal: " << stats.input << " points, " << stats.outliers
            << " removed, outliers left " << outliers_left << ", inliers kept " << inliers_kept
            << " / " << inliers << ", " << stats.outlier_ns * 1e-6 << " ms\n";
  EXPECT_EQ(outliers_left, 0);
  EXPECT_GE(inliers_kept, inliers * 995 / 1000);
  EXPECT_EQ(stats.input, static_cast<long>(k.cloud.size()));
  EXPECT_EQ(stats.output, static_cast<long>(cloud.size()));
  EXPECT_EQ(stats.input - stats.outliers, stats.output);
  EXPECT_EQ(stats.merged, 0);
  expectRecordsIntact(k, cloud);
}

TEST(CloudFilter, StatisticalRemovalRemovesKnownOutliers) {
  expectOutliersGone(knownCloud(300), OutlierFilter::kStatistical);
}

TEST(CloudFilter, RadiusRemovalRemovesKnownOutliers) {
  expectOutliersGone(knownCloud(300), OutlierFilter::kRadius);
}

/// The records PCL's StatisticalOutlierRemoval / RadiusOutlierRemoval keep, run on the same
/// float copy of the points that filterCloud makes (every point here is finite).
std::vector<std::uint32_t> pclKeeps(const PointCloud& in, const CloudFilterOptions& o) {
  auto pcl_cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  for (const Eigen::Vector3d& p : in.points_base_mm) {
    pcl_cloud->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                       static_cast<float>(p.z())));
  }
  pcl::Indices kept;
  if (o.outlier == OutlierFilter::kStatistical) {
    pcl::StatisticalOutlierRemoval<pcl::PointXYZ> sor;
    sor.setInputCloud(pcl_cloud);
    sor.setMeanK(o.statistical_neighbours);
    sor.setStddevMulThresh(o.statistical_std_ratio);
    sor.filter(kept);
  } else {
    pcl::RadiusOutlierRemoval<pcl::PointXYZ> ror;
    ror.setInputCloud(pcl_cloud);
    ror.setRadiusSearch(o.radius_mm);
    ror.setMinNeighborsInRadius(o.radius_min_neighbours);
    ror.filter(kept);
  }
  std::vector<std::uint32_t> frames;
  for (const int i : kept) frames.push_back(in.frame[static_cast<std::size_t>(i)]);
  return frames;
}

TEST(CloudFilter, OutlierRemovalsKeepWhatPclsFiltersKeepOnOneOrTwoThreads) {
  const Known k = knownCloud(300);
  std::vector<CloudFilterOptions> cases;
  for (const double ratio : {3.0, 0.3}) {  // 0.3: a large share of the inliers goes too
    CloudFilterOptions o;
    o.outlier = OutlierFilter::kStatistical;
    o.statistical_std_ratio = ratio;
    o.statistical_neighbours = ratio < 1.0 ? 7 : 20;
    cases.push_back(o);
  }
  CloudFilterOptions radius;  // 0.21 mm: on the 0.2 mm grid's edge, so the verdicts are close
  radius.outlier = OutlierFilter::kRadius;
  radius.radius_mm = 0.21;
  radius.radius_min_neighbours = 4;
  cases.push_back(radius);
  for (const CloudFilterOptions& base : cases) {
    const std::vector<std::uint32_t> expected = pclKeeps(k.cloud, base);
    EXPECT_LT(expected.size(), k.cloud.size());
    for (const int threads : {1, 2}) {
      CloudFilterOptions o = base;
      o.threads = threads;
      PointCloud cloud = k.cloud;
      filterCloud(cloud, o);
      EXPECT_EQ(cloud.frame, expected) << "threads " << threads << ", statistical "
                                       << (o.outlier == OutlierFilter::kStatistical);
      expectRecordsIntact(k, cloud);
    }
  }
}

TEST(CloudFilter, FewerPointsThanNeighboursKeepsAValidSubset) {
  // k = 20 neighbours of 6 points: PCL's own loop would read past its results; ours uses those
  // found.
  Known k = knownCloud(0);
  k.cloud.points_base_mm.resize(6);
  k.cloud.frame.resize(6);
  k.cloud.line.resize(6);
  k.cloud.intensity.resize(6);
  k.cloud.width_px.resize(6);
  PointCloud cloud = k.cloud;
  const CloudFilterStats stats = filterCloud(cloud);
  EXPECT_EQ(stats.input, 6);
  EXPECT_LE(stats.output, 6);
  expectRecordsIntact(k, cloud);
}

TEST(CloudFilter, VoxelKeepsOneMeasuredPointPerOccupiedVoxel) {
  const Known k = knownCloud(0);
  CloudFilterOptions options;
  options.outlier = OutlierFilter::kNone;
  options.voxel_mm = 1.0;
  PointCloud cloud = k.cloud;
  const CloudFilterStats stats = filterCloud(cloud, options);
  // Occupied voxels counted independently.
  std::set<std::tuple<long, long, long>> voxels;
  for (const auto& p : k.cloud.points_base_mm) {
    voxels.insert({std::lround(std::floor(p.x())), std::lround(std::floor(p.y())),
                   std::lround(std::floor(p.z()))});
  }
  EXPECT_EQ(cloud.size(), voxels.size());
  EXPECT_EQ(stats.merged, static_cast<long>(k.cloud.size() - voxels.size()));
  std::set<std::tuple<long, long, long>> seen;
  for (const auto& p : cloud.points_base_mm) {
    EXPECT_TRUE(seen.insert({std::lround(std::floor(p.x())), std::lround(std::floor(p.y())),
                             std::lround(std::floor(p.z()))})
                    .second);  // one point per voxel
  }
  expectRecordsIntact(k, cloud);
  std::cout << "[ measured ] voxel 1 mm: " << stats.input << " -> " << stats.output << " points, "
            << stats.voxel_ns * 1e-6 << " ms\n";
}

TEST(CloudFilter, EmptyNonFiniteAndOff) {
  PointCloud empty;
  const CloudFilterStats s0 = filterCloud(empty);
  EXPECT_EQ(s0.input, 0);
  EXPECT_EQ(s0.output, 0);
  Known k = knownCloud(0);
  k.cloud.points_base_mm[100].x() = NAN;
  CloudFilterOptions off;
  off.outlier = OutlierFilter::kNone;
  PointCloud cloud = k.cloud;
  const CloudFilterStats s1 = filterCloud(cloud, off);
  EXPECT_EQ(s1.outliers, 1);  // the NaN point only
  EXPECT_EQ(cloud.size(), k.cloud.size() - 1);
  for (const auto& p : cloud.points_base_mm) EXPECT_TRUE(p.allFinite());
}

}  // namespace
}  // namespace lscan::pipeline
