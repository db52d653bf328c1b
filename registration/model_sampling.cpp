#include "registration/model_sampling.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <random>

namespace lscan::registration {

namespace {
/// Uniform double in [0, 1) from 53 random bits: identical on every standard library
/// (std::uniform_real_distribution is not specified bit-exactly).
double uniform01(std::mt19937_64& rng) { return static_cast<double>(rng() >> 11) * 0x1.0p-53; }
}  // namespace

OrientedCloud sampleSurface(const TriangleMesh& mesh, const SurfaceSamplingOptions& options) {
  assert(options.point_count >= 0);
  std::vector<double> cumulative_area(mesh.faces.size());
  double total = 0.0;
  for (size_t f = 0; f < mesh.faces.size(); ++f) {
    total += faceArea(mesh, static_cast<int>(f));
    cumulative_area[f] = total;
  }
  assert(total > 0.0);
  OrientedCloud cloud;
  cloud.points_mm.reserve(static_cast<size_t>(options.point_count));
  cloud.normals.reserve(static_cast<size_t>(options.point_count));
  std::mt19937_64 rng(options.seed);
  const bool test_interior =
      options.drop_interior && static_cast<double>(mesh.faces.size()) *
                                       static_cast<double>(options.point_count) <=
                                   options.max_interior_work;
  long rejected = 0;
  for (int i = 0; i < options.point_count; ++i) {
    // Face with probability proportional to its area (upper_bound skips zero-area faces).
    const double u = uniform01(rng) * total;
    const auto it = std::upper_bound(cumulative_area.begin(), cumulative_area.end(), u);
    const size_t f =
        std::min<size_t>(static_cast<size_t>(it - cumulative_area.begin()), mesh.faces.size() - 1);
    const auto& face = mesh.faces[f];
    const Eigen::Vector3d& a = mesh.vertices_mm[static_cast<size_t>(face[0])];
    const Eigen::Vector3d& b = mesh.vertices_mm[static_cast<size_t>(face[1])];
    const Eigen::Vector3d& c = mesh.vertices_mm[static_cast<size_t>(face[2])];
    // Uniform in the triangle: p = (1 - sqrt(r1)) a + sqrt(r1) (1 - r2) b + sqrt(r1) r2 c
    // (Osada et al., "Shape distributions", 2002, eq. 1).
    const double s = std::sqrt(uniform01(rng));
    const double r2 = uniform01(rng);
    const Eigen::Vector3d p = (1.0 - s) * a + s * (1.0 - r2) * b + s * r2 * c;
    const Eigen::Vector3d n = faceNormal(mesh, static_cast<int>(f));
    if (test_interior && rejected <= options.point_count &&
        windingNumber(mesh, p + options.interior_offset_mm * n) > 0.5) {
      ++rejected;
      --i;  // draw again: point_count samples of the outer surface
      continue;
    }
    cloud.points_mm.push_back(p);
    cloud.normals.push_back(n);
  }
  if (rejected > options.point_count) {
    // More interior than outer surface: not a closed outward-oriented solid; sample everything.
    SurfaceSamplingOptions all = options;
    all.drop_interior = false;
    return sampleSurface(mesh, all);
  }
  return cloud;
}

OrientedCloud cropToVisibleSide(const OrientedCloud& cloud, const Eigen::Vector3d& view_direction,
                                double min_cos) {
  const Eigen::Vector3d towards_sensor = -view_direction.normalized();
  OrientedCloud visible;
  for (size_t i = 0; i < cloud.size(); ++i) {
    if (cloud.normals[i].dot(towards_sensor) > min_cos) {
      visible.points_mm.push_back(cloud.points_mm[i]);
      visible.normals.push_back(cloud.normals[i]);
    }
  }
  return visible;
}

}  // namespace lscan::registration
