#pragma once
/// The target's reference cloud prepared once for fast closest-point queries, reusable across
/// scans (and threads: all queries are const).
///
/// Query = one array lookup plus a short walk. Two voxel grids store in each cell the model point
/// nearest to the cell centre (a multi-source breadth-first distance transform): a fine one within
/// fine_band_mm of the surface and a coarse one out to band_mm. From that seed a greedy descent
/// over the k-nearest-neighbour graph of the model moves to a neighbour closer to the query until
/// none is. Within ~1 mm of the surface this ends at the exact nearest point in practice (tests
/// compare it against brute force); far from it the answer can be a local minimum a few mm off.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "registration/oriented_cloud.hpp"

namespace lscan::registration {

struct RegistrationModelOptions {
  /// The grid answers queries up to this distance from the model (mm); must be at least the
  /// largest correspondence distance ICP is asked to use.
  double band_mm = 20.0;
  /// Width of the fine grid around the surface (mm): where ICP's last iterations query.
  double fine_band_mm = 3.0;
  /// Fine grid cell size (mm); 0 = automatic: 1.5 x the median point spacing, at least 0.3 mm.
  /// The coarse grid uses max(4 x voxel, band_mm / 8).
  double voxel_mm = 0.0;
  /// k of the nearest-neighbour graph the descent walks on.
  int neighbours = 16;
  /// Memory cap per grid: a voxel is enlarged until its dense grid has at most this many cells
  /// (4 B each; 10 B while building).
  std::size_t max_cells = std::size_t{1} << 24;
};

/// A closest-point answer that knows how long it stays valid: a query moved by less than
/// margin_mm from the one answered still gets `index` from a descent started at `index`.
struct NearestPoint {
  int index = -1;  ///< into points_mm(), -1 outside the band
  double margin_mm = 0.0;
};

class RegistrationModel {
 public:
  /// Builds the grid and the neighbour graph (a KD-tree is used once, here).
  /// Throws std::invalid_argument if the cloud has fewer than neighbours + 1 points, non-finite
  /// values, or normals that are not unit length.
  explicit RegistrationModel(OrientedCloud model_mm, const RegistrationModelOptions& options = {});

  /// Index into points_mm() of the model point nearest to `query_mm` (model frame), or -1 if the
  /// query lies outside the band (farther than about band_mm() from every model point).
  int closestPoint(const Eigen::Vector3d& query_mm) const;

  /// The same search started from model point `start` instead of the grid seed: for a query that
  /// moved little since `start` was its answer (ICP's last iterations). -1 start = closestPoint.
  int closestPointFrom(const Eigen::Vector3d& query_mm, int start) const;

  /// closestPointFrom with its margin: half the gap between the answer's distance and that of
  /// its nearest graph neighbour (triangle inequality: no neighbour can overtake it sooner).
  NearestPoint closestPointWithMargin(const Eigen::Vector3d& query_mm, int start) const;

  /// The grid seed alone, without the descent: the model point nearest to the centre of the
  /// query's cell (within ~1.7 voxels of the true nearest). -1 outside the band.
  int approximateClosestPoint(const Eigen::Vector3d& query_mm) const;

  /// The model point whose tangent plane a point-to-plane residual of `query_mm` should use, given
  /// `nearest` (an answer of the queries above): of `nearest` and its graph neighbours across a
  /// crease (normal more than kCreaseAngleDeg from nearest's), the one whose tangent plane lies
  /// nearest to the query. Away from creases this is `nearest` itself (one lookup). Near an edge
  /// the nearest sample can lie on the other face: its plane puts a residual of up to the sample
  /// spacing on a point lying on this face, of one sign all along the edge (a bias of the pose,
  /// not noise); the plane of the point's own face has none. -1 stays -1.
  int planePoint(const Eigen::Vector3d& query_mm, int nearest) const;
  /// Neighbours whose normals differ by more than this lie across a crease (an edge of the part),
  /// not on one curved face: at the graph's neighbour distance (~2 spacings) a face bends this
  /// much only where its radius of curvature is below ~4 spacings.
  static constexpr double kCreaseAngleDeg = 30.0;
  /// Model points with at least one neighbour across a crease (for tests and statistics).
  std::size_t creasePointCount() const;

  /// Starts loading the memory approximateClosestPoint(query_mm) will read (results unchanged).
  void prefetchSeed(const Eigen::Vector3d& query_mm) const;

  /// The model cloud, reordered along a Z-order curve (cache locality): not the input order.
  const std::vector<Eigen::Vector3d>& points_mm() const { return cloud_.points_mm; }
  const std::vector<Eigen::Vector3d>& normals() const { return cloud_.normals; }
  std::size_t size() const { return cloud_.size(); }
  /// Median distance from a model point to its nearest neighbour (mm).
  double spacing_mm() const { return spacing_mm_; }
  /// Fine grid cell size (mm).
  double voxel_mm() const { return fine_.voxel_mm; }
  double band_mm() const { return band_mm_; }
  /// Mean of the model points (mm).
  const Eigen::Vector3d& centroid_mm() const { return centroid_mm_; }
  /// Corners of the model points' axis-aligned bounding box (model frame, mm).
  const Eigen::Vector3d& bounds_lo_mm() const { return bounds_lo_mm_; }
  const Eigen::Vector3d& bounds_hi_mm() const { return bounds_hi_mm_; }

 private:
  OrientedCloud cloud_;
  std::vector<int32_t> neighbours_;  ///< size() x k, row-major
  /// Graph neighbours across a crease, per point: crease_[crease_begin_[i] .. crease_begin_[i+1]).
  std::vector<uint32_t> crease_begin_;
  std::vector<int32_t> crease_;
  int k_ = 0;
  /// Dense grid of seeds: cells[x + nx (y + ny z)] = model point index, -1 outside its band.
  struct SeedGrid {
    std::vector<int32_t> cells;
    Eigen::Vector3d origin_mm = Eigen::Vector3d::Zero();  ///< corner of cell (0, 0, 0)
    Eigen::Vector3i dims = Eigen::Vector3i::Zero();
    double voxel_mm = 0.0;
    double inv_voxel = 0.0;
    /// The cell holding query_mm; nullptr outside the grid (or for NaN).
    const int32_t* cellOf(const Eigen::Vector3d& query_mm) const;
    int lookup(const Eigen::Vector3d& query_mm) const;  ///< *cellOf, -1 outside
  };
  SeedGrid fine_;
  SeedGrid coarse_;
  double band_mm_ = 0.0;
  double spacing_mm_ = 0.0;
  Eigen::Vector3d centroid_mm_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d bounds_lo_mm_ = Eigen::Vector3d::Zero();
  Eigen::Vector3d bounds_hi_mm_ = Eigen::Vector3d::Zero();
};

}  // namespace lscan::registration
