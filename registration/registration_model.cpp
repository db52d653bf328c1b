#include "registration/registration_model.hpp"

#include <pcl/kdtree/kdtree_flann.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <stdexcept>
#include <string>

namespace lscan::registration {

namespace {

/// Seeds for every cell within `band` of the points: the cells holding points keep the point
/// nearest to their centre, then a breadth-first propagation over 26-neighbours lets each new cell
/// adopt the best candidate offered by the previous layer (Chebyshev layers cover the band).
template <typename Grid>
Grid buildSeedGridImpl(const std::vector<Eigen::Vector3d>& points, const Eigen::Vector3d& lo,
                       const Eigen::Vector3d& hi, double voxel, double band,
                       std::size_t max_cells) {
  Grid grid;
  for (;;) {
    grid.origin_mm = lo - Eigen::Vector3d::Constant(band + voxel);
    const Eigen::Vector3d extent = (hi - lo) + Eigen::Vector3d::Constant(2.0 * (band + voxel));
    for (int a = 0; a < 3; ++a) grid.dims[a] = static_cast<int>(std::ceil(extent[a] / voxel));
    const double cells = static_cast<double>(grid.dims[0]) * grid.dims[1] * grid.dims[2];
    if (cells <= static_cast<double>(max_cells)) break;
    voxel *= std::cbrt(cells / static_cast<double>(max_cells)) * 1.01;
  }
  grid.voxel_mm = voxel;
  grid.inv_voxel = 1.0 / voxel;
  const auto nx = static_cast<std::size_t>(grid.dims[0]);
  const auto ny = static_cast<std::size_t>(grid.dims[1]);
  const std::size_t total = nx * ny * static_cast<std::size_t>(grid.dims[2]);
  grid.cells.assign(total, -1);
  std::vector<float> cell_d2(total, 0.0f);
  std::vector<uint16_t> cell_layer(total, 0);
  auto centre = [&](int x, int y, int z) {
    return Eigen::Vector3d(grid.origin_mm + voxel * Eigen::Vector3d(x + 0.5, y + 0.5, z + 0.5));
  };
  auto flat = [&](int x, int y, int z) {
    return static_cast<std::size_t>(x) +
           nx * (static_cast<std::size_t>(y) + ny * static_cast<std::size_t>(z));
  };
  std::vector<Eigen::Vector3i> frontier, next;
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d g = (points[i] - grid.origin_mm) * grid.inv_voxel;
    const Eigen::Vector3i c(static_cast<int>(g.x()), static_cast<int>(g.y()),
                            static_cast<int>(g.z()));
    const std::size_t f = flat(c.x(), c.y(), c.z());
    const auto d2 = static_cast<float>((points[i] - centre(c.x(), c.y(), c.z())).squaredNorm());
    if (grid.cells[f] < 0) {
      grid.cells[f] = static_cast<int32_t>(i);
      cell_d2[f] = d2;
      cell_layer[f] = 1;
      frontier.push_back(c);
    } else if (d2 < cell_d2[f]) {
      grid.cells[f] = static_cast<int32_t>(i);
      cell_d2[f] = d2;
    }
  }
  const int layers = static_cast<int>(std::ceil(band * grid.inv_voxel)) + 1;
  for (int layer = 2; layer <= layers + 1 && !frontier.empty(); ++layer) {
    next.clear();
    for (const Eigen::Vector3i& c : frontier) {
      const int32_t candidate = grid.cells[flat(c.x(), c.y(), c.z())];
      const Eigen::Vector3d& q = points[static_cast<std::size_t>(candidate)];
      for (int dz = -1; dz <= 1; ++dz)
        for (int dy = -1; dy <= 1; ++dy)
          for (int dx = -1; dx <= 1; ++dx) {
            const int x = c.x() + dx, y = c.y() + dy, z = c.z() + dz;
            if (x < 0 || y < 0 || z < 0 || x >= grid.dims[0] || y >= grid.dims[1] ||
                z >= grid.dims[2])
              continue;
            const std::size_t f = flat(x, y, z);
            if (grid.cells[f] >= 0 && cell_layer[f] != layer) continue;
            const auto d2 = static_cast<float>((q - centre(x, y, z)).squaredNorm());
            if (grid.cells[f] < 0) {
              grid.cells[f] = candidate;
              cell_d2[f] = d2;
              cell_layer[f] = static_cast<uint16_t>(layer);
              next.emplace_back(x, y, z);
            } else if (d2 < cell_d2[f]) {
              grid.cells[f] = candidate;
              cell_d2[f] = d2;
            }
          }
    }
    std::swap(frontier, next);
  }
  return grid;
}

/// Spreads the low 21 bits of v to every third bit (for a Morton / Z-order key).
uint64_t spreadBits(uint64_t v) {
  v &= 0x1fffff;
  v = (v | v << 32) & 0x1f00000000ffffULL;
  v = (v | v << 16) & 0x1f0000ff0000ffULL;
  v = (v | v << 8) & 0x100f00f00f00f00fULL;
  v = (v | v << 4) & 0x10c30c30c30c30c3ULL;
  v = (v | v << 2) & 0x1249249249249249ULL;
  return v;
}

/// Reorders the cloud along a Z-order curve so that neighbours sit close in memory.
void sortSpatially(OrientedCloud& cloud, const Eigen::Vector3d& lo, double cell_mm) {
  const std::size_t n = cloud.size();
  std::vector<std::pair<uint64_t, std::size_t>> keys(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d g = (cloud.points_mm[i] - lo) / cell_mm;
    keys[i] = {spreadBits(static_cast<uint64_t>(g.x())) |
                   spreadBits(static_cast<uint64_t>(g.y())) << 1 |
                   spreadBits(static_cast<uint64_t>(g.z())) << 2,
               i};
  }
  std::sort(keys.begin(), keys.end());
  OrientedCloud sorted;
  sorted.points_mm.reserve(n);
  sorted.normals.reserve(n);
  for (const auto& key : keys) {
    sorted.points_mm.push_back(cloud.points_mm[key.second]);
    sorted.normals.push_back(cloud.normals[key.second]);
  }
  cloud = std::move(sorted);
}

}  // namespace

