// Cloud-level filters: PCL's outlier removals on a float copy of the points (the kept indices pick
// the surviving records), then voxel binning by sorting the points' integer cube keys.
//
// The outlier removals are pcl::StatisticalOutlierRemoval's and pcl::RadiusOutlierRemoval's
// applyFilterIndices (PCL 1.13, filters/impl/*_outlier_removal.hpp) on the kd-tree PCL's
// KdTreeFLANN builds (FLANN's KDTreeSingleIndex, 15 points per leaf, exact search), with the
// queries searched in chunks on several threads and the statistics summed serially in index
// order: the kept points are PCL's, bit for bit (tests/pipeline_accuracy/cloud_filter_test.cpp
// runs PCL's classes beside them). PCL queries one point at a time, each through an OpenMP region
// of FLANN's, serially: on a 2.6 M-point scan its statistical filter took 15.8 s of a 16 s
// `lscan scan`.
#include "pipeline/cloud_filter.hpp"

#include <flann/algorithms/dist.h>
#include <flann/algorithms/kdtree_single_index.h>
#include <flann/util/matrix.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>
#include <tbb/info.h>
#include <tbb/task_arena.h>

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

/// Indices of the points PCL's outlier filter would keep (increasing), finite points only.
std::vector<int> outlierInliers(const PointCloud& cloud, const CloudFilterOptions& o) {
  // The float copy pcl::KdTreeFLANN makes of a PointXYZ cloud (x, y, z per point).
  std::vector<float> xyz;
  std::vector<int> finite;  // copy index -> cloud index
  xyz.reserve(3 * cloud.size());
  finite.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3d& p = cloud.points_base_mm[i];
    if (!p.allFinite()) continue;
    for (int a = 0; a < 3; ++a) xyz.push_back(static_cast<float>(p[a]));
    finite.push_back(static_cast<int>(i));
  }
  if (o.outlier == OutlierFilter::kNone || finite.empty()) return finite;
  const std::size_t n = finite.size();
  // pcl::KdTreeFLANN's index and query parameters: at most 15 points per leaf, exact search.
  using Index = flann::KDTreeSingleIndex<flann::L2_Simple<float>>;
  Index index(flann::Matrix<float>(xyz.data(), n, 3), flann::KDTreeSingleIndexParams(15));
  index.buildIndex();
  const flann::SearchParams params(-1, 0.0f);
  // PCL asks for k + 1 neighbours (the point itself first) for the statistical filter and
  // min_neighbours + 1 for the radius filter; it clamps k to the cloud's size.
  const std::size_t asked = o.outlier == OutlierFilter::kStatistical
                                ? static_cast<std::size_t>(o.statistical_neighbours) + 1
                                : static_cast<std::size_t>(o.radius_min_neighbours) + 1;
  const std::size_t k = std::min(asked, n);
  // Per point: the squared distances of its k nearest points, in chunks of queries searched in
  // parallel (each result depends on its own query only); `per_point(i, d2)` gets them.
  const auto forEachPoint = [&](const auto& per_point) {
    constexpr std::size_t kChunk = 4096;
    const auto body = [&](const tbb::blocked_range<std::size_t>& range) {
      std::vector<std::size_t> nn_index(kChunk * k);
      std::vector<float> nn_d2(kChunk * k);
      for (std::size_t c = range.begin(); c != range.end(); ++c) {
        const std::size_t first = c * kChunk, count = std::min(kChunk, n - first);
        flann::Matrix<std::size_t> indices(nn_index.data(), count, k);
        flann::Matrix<float> d2(nn_d2.data(), count, k);
        index.knnSearch(flann::Matrix<float>(xyz.data() + 3 * first, count, 3), indices, d2, k,
                        params);
        for (std::size_t j = 0; j < count; ++j) per_point(first + j, nn_d2.data() + j * k);
      }
    };
    const tbb::blocked_range<std::size_t> chunks(0, (n + kChunk - 1) / kChunk, 1);
    if (o.threads > 0) {
      // At most the machine's threads (TBB warns on stderr when an arena asks for more).
      tbb::task_arena arena(std::min(o.threads, tbb::info::default_concurrency()));
      arena.execute([&] { tbb::parallel_for(chunks, body); });
    } else {
      tbb::parallel_for(chunks, body);
    }
  };
  std::vector<char> keep(n, 0);
  if (o.outlier == OutlierFilter::kStatistical) {
    // StatisticalOutlierRemoval::applyFilterIndices: each point's mean distance to its k nearest
    // neighbours, stored in float; then the mean and standard deviation of those, in index order.
    // (PCL reads k + 1 results even when the cloud has fewer points; here only those found.)
    const int mean_k = o.statistical_neighbours;
    std::vector<float> distances(n, 0.0f);
    forEachPoint([&](std::size_t i, const float* d2) {
      double dist_sum = 0.0;
      // PCL's unqualified sqrt of a float is the C library's double sqrt (checked: in namespace pcl
      // with PCL's headers, decltype(sqrt(float)) is double), so the root is taken in double.
      for (std::size_t j = 1; j < k; ++j) dist_sum += std::sqrt(static_cast<double>(d2[j]));
      distances[i] = static_cast<float>(dist_sum / mean_k);
    });
    double sum = 0, sq_sum = 0;
    for (const float distance : distances) {
      sum += distance;
      sq_sum += distance * distance;  // a float product, as PCL's
    }
    const auto valid = static_cast<double>(n);
    const double mean = sum / valid;
    const double variance = (sq_sum - sum * sum / valid) / (valid - 1);
    const double threshold = mean + o.statistical_std_ratio * std::sqrt(variance);
    for (std::size_t i = 0; i < n; ++i) keep[i] = !(distances[i] > threshold);
  } else {
    // RadiusOutlierRemoval::applyFilterIndices for a dense cloud: kept when all min_neighbours + 1
    // nearest points (the point itself included) were found and the farthest is within the radius.
    const double max_d2 = o.radius_mm * o.radius_mm;
    forEachPoint([&](std::size_t i, const float* d2) {
      keep[i] = k == asked && !(max_d2 < d2[k - 1]);
    });
  }
  std::vector<int> out;
  out.reserve(n);
  for (std::size_t i = 0; i < n; ++i) {
    if (keep[i]) out.push_back(finite[i]);
  }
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
