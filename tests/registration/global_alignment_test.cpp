// Global alignment: the pose from no initial guess, for arbitrary rotations, and failure reports.

#include "registration/global_alignment.hpp"

#include <gtest/gtest.h>

#include <chrono>
#include <cstdio>
#include <memory>
#include <random>

#include "icp_fixture.hpp"

namespace lscan::registration {
namespace {

using test::maxDisplacementMm;
using test::prismModel;

std::unique_ptr<GlobalAligner> makeAligner() {
  const RegistrationModel& model = prismModel().model;  // built outside the timed part
  const auto a = std::chrono::steady_clock::now();
  auto aligner = std::make_unique<GlobalAligner>(model);
  const auto b = std::chrono::steady_clock::now();
  std::printf("[ global ] pair table built in %.0f ms\n",
              std::chrono::duration<double, std::milli>(b - a).count());
  return aligner;
}

const GlobalAligner& aligner() {
  static const std::unique_ptr<GlobalAligner> kAligner = makeAligner();
  return *kAligner;
}

struct SyntheticScan {
  std::vector<Eigen::Vector3d> points_scan_mm;
  Eigen::Vector3d viewpoint_scan_mm;
};

/// The side of the prism a sensor looking along `view_object` sees, with 0.02 mm noise, expressed
/// in a scan frame where the model sits at T_model_scan.
SyntheticScan visibleSideScan(const Eigen::Isometry3d& T_model_scan,
                              const Eigen::Vector3d& view_object, uint64_t seed) {
  const auto& prism = prismModel();
  const OrientedCloud visible = cropToVisibleSide(
      sampleSurface(prism.mesh, {.point_count = 30000, .seed = seed}), view_object);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.02);
  const Eigen::Isometry3d T_scan_model = T_model_scan.inverse();
  SyntheticScan scan;
  for (const auto& p : visible.points_mm)
    scan.points_scan_mm.push_back(T_scan_model *
                                  (p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng))));
  scan.viewpoint_scan_mm =
      T_scan_model * (prism.model.centroid_mm() - 500.0 * view_object.normalized());
  return scan;
}

TEST(GlobalAlignment, FindsThePoseFromAnyOrientation) {
  const auto& prism = prismModel();
  std::mt19937_64 rng(41);
  std::uniform_real_distribution<double> angle(0.0, 3.14159265358979);
  const Eigen::Vector3d views[] = {{-0.5, -0.3, -1.0}, {0.4, -0.6, -1.0}, {-0.2, 0.5, -1.0}};
  for (int trial = 0; trial < 3; ++trial) {
    const Eigen::Isometry3d truth = test::randomPose(rng, angle(rng), 400.0);
    const SyntheticScan scan =
        visibleSideScan(truth, views[trial], 100 + static_cast<uint64_t>(trial));
    const auto a = std::chrono::steady_clock::now();
    const GlobalAlignmentResult r = aligner().align(scan.points_scan_mm, scan.viewpoint_scan_mm);
    const auto b = std::chrono::steady_clock::now();
    const double error = maxDisplacementMm(r.icp.T_model_scan, truth, prism.mesh);
    std::printf(
        "[ global ] trial %d: %zu points, %d hypotheses scored, %d refined, fitness %.3f "
        "(runner-up %.3f), error %.2e mm, %.0f ms\n",
        trial, scan.points_scan_mm.size(), r.hypotheses_scored, r.hypotheses_refined, r.icp.fitness,
        r.runner_up_fitness, error, std::chrono::duration<double, std::milli>(b - a).count());
    EXPECT_TRUE(r.icp.registered) << r.icp.reason;
    EXPECT_LT(error, 0.01);
  }
}

TEST(GlobalAlignment, ScanOfAnotherShapeIsNotRegistered) {
  std::mt19937_64 rng(42);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<Eigen::Vector3d> sphere;
  for (int i = 0; i < 8000; ++i) {
    Eigen::Vector3d d(normal(rng), normal(rng), normal(rng));
    d.normalize();
    if (d.z() > 0) sphere.push_back(Eigen::Vector3d(200, 100, 50) + 25.0 * d);  // the upper half
  }
  const GlobalAlignmentResult r = aligner().align(sphere);
  EXPECT_FALSE(r.icp.registered);
  EXPECT_FALSE(r.icp.reason.empty());
  std::printf("[ global ] hemisphere: fitness %.3f, reason: %s\n", r.icp.fitness,
              r.icp.reason.c_str());
}

TEST(GlobalAlignment, TooFewPoints) {
  const std::vector<Eigen::Vector3d> few = {{0, 0, 0}, {1, 0, 0}};
  const GlobalAlignmentResult r = aligner().align(few);
  EXPECT_FALSE(r.icp.registered);
  EXPECT_FALSE(r.icp.reason.empty());
}

}  // namespace
}  // namespace lscan::registration
