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

/// `mesh` at T_model_scan seen along `view_object` (its visible side, 0.02 mm noise), and the
/// sensor's position in the scan frame.
SyntheticScan meshScan(const TriangleMesh& mesh, const Eigen::Isometry3d& T_model_scan,
                       const Eigen::Vector3d& view_object, uint64_t seed) {
  const OrientedCloud visible =
      cropToVisibleSide(sampleSurface(mesh, {.point_count = 30000, .seed = seed}), view_object);
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> noise(0.0, 0.02);
  const Eigen::Isometry3d T_scan_model = T_model_scan.inverse();
  SyntheticScan scan;
  for (const auto& p : visible.points_mm)
    scan.points_scan_mm.push_back(T_scan_model *
                                  (p + Eigen::Vector3d(noise(rng), noise(rng), noise(rng))));
  const BoundingBox box = boundingBox(mesh);
  scan.viewpoint_scan_mm =
      T_scan_model * (0.5 * (box.min_mm + box.max_mm) - 500.0 * view_object.normalized());
  return scan;
}

/// The box with a step and a boss (test::makeFeaturedBox), its model prepared once.
const RegistrationModel& featuredBoxModel() {
  static const RegistrationModel kModel(
      sampleSurface(test::makeFeaturedBox(), {.point_count = 50000, .seed = 3}));
  return kModel;
}

// A box with a step and a boss seen from above, standing at several turns: registered at the
// truth (the box turned upside down lays its body on the same points: see the next test).
TEST(GlobalAlignment, ABoxWithAStepAndABossSeenFromAboveIsRegistered) {
  const TriangleMesh box = test::makeFeaturedBox();
  const GlobalAligner box_aligner(featuredBoxModel());
  std::mt19937_64 rng(7);
  std::uniform_real_distribution<double> yaw(-3.14159265358979, 3.14159265358979);
  const Eigen::Vector3d views[] = {{0.3, 0.2, -1.0}, {0.25, -0.1, -1.0}, {-0.15, 0.3, -1.0}};
  for (int trial = 0; trial < 3; ++trial) {
    // Standing on its bottom, turned about z, somewhere on a platform.
    Eigen::Isometry3d T_scan_model = Eigen::Isometry3d::Identity();
    T_scan_model.rotate(Eigen::AngleAxisd(yaw(rng), Eigen::Vector3d::UnitZ()));
    T_scan_model.pretranslate(Eigen::Vector3d(300.0 + 20 * trial, -100.0, 12.0));
    const Eigen::Vector3d view_object = T_scan_model.linear().transpose() * views[trial];
    const SyntheticScan scan =
        meshScan(box, T_scan_model.inverse(), view_object, 200 + static_cast<uint64_t>(trial));
    const GlobalAlignmentResult r = box_aligner.align(scan.points_scan_mm, scan.viewpoint_scan_mm);
    const double error = maxDisplacementMm(r.icp.T_model_scan, T_scan_model.inverse(), box);
    std::printf("[ global ] featured box %d: fitness %.3f, coverage %.3f, error %.2e mm, %s\n",
                trial, r.icp.fitness, r.coverage.share(), error,
                r.icp.registered ? "registered" : r.icp.reason.c_str());
    EXPECT_TRUE(r.icp.registered) << r.icp.reason;
    EXPECT_LT(error, 0.05);
  }
}