RegistrationModel::RegistrationModel(OrientedCloud model_mm,
                                     const RegistrationModelOptions& options)
    : cloud_(std::move(model_mm)), k_(options.neighbours), band_mm_(options.band_mm) {
  const std::size_t n = cloud_.size();
  if (cloud_.normals.size() != n)
    throw std::invalid_argument("RegistrationModel: points and normals differ in count");
  if (k_ < 1 || n < static_cast<std::size_t>(k_) + 1)
    throw std::invalid_argument("RegistrationModel: needs more than " + std::to_string(k_) +
                                " points, got " + std::to_string(n));
  if (!(band_mm_ > 0.0)) throw std::invalid_argument("RegistrationModel: band_mm must be > 0");
  for (std::size_t i = 0; i < n; ++i) {
    if (!cloud_.points_mm[i].allFinite() || !cloud_.normals[i].allFinite() ||
        std::abs(cloud_.normals[i].norm() - 1.0) > 1e-6)
      throw std::invalid_argument("RegistrationModel: point " + std::to_string(i) +
                                  " is not finite or its normal is not unit length");
  }

  {
    Eigen::Vector3d box_lo = cloud_.points_mm[0], box_hi = cloud_.points_mm[0];
    for (const Eigen::Vector3d& p : cloud_.points_mm) {
      box_lo = box_lo.cwiseMin(p);
      box_hi = box_hi.cwiseMax(p);
    }
    // Cells of ~1/2^20 of the largest extent keep every Morton coordinate within 21 bits.
    const double cell = std::max((box_hi - box_lo).maxCoeff() / 1.0e6, 1e-9);
    sortSpatially(cloud_, box_lo, std::max(cell, 1e-3));
  }

  // Neighbour graph, once, with a KD-tree.
  auto pcl_cloud = pcl::make_shared<pcl::PointCloud<pcl::PointXYZ>>();
  pcl_cloud->resize(n);
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  Eigen::Vector3d lo = cloud_.points_mm[0], hi = cloud_.points_mm[0];
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d& p = cloud_.points_mm[i];
    (*pcl_cloud)[i] = pcl::PointXYZ(static_cast<float>(p.x()), static_cast<float>(p.y()),
                                    static_cast<float>(p.z()));
    sum += p;
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  centroid_mm_ = sum / static_cast<double>(n);
  bounds_lo_mm_ = lo;
  bounds_hi_mm_ = hi;
  pcl::KdTreeFLANN<pcl::PointXYZ> tree;
  tree.setInputCloud(pcl_cloud);
  neighbours_.assign(n * static_cast<std::size_t>(k_), 0);
  std::vector<double> nearest_mm(n, 0.0);
  tbb::parallel_for(tbb::blocked_range<std::size_t>(0, n, 512), [&](const auto& range) {
    pcl::Indices idx;
    std::vector<float> d2;
    for (std::size_t i = range.begin(); i != range.end(); ++i) {
      tree.nearestKSearch((*pcl_cloud)[i], k_ + 1, idx, d2);
      int written = 0;
      for (std::size_t j = 0; j < idx.size() && written < k_; ++j) {
        if (static_cast<std::size_t>(idx[j]) == i) continue;
        if (written == 0)
          nearest_mm[i] =
              (cloud_.points_mm[static_cast<std::size_t>(idx[j])] - cloud_.points_mm[i]).norm();
        neighbours_[i * static_cast<std::size_t>(k_) + static_cast<std::size_t>(written++)] =
            idx[j];
      }
      // Duplicates of i can crowd i itself out of the result: pad with i (a harmless self-loop).
      for (; written < k_; ++written)
        neighbours_[i * static_cast<std::size_t>(k_) + static_cast<std::size_t>(written)] =
            static_cast<int32_t>(i);
    }
  });
  std::nth_element(nearest_mm.begin(), nearest_mm.begin() + static_cast<std::ptrdiff_t>(n / 2),
                   nearest_mm.end());
  spacing_mm_ = nearest_mm[n / 2];

  // Neighbours across a crease (see planePoint).
  {
    const double cos_crease = std::cos(kCreaseAngleDeg * 3.14159265358979323846 / 180.0);
    crease_begin_.assign(n + 1, 0);
    for (std::size_t i = 0; i < n; ++i) {
      crease_begin_[i] = static_cast<uint32_t>(crease_.size());
      for (int m = 0; m < k_; ++m) {
        const int32_t j = neighbours_[i * static_cast<std::size_t>(k_) + static_cast<std::size_t>(m)];
        if (cloud_.normals[i].dot(cloud_.normals[static_cast<std::size_t>(j)]) < cos_crease)
          crease_.push_back(j);
      }
    }
    crease_begin_[n] = static_cast<uint32_t>(crease_.size());
  }

  const double fine_voxel =
      options.voxel_mm > 0.0 ? options.voxel_mm : std::max(0.3, 1.5 * spacing_mm_);
  const double fine_band = std::min(options.fine_band_mm, band_mm_);
  fine_ = buildSeedGridImpl<SeedGrid>(cloud_.points_mm, lo, hi, fine_voxel, fine_band,
                                      options.max_cells);
  coarse_ = buildSeedGridImpl<SeedGrid>(cloud_.points_mm, lo, hi,
                                        std::max(4.0 * fine_.voxel_mm, band_mm_ / 8.0), band_mm_,
                                        options.max_cells);
}

