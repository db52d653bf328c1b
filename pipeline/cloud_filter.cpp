// Cloud-level filters: PCL's outlier removals on a float copy of the points (the kept indices pick
// the surviving records), then voxel binning by sorting the points' integer cube keys.
#include "pipeline/cloud_filter.hpp"

#include <pcl/filters/radius_outlier_removal.h>
#include <pcl/filters/statistical_outlier_removal.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>

#include <algorithm>
#include <array>
#include <cassert>
#include <chrono>
#include <cmath>
#include <numeric>
#include <vector>

namespace lscan::pipeline {
namespace {

std::int64_t nowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

/// Keeps the records at `kept` (increasing indices), in that order.
void keepOnly(PointCloud& cloud, const std::vector<int>& kept) {
  for (std::size_t j = 0; j < kept.size(); ++j) {
    const auto i = static_cast<std::size_t>(kept[j]);
    assert(i >= j);
    cloud.points_base_mm[j] = cloud.points_base_mm[i];
    cloud.frame[j] = cloud.frame[i];
    cloud.line[j] = cloud.line[i];
    cloud.intensity[j] = cloud.intensity[i];
    cloud.width_px[j] = cloud.width_px[i];
  }
  cloud.points_base_mm.resize(kept.size());
  cloud.frame.resize(kept.size());
  cloud.line.resize(kept.size());
  cloud.intensity.resize(kept.size());
  cloud.width_px.resize(kept.size());
}

/// Indices of the points PCL's outlier filter keeps (increasing), finite points only.
std::vector<int> outlierInliers(const PointCloud& cloud, const CloudFilterOptions& o) {
  auto pcl_cloud = std::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  std::vector<int> finite;  // pcl index -> cloud index
  finite.reserve(cloud.size());
  pcl_cloud->reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d& p = cloud.points_base_mm[i];
    if (!p.allFinite()) continue;
    pcl_cloud->push_back(pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                       static_cast<float>(p.z())));
    finite.push_back(static_cast<int>(i));
  }
  if (o.outlier == OutlierFilter::kNone || pcl_cloud->empty()) return finite;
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
  std::sort(kept.begin(), kept.end());
  std::vector<int> out(kept.size());
  for (std::size_t j = 0; j < kept.size(); ++j) out[j] = finite[static_cast<std::size_t>(kept[j])];
  return out;
}

/// Per occupied cube the index of the point nearest the cube's centroid (increasing indices).
std::vector<int> voxelRepresentatives(const PointCloud& cloud, double voxel_mm) {
  const std::size_t n = cloud.size();
  std::vector<std::array<std::int64_t, 3>> key(n);
  for (std::size_t i = 0; i < n; ++i) {
    for (int a = 0; a < 3; ++a) {
      key[i][a] = static_cast<std::int64_t>(std::floor(cloud.points_base_mm[i][a] / voxel_mm));
    }
  }
  std::vector<int> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(), [&](int a, int b) {
    return key[static_cast<std::size_t>(a)] != key[static_cast<std::size_t>(b)]
               ? key[static_cast<std::size_t>(a)] < key[static_cast<std::size_t>(b)]
               : a < b;
  });
  std::vector<int> kept;
  for (std::size_t begin = 0; begin < n;) {
    std::size_t end = begin + 1;
    const auto& k = key[static_cast<std::size_t>(order[begin])];
    while (end < n && key[static_cast<std::size_t>(order[end])] == k) ++end;
    Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
    for (std::size_t j = begin; j < end; ++j) {
      centroid += cloud.points_base_mm[static_cast<std::size_t>(order[j])];
    }
    centroid /= static_cast<double>(end - begin);
    int best = order[begin];
    double best_d2 = (cloud.points_base_mm[static_cast<std::size_t>(best)] - centroid).squaredNorm();
    for (std::size_t j = begin + 1; j < end; ++j) {
      const double d2 =
          (cloud.points_base_mm[static_cast<std::size_t>(order[j])] - centroid).squaredNorm();
      if (d2 < best_d2) {  // ties: the earliest point (order is by index within a cube)
        best_d2 = d2;
        best = order[j];
      }
    }
    kept.push_back(best);
    begin = end;
  }
  std::sort(kept.begin(), kept.end());
  return kept;
}

}  // namespace

CloudFilterStats filterCloud(PointCloud& cloud, const CloudFilterOptions& options) {
  assert(options.statistical_neighbours >= 1 && options.statistical_std_ratio > 0.0);
  assert(options.radius_mm > 0.0 && options.radius_min_neighbours >= 0);
  assert(options.voxel_mm >= 0.0);
  CloudFilterStats stats;
  stats.input = static_cast<long>(cloud.size());
  std::int64_t t0 = nowNs();
  const std::vector<int> inliers = outlierInliers(cloud, options);
  stats.outliers = stats.input - static_cast<long>(inliers.size());
  keepOnly(cloud, inliers);
  std::int64_t t1 = nowNs();
  stats.outlier_ns = t1 - t0;
  if (options.voxel_mm > 0.0 && !cloud.empty()) {
    const std::vector<int> kept = voxelRepresentatives(cloud, options.voxel_mm);
    stats.merged = static_cast<long>(cloud.size() - kept.size());
    keepOnly(cloud, kept);
    stats.voxel_ns = nowNs() - t1;
  }
  stats.output = static_cast<long>(cloud.size());
  return stats;
}

}  // namespace lscan::pipeline
