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
};

/// Area-weighted uniform random samples of the mesh surface (object frame, mm) with the outward
/// face normals. Degenerate faces get no samples. Precondition: surfaceArea(mesh) > 0.
OrientedCloud sampleSurface(const TriangleMesh& mesh, const SurfaceSamplingOptions& options = {});

/// The points a sensor looking along `view_direction` (unit or not, same frame as the cloud; the
/// direction from the sensor towards the object) can face: normal . (-view_direction) > min_cos.
/// A facing test only: self-occlusion is not modelled.
OrientedCloud cropToVisibleSide(const OrientedCloud& cloud, const Eigen::Vector3d& view_direction,
                                double min_cos = 0.0);

}  // namespace lscan::registration