const int32_t* RegistrationModel::SeedGrid::cellOf(const Eigen::Vector3d& query_mm) const {
  const Eigen::Vector3d g = (query_mm - origin_mm) * inv_voxel;
  // Compared before the cast (a far or NaN query must not overflow the int conversion).
  if (!(g.x() >= 0.0 && g.y() >= 0.0 && g.z() >= 0.0)) return nullptr;  // also rejects NaN
  if (!(g.x() < dims[0] && g.y() < dims[1] && g.z() < dims[2])) return nullptr;
  const int x = static_cast<int>(g.x()), y = static_cast<int>(g.y()), z = static_cast<int>(g.z());
  return cells.data() + static_cast<std::size_t>(x) +
         static_cast<std::size_t>(dims[0]) *
             (static_cast<std::size_t>(y) +
              static_cast<std::size_t>(dims[1]) * static_cast<std::size_t>(z));
}

int RegistrationModel::SeedGrid::lookup(const Eigen::Vector3d& query_mm) const {
  const int32_t* cell = cellOf(query_mm);
  return cell ? *cell : -1;
}

void RegistrationModel::prefetchSeed(const Eigen::Vector3d& query_mm) const {
  if (const int32_t* cell = fine_.cellOf(query_mm)) __builtin_prefetch(cell);
}

