#pragma once
/// Cloud-level filters on the assembled scan (per scan, not per frame), in place and keeping every
/// surviving point's fields (frame, line, intensity, width) with it. In order:
///  1. outlier removal, as PCL's: kStatistical = pcl::StatisticalOutlierRemoval (a point whose
///     mean distance to its k nearest neighbours exceeds the cloud's mean of that by more than
///     std_ratio standard deviations is removed), or kRadius = pcl::RadiusOutlierRemoval (a point
///     with fewer than min_neighbours other points within radius_mm is removed). The same kd-tree
///     and arithmetic as PCL's classes, so the same points are kept, with the neighbour searches
///     on `threads` threads (PCL's loops are serial);
///  2. optional voxel downsampling (voxel_mm > 0): the points are binned into cubes of voxel_mm
///     (as pcl::VoxelGrid does), and each occupied cube keeps the ONE original point nearest to its
///     centroid, so the kept points are measured points with their own fields (a centroid has no
///     frame or line). Deterministic; the output stays in frame order.
/// Both steps are timed. FLANN stays inside the .cpp.

#include <cstdint>

#include "pipeline/point_cloud.hpp"

namespace lscan::pipeline {

enum class OutlierFilter : std::uint8_t { kNone, kStatistical, kRadius };

struct CloudFilterOptions {
  OutlierFilter outlier = OutlierFilter::kStatistical;
  int statistical_neighbours = 20;     ///< k of kStatistical (>= 1)
  double statistical_std_ratio = 3.0;  ///< threshold in standard deviations (> 0)
  double radius_mm = 1.0;              ///< kRadius: search radius (> 0)
  int radius_min_neighbours = 3;       ///< kRadius: fewer neighbours in the radius: removed
  double voxel_mm = 0.0;               ///< voxel downsampling cube size; 0: off
  int threads = 0;  ///< threads of the neighbour searches (0: the calling arena's); not a
                    ///< config key: set from the execution settings
};

struct CloudFilterStats {
  long input = 0;     ///< points before filtering
  long outliers = 0;  ///< removed by step 1
  long merged = 0;    ///< removed by step 2 (points sharing a voxel with the kept one)
  long output = 0;    ///< points after filtering
  std::int64_t outlier_ns = 0;  ///< wall time of step 1
  std::int64_t voxel_ns = 0;    ///< wall time of step 2
};

/// Filters `cloud` in place. Points with non-finite coordinates are removed as outliers.
CloudFilterStats filterCloud(PointCloud& cloud, const CloudFilterOptions& options = {});

}  // namespace lscan::pipeline
