#pragma once
/// Turning the CAD model into the reference point cloud ICP registers against (paper IV-D: "the
/// referenced CAD model ... was cropped and sampled into referenced point cloud").

#include <Eigen/Core>
#include <cstdint>

#include "registration/mesh.hpp"
#include "registration/oriented_cloud.hpp"

namespace lscan::registration {

struct SurfaceSamplingOptions {
  int point_count = 50000;
  uint64_t seed = 1;  ///< Same seed and mesh -> same cloud on every platform.
  /// Reject samples on interior faces (a CAD export that is a union of overlapping solids has
  /// faces inside the part that no sensor can see, but that ICP can lock onto): a sample is
  /// interior if a point interior_offset_mm outside it along its normal has winding number > 0.5.
  /// Skipped (all samples kept) when faces x point_count exceeds max_interior_work, or when more
  /// than half the samples would be rejected (an open or inside-out mesh).
  bool drop_interior = true;
  double interior_offset_mm = 0.01;
  double max_interior_work = 1e8;
};

/// Area-weighted uniform random samples of the mesh's outer surface (object frame, mm) with the
/// outward face normals; point_count of them (see drop_interior). Degenerate faces get no samples.
/// Precondition: surfaceArea(mesh) > 0.
OrientedCloud sampleSurface(const TriangleMesh& mesh, const SurfaceSamplingOptions& options = {});

/// The points a sensor looking along `view_direction` (unit or not, same frame as the cloud; the
/// direction from the sensor towards the object) can face: normal . (-view_direction) > min_cos.
/// A facing test only: self-occlusion is not modelled.
OrientedCloud cropToVisibleSide(const OrientedCloud& cloud, const Eigen::Vector3d& view_direction,
                                double min_cos = 0.0);

}  // namespace lscan::registration
