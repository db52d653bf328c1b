#include "registration/pcl_icp_reference.hpp"

#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

#include <cassert>

namespace lscan::registration {

struct PclIcpReference::Clouds {
  pcl::PointCloud<pcl::PointXYZ>::Ptr source_xyz, target_xyz;
  pcl::PointCloud<pcl::PointNormal>::Ptr source_n, target_n;
};

namespace {

template <typename Point>
typename pcl::PointCloud<Point>::Ptr toPcl(const std::vector<Eigen::Vector3d>& points,
                                           const std::vector<Eigen::Vector3d>& normals) {
  auto cloud = pcl::make_shared<pcl::PointCloud<Point>>();
  cloud->resize(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) {
    (*cloud)[i].getVector3fMap() = points[i].cast<float>();
    if constexpr (std::is_same_v<Point, pcl::PointNormal>) {
      (*cloud)[i].getNormalVector3fMap() = normals[i].cast<float>();
    }
  }
  return cloud;
}

template <typename Icp>
PclIcpResult run(Icp& icp, const typename Icp::PointCloudSource::Ptr& source,
                 const typename Icp::PointCloudTarget::Ptr& target, const Eigen::Isometry3d& guess,
                 const PclIcpOptions& options) {
  icp.setInputSource(source);
  icp.setInputTarget(target);
  icp.setMaxCorrespondenceDistance(options.max_correspondence_mm);
  icp.setMaximumIterations(options.max_iterations);
  icp.setTransformationEpsilon(options.transformation_epsilon);
  icp.setEuclideanFitnessEpsilon(options.euclidean_fitness_epsilon);
  typename Icp::PointCloudSource aligned;
  icp.align(aligned, guess.matrix().cast<float>());
  PclIcpResult result;
  result.T_target_source = Eigen::Isometry3d(icp.getFinalTransformation().template cast<double>());
  result.T_target_source.linear() =
      Eigen::Quaterniond(result.T_target_source.linear()).normalized().toRotationMatrix();
  result.converged = icp.hasConverged();
  return result;
}

}  // namespace

PclIcpReference::PclIcpReference(PclIcpMetric metric,
                                 const std::vector<Eigen::Vector3d>& source_points,
                                 const std::vector<Eigen::Vector3d>& source_normals,
                                 const std::vector<Eigen::Vector3d>& target_points,
                                 const std::vector<Eigen::Vector3d>& target_normals)
    : metric_(metric), clouds_(std::make_unique<Clouds>()) {
  if (metric == PclIcpMetric::kPointToPoint) {
    clouds_->source_xyz = toPcl<pcl::PointXYZ>(source_points, source_normals);
    clouds_->target_xyz = toPcl<pcl::PointXYZ>(target_points, target_normals);
  } else {
    assert(source_normals.size() == source_points.size());
    assert(target_normals.size() == target_points.size());
    clouds_->source_n = toPcl<pcl::PointNormal>(source_points, source_normals);
    clouds_->target_n = toPcl<pcl::PointNormal>(target_points, target_normals);
  }
}

PclIcpReference::~PclIcpReference() = default;

PclIcpResult PclIcpReference::align(const Eigen::Isometry3d& T_target_source_guess,
                                    const PclIcpOptions& options) const {
  if (metric_ == PclIcpMetric::kPointToPoint) {
    pcl::IterativeClosestPoint<pcl::PointXYZ, pcl::PointXYZ> icp;
    return run(icp, clouds_->source_xyz, clouds_->target_xyz, T_target_source_guess, options);
  }
  pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> icp;
  return run(icp, clouds_->source_n, clouds_->target_n, T_target_source_guess, options);
}

}  // namespace lscan::registration