// The rival itself: the box turned upside down (180 deg about its x axis, raised by its height)
// lays its body on the body's points and, refined by ICP, explains nearly every point in its own
// fitness region; on the points near either pose it leaves the step's and the boss' unexplained.
TEST(GlobalAlignment, SharedFitnessCountsThePointsAFlippedBoxLeavesOutAgainstIt) {
  const TriangleMesh box = test::makeFeaturedBox();
  const RegistrationModel& model = featuredBoxModel();
  Eigen::Isometry3d T_scan_model = Eigen::Isometry3d::Identity();
  T_scan_model.rotate(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()));
  T_scan_model.pretranslate(Eigen::Vector3d(250.0, 40.0, 5.0));
  const Eigen::Isometry3d truth = T_scan_model.inverse();
  const SyntheticScan scan = meshScan(box, truth, Eigen::Vector3d(0.2, 0.3, -1.0), 11);
  Eigen::Isometry3d flip = Eigen::Isometry3d::Identity();  // object -> object, upside down
  flip.translate(Eigen::Vector3d(0, 0, 30));
  flip.rotate(Eigen::AngleAxisd(3.14159265358979, Eigen::Vector3d::UnitX()));
  const IcpOptions options;
  const IcpResult flipped =
      alignScanToModel(model, scan.points_scan_mm, flip.inverse() * truth, options);
  const IcpResult right = alignScanToModel(model, scan.points_scan_mm, truth, options);
  const SharedFitness f =
      sharedFitness(model, options, right.T_model_scan, flipped.T_model_scan, scan.points_scan_mm);
  std::printf("[ global ] own fitness: right %.3f, flipped %.3f; shared (%d points): %.3f vs %.3f\n",
              right.fitness, flipped.fitness, f.shared, f.a, f.b);
  ASSERT_TRUE(right.registered) << right.reason;
  EXPECT_GT(right.fitness, 0.99);
  // Over its own region the flipped pose passes a global pose's fitness test (0.9)...
  EXPECT_GT(flipped.fitness, GlobalAlignmentOptions{}.min_fitness);
  EXPECT_GT(maxDisplacementMm(flipped.T_model_scan, truth, box), 10.0);
  // ... because its region leaves points out that the right pose's holds.
  EXPECT_LT(flipped.region_count, f.shared);
  EXPECT_EQ(f.shared, right.region_count);
  EXPECT_GT(f.a, 0.99);
  EXPECT_LT(f.b, flipped.fitness - 0.05);  // the step and the boss count against it
  // Symmetric in its arguments.
  const SharedFitness g =
      sharedFitness(model, options, flipped.T_model_scan, right.T_model_scan, scan.points_scan_mm);
  EXPECT_EQ(g.shared, f.shared);
  EXPECT_DOUBLE_EQ(g.a, f.b);
  EXPECT_DOUBLE_EQ(g.b, f.a);
}

// A copy of the prism scaled by 0.8 is another object: at its best pose the model explains
// 0.90-0.94 of the points and covers nearly all it should, but other poses explain about as
// much of the same points. It must never be registered as the prism.
TEST(GlobalAlignment, APrismScaledByPointEightIsNotRegisteredAsThePrism) {
  const TriangleMesh scaled = test::makeNotchedPrism(0.8);
  std::mt19937_64 rng(43);
  std::uniform_real_distribution<double> angle(0.0, 3.14159265358979);
  std::uniform_real_distribution<double> tilt(-0.5, 0.5);
  for (int trial = 0; trial < 6; ++trial) {
    const Eigen::Isometry3d pose = test::randomPose(rng, angle(rng), 300.0);
    const Eigen::Vector3d view(tilt(rng), tilt(rng), -1.0);
    const SyntheticScan scan = meshScan(scaled, pose, view, 300 + static_cast<uint64_t>(trial));
    const GlobalAlignmentResult r = aligner().align(scan.points_scan_mm, scan.viewpoint_scan_mm);
    std::printf("[ global ] prism x0.8 %d: fitness %.3f, coverage %.3f: %s\n", trial,
                r.icp.fitness, r.coverage.share(),
                r.icp.registered ? "REGISTERED" : r.icp.reason.c_str());
    EXPECT_FALSE(r.icp.registered) << "fitness " << r.icp.fitness << ", coverage "
                                   << r.coverage.share();
  }
}

TEST(GlobalAlignment, TooFewPoints) {
  const std::vector<Eigen::Vector3d> few = {{0, 0, 0}, {1, 0, 0}};
  const GlobalAlignmentResult r = aligner().align(few);
  EXPECT_FALSE(r.icp.registered);
  EXPECT_FALSE(r.icp.reason.empty());
}

}  // namespace
}  // namespace lscan::registration
