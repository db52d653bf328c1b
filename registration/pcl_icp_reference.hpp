#pragma once
/// PCL's ICP, the independent implementation lscan's ICP is cross-checked and benchmarked against
/// (tests/registration/icp_pcl_compare_test.cpp, bench/registration_bench.cpp). PCL's registration
/// templates are the slowest code of the project to compile, so they are instantiated here once
/// for both users. Not part of lscan::registration: only that test and that benchmark link it.

#include <Eigen/Geometry>
#include <memory>
#include <vector>

namespace lscan::registration {

enum class PclIcpMetric {
  kPointToPoint,  ///< pcl::IterativeClosestPoint<PointXYZ, PointXYZ>
  kPointToPlane,  ///< pcl::IterativeClosestPointWithNormals<PointNormal, PointNormal>
};

/// PCL's own settings, passed through unchanged.
struct PclIcpOptions {
  double max_correspondence_mm = 8.0;
  int max_iterations = 50;
  double transformation_epsilon = 1e-12;     ///< setTransformationEpsilon
  double euclidean_fitness_epsilon = 1e-12;  ///< setEuclideanFitnessEpsilon
};

struct PclIcpResult {
  /// PCL's final transformation in double, its rotation re-orthonormalised (PCL works in float).
  Eigen::Isometry3d T_target_source = Eigen::Isometry3d::Identity();
  bool converged = false;  ///< PCL's hasConverged()
};

/// The two clouds, converted to PCL's float points once. Every align() sets up PCL's ICP afresh
/// (including the KD-tree of the target), as a PCL user does for each new scan.
class PclIcpReference {
 public:
  /// Normals are needed by kPointToPlane only (one per point; kPointToPoint ignores them).
  PclIcpReference(PclIcpMetric metric, const std::vector<Eigen::Vector3d>& source_points,
                  const std::vector<Eigen::Vector3d>& source_normals,
                  const std::vector<Eigen::Vector3d>& target_points,
                  const std::vector<Eigen::Vector3d>& target_normals);
  ~PclIcpReference();
  PclIcpReference(const PclIcpReference&) = delete;
  PclIcpReference& operator=(const PclIcpReference&) = delete;

  PclIcpResult align(const Eigen::Isometry3d& T_target_source_guess,
                     const PclIcpOptions& options) const;

 private:
  struct Clouds;
  PclIcpMetric metric_;
  std::unique_ptr<Clouds> clouds_;
};

}  // namespace lscan::registration
