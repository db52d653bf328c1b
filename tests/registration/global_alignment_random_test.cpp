// Global alignment of the twin's prism target (models/prism.stl) at uniformly random poses, from
// noisy partial views seen from above (up to 45 deg off vertical). The bench
// (registration_bench) runs 200 such trials and reports the success rate (target >= 99 %); this
// test runs 20 with fixed seeds and requires every one to be right and none to be a wrong pose.

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <memory>
#include <random>
#include <string>

#include "icp_fixture.hpp"
#include "registration/global_alignment.hpp"
#include "registration/mesh_io.hpp"

namespace lscan::registration {
namespace {

constexpr double kPi = 3.14159265358979323846;

struct Target {
  TriangleMesh mesh = loadMesh(std::string(LSCAN_SOURCE_DIR) + "/models/prism.stl");
  RegistrationModel model{sampleSurface(mesh, {.point_count = 50000, .seed = 1})};
  GlobalAligner aligner{model};
};

const Target& target() {
  static const auto kTarget = std::make_unique<Target>();
  return *kTarget;
}

Eigen::Isometry3d uniformPose(std::mt19937_64& rng) {
  std::normal_distribution<double> normal(0.0, 1.0);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::Quaterniond(normal(rng), normal(rng), normal(rng), normal(rng))
                   .normalized()
                   .toRotationMatrix();
  T.translation() = Eigen::Vector3d(normal(rng), normal(rng), normal(rng)) * 200.0;
  return T;
}

TEST(GlobalAlignmentRandom, PrismTargetAtUniformlyRandomPoses) {
  const Target& t = target();
  std::mt19937_64 rng(77);
  std::uniform_real_distribution<double> uniform(0.0, 1.0);
  std::normal_distribution<double> noise(0.0, 0.03);
  int correct = 0;
  const int trials = 20;
  for (int k = 0; k < trials; ++k) {
    const Eigen::Isometry3d truth = uniformPose(rng);  // T_model_scan
    const double tilt = 0.25 * kPi * std::sqrt(uniform(rng));
    const double azimuth = 2.0 * kPi * uniform(rng);
    const Eigen::Vector3d view(std::sin(tilt) * std::cos(azimuth),
                               std::sin(tilt) * std::sin(azimuth), -std::cos(tilt));
    const OrientedCloud visible = cropToVisibleSide(
        sampleSurface(t.mesh, {.point_count = 60000, .seed = 500 + static_cast<uint64_t>(k)}),
        view);
    std::vector<Eigen::Vector3d> scan;
    const Eigen::Isometry3d T_scan_model = truth.inverse();
    for (const auto& p : visible.points_mm)
      scan.push_back(T_scan_model * (p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng))));
    const GlobalAlignmentResult r =
        t.aligner.align(scan, T_scan_model * (t.model.centroid_mm() - 500.0 * view));
    const double error = test::maxDisplacementMm(r.icp.T_model_scan, truth, t.mesh);
    if (r.icp.registered) {
      EXPECT_LT(error, 0.1) << "trial " << k << ": a wrong pose was reported as registered";
      correct += error < 0.1;
    }
    std::printf("[ random ] trial %2d: tilt %4.1f deg, %zu points, %s, error %.3f mm%s%s\n", k,
                tilt * 180 / kPi, scan.size(), r.icp.registered ? "registered" : "NOT registered",
                error, r.icp.registered ? "" : ": ", r.icp.reason.c_str());
  }
  EXPECT_EQ(correct, trials);
}

TEST(GlobalAlignmentRandom, NotchedPrismIsNotThePrismTarget) {
  // Another object of similar size, seen from above: reported as not registered, not a pose.
  const Target& t = target();
  const TriangleMesh other = test::makeNotchedPrism(0.8);
  std::mt19937_64 rng(78);
  for (int k = 0; k < 3; ++k) {
    const Eigen::Isometry3d pose = uniformPose(rng);
    const OrientedCloud visible = cropToVisibleSide(
        sampleSurface(other, {.point_count = 40000, .seed = 600 + static_cast<uint64_t>(k)}),
        Eigen::Vector3d(0.2 * k, 0.1, -1.0));
    std::vector<Eigen::Vector3d> scan;
    for (const auto& p : visible.points_mm) scan.push_back(pose * p);
    const GlobalAlignmentResult r = t.aligner.align(scan, pose * Eigen::Vector3d(0, 0, 500));
    EXPECT_FALSE(r.icp.registered) << "trial " << k << " fitness " << r.icp.fitness;
    EXPECT_FALSE(r.icp.reason.empty());
    std::printf("[ other ] trial %d: fitness %.3f: %s\n", k, r.icp.fitness, r.icp.reason.c_str());
  }
}

TEST(GlobalAlignmentRandom, NanLadenAndEmptyScansAreReportedNotCrashed) {
  const Target& t = target();
  std::vector<Eigen::Vector3d> scan;
  const OrientedCloud visible =
      cropToVisibleSide(sampleSurface(t.mesh, {.point_count = 20000, .seed = 9}), {0, 0, -1});
  for (std::size_t i = 0; i < visible.size(); ++i)
    scan.push_back(i % 3 == 0 ? Eigen::Vector3d::Constant(std::nan("")) : visible.points_mm[i]);
  const GlobalAlignmentResult r = t.aligner.align(scan);
  EXPECT_FALSE(r.icp.registered);
  EXPECT_NE(r.icp.reason.find("non-finite"), std::string::npos) << r.icp.reason;
  const GlobalAlignmentResult e = t.aligner.align({});
  EXPECT_FALSE(e.icp.registered);
  EXPECT_FALSE(e.icp.reason.empty());
  const IcpResult i = alignScanToModel(t.model, scan, Eigen::Isometry3d::Identity());
  EXPECT_FALSE(i.registered);
  EXPECT_NE(i.reason.find("non-finite"), std::string::npos) << i.reason;
}

}  // namespace
}  // namespace lscan::registration
