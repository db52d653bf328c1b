// Cross-check against PCL's point-to-plane ICP (pcl::IterativeClosestPointWithNormals) on the
// same input: both must reach the truth, lscan at least as accurately.

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <random>

#include "icp_fixture.hpp"
#include "registration/icp.hpp"
#include "registration/pcl_icp_reference.hpp"

namespace lscan::registration {
namespace {

using test::maxDisplacementMm;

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
  const PclIcpReference pcl_icp(PclIcpMetric::kPointToPlane, scan, scan_normals,
                                prism.cloud.points_mm, prism.cloud.normals);
  PclIcpOptions pcl_options;
  pcl_options.max_correspondence_mm = 8.0;
  pcl_options.max_iterations = 200;
  pcl_options.transformation_epsilon = 1e-14;
  pcl_options.euclidean_fitness_epsilon = 1e-14;

  std::mt19937_64 rng(31);
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::Isometry3d guess =
        test::perturbed(truth, rng, 3.0 * 3.14159265358979 / 180.0, 3.0, prism.model.centroid_mm());

    const auto a = std::chrono::steady_clock::now();
    const PclIcpResult pcl_result = pcl_icp.align(guess, pcl_options);
    const auto b = std::chrono::steady_clock::now();
    const Eigen::Isometry3d& pcl_T = pcl_result.T_target_source;

    const IcpResult ours = alignScanToModel(prism.model, scan, guess);
    const auto c = std::chrono::steady_clock::now();
    ASSERT_TRUE(ours.registered) << ours.reason;
    ASSERT_TRUE(pcl_result.converged);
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
