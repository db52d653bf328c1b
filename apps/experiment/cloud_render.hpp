#pragma once
/// A picture of a registered scan over the CAD model: orthographic views (top: looking down -z;
/// front: looking along +y) of the model's triangles, flat-shaded by their normal and drawn far to
/// near, with the scan's points splatted on top (coloured by their distance to the model). For
/// reports only; OpenCV stays in the .cpp.

#include <Eigen/Core>
#include <filesystem>
#include <span>
#include <string>

#include "registration/mesh.hpp"

namespace lscan::experiment {

struct CloudRenderOptions {
  int panel_px = 480;         ///< each view is a square panel of this size
  int point_radius_px = 1;    ///< splat radius
  double max_distance_mm = 0.5;  ///< colour scale of the distance to the model (green -> red)
  std::string title;
};

/// Renders `points_object_mm` (the scan in the object frame, i.e. T_model_scan * p_scan) and
/// `distances_mm` (each point's distance to the model; same size) over `mesh` into a PNG at
/// `path` (written atomically). Throws InputError naming `path` when it cannot be written.
void writeRegisteredCloudImage(const std::filesystem::path& path,
                               const registration::TriangleMesh& mesh,
                               std::span<const Eigen::Vector3d> points_object_mm,
                               std::span<const double> distances_mm,
                               const CloudRenderOptions& options = {});

}  // namespace lscan::experiment