int RegistrationModel::approximateClosestPoint(const Eigen::Vector3d& query_mm) const {
  const int seed = fine_.lookup(query_mm);
  return seed >= 0 ? seed : coarse_.lookup(query_mm);
}

int RegistrationModel::closestPoint(const Eigen::Vector3d& query_mm) const {
  return closestPointFrom(query_mm, -1);
}

int RegistrationModel::closestPointFrom(const Eigen::Vector3d& query_mm, int start) const {
  return closestPointWithMargin(query_mm, start).index;
}

NearestPoint RegistrationModel::closestPointWithMargin(const Eigen::Vector3d& query_mm,
                                                       int start) const {
  int best = start >= 0 ? start : approximateClosestPoint(query_mm);
  if (best < 0) return {};
  const Eigen::Vector3d* points = cloud_.points_mm.data();
  double best_d2 = (points[best] - query_mm).squaredNorm();
  for (;;) {
    // Move to the nearest graph neighbour while it is closer (ties: the first listed).
    const int32_t* nb =
        neighbours_.data() + static_cast<std::size_t>(best) * static_cast<std::size_t>(k_);
    double nearest_d2 = std::numeric_limits<double>::infinity();
    int nearest = best;
    for (int j = 0; j < k_; ++j) {
      const double d2 = (points[nb[j]] - query_mm).squaredNorm();
      if (d2 < nearest_d2) {
        nearest_d2 = d2;
        nearest = nb[j];
      }
    }
    if (!(nearest_d2 < best_d2)) {
      // A self-loop (nearest == best) gives margin 0: no guarantee, the next query descends.
      return {best, 0.5 * (std::sqrt(nearest_d2) - std::sqrt(best_d2))};
    }
    best = nearest;
    best_d2 = nearest_d2;
  }
}

int RegistrationModel::planePoint(const Eigen::Vector3d& query_mm, int nearest) const {
  if (nearest < 0) return nearest;
  const auto i = static_cast<std::size_t>(nearest);
  const uint32_t begin = crease_begin_[i], end = crease_begin_[i + 1];
  if (begin == end) return nearest;
  int best = nearest;
  double best_r = std::abs(cloud_.normals[i].dot(query_mm - cloud_.points_mm[i]));
  for (uint32_t m = begin; m < end; ++m) {
    const auto j = static_cast<std::size_t>(crease_[m]);
    const double r = std::abs(cloud_.normals[j].dot(query_mm - cloud_.points_mm[j]));
    if (r < best_r) {
      best_r = r;
      best = crease_[m];
    }
  }
  return best;
}

std::size_t RegistrationModel::creasePointCount() const {
  std::size_t count = 0;
  for (std::size_t i = 0; i + 1 < crease_begin_.size(); ++i)
    count += crease_begin_[i + 1] > crease_begin_[i];
  return count;
}

}  // namespace lscan::registration
