#pragma once
/// Points with unit normals, in one frame (named by the variable holding the cloud), in mm.

#include <Eigen/Core>
#include <vector>

namespace lscan::registration {

/// points_mm[i] has the unit normal normals[i]; both vectors have the same size.
struct OrientedCloud {
  std::vector<Eigen::Vector3d> points_mm;
  std::vector<Eigen::Vector3d> normals;
  size_t size() const { return points_mm.size(); }
};

}  // namespace lscan::registration
