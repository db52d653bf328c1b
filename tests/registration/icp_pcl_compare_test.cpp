// Cross-check against PCL's point-to-plane ICP (pcl::IterativeClosestPointWithNormals) on the
// same input: both must reach the truth, lscan at least as accurately.

#include <gtest/gtest.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/registration/icp.h>

#include <chrono>
#include <cstdio>
#include <random>

#include "icp_fixture.hpp"
#include "registration/icp.hpp"

namespace lscan::registration {
namespace {

using test::maxDisplacementMm;

pcl::PointCloud<pcl::PointNormal>::Ptr toPcl(const std::vector<Eigen::Vector3d>& points,
                                             const std::vector<Eigen::Vector3d>& normals) {
  auto cloud = pcl::make_shared<pcl::PointCloud<pcl::PointNormal>>();
  cloud->resize(points.size());
  for (size_t i = 0; i < points.size(); ++i) {
    pcl::PointNormal& p = (*cloud)[i];
    p.getVector3fMap() = points[i].cast<float>();
    p.getNormalVector3fMap() = normals[i].cast<float>();
  }
  return cloud;
}

TEST(IcpVersusPcl, BothReachTheTruthLscanAtLeastAsAccurately) {
  const auto& prism = test::prismModel();
  Eigen::Isometry3d truth = Eigen::Isometry3d::Identity();  // T_model_scan
  truth.linear() =
      Eigen::AngleAxisd(-0.4, Eigen::Vector3d(0.3, -1, 0.5).normalized()).toRotationMatrix();
  truth.translation() = Eigen::Vector3d(35.0, -20.0, 60.0);
  const Eigen::Isometry3d T_scan_model = truth.inverse();
  std::vector<Eigen::Vector3d> scan, scan_normals;
  for (size_t i = 0; i < prism.cloud.size(); i += 2) {
    scan.push_back(T_scan_model * prism.cloud.points_mm[i]);
    scan_normals.push_back(T_scan_model.linear() * prism.cloud.normals[i]);
  }
  const auto target = toPcl(prism.cloud.points_mm, prism.cloud.normals);
  const auto source = toPcl(scan, scan_normals);

  std::mt19937_64 rng(31);
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::Isometry3d guess =
        test::perturbed(truth, rng, 3.0 * 3.14159265358979 / 180.0, 3.0, prism.model.centroid_mm());

    pcl::IterativeClosestPointWithNormals<pcl::PointNormal, pcl::PointNormal> pcl_icp;
    pcl_icp.setInputSource(source);
    pcl_icp.setInputTarget(target);
    pcl_icp.setMaxCorrespondenceDistance(8.0);
    pcl_icp.setMaximumIterations(200);
    pcl_icp.setTransformationEpsilon(1e-14);
    pcl_icp.setEuclideanFitnessEpsilon(1e-14);
    pcl::PointCloud<pcl::PointNormal> aligned;
    const auto a = std::chrono::steady_clock::now();
    pcl_icp.align(aligned, guess.matrix().cast<float>());
    const auto b = std::chrono::steady_clock::now();
    Eigen::Isometry3d pcl_T(pcl_icp.getFinalTransformation().cast<double>());
    pcl_T.linear() = Eigen::Quaterniond(pcl_T.linear()).normalized().toRotationMatrix();

    const IcpResult ours = alignScanToModel(prism.model, scan, guess);
    const auto c = std::chrono::steady_clock::now();
    ASSERT_TRUE(ours.registered) << ours.reason;
    ASSERT_TRUE(pcl_icp.hasConverged());
    const double pcl_error = maxDisplacementMm(pcl_T, truth, prism.mesh);
    const double our_error = maxDisplacementMm(ours.T_model_scan, truth, prism.mesh);
    std::printf("[ vs PCL ] trial %d: PCL error %.2e mm in %.1f ms; lscan %.2e mm in %.1f ms\n",
                trial, pcl_error, std::chrono::duration<double, std::milli>(b - a).count(),
                our_error, std::chrono::duration<double, std::milli>(c - b).count());
    EXPECT_LT(pcl_error, 0.01);
    EXPECT_LT(our_error, 0.01);
    EXPECT_LE(our_error, pcl_error);
  }
}

}  // namespace
}  // namespace lscan::registration
