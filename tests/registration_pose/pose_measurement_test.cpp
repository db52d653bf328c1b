// Pose measurement of twin-like scenes: the support plane is removed only when it is one, the pose
// is found from no guess at any platform angle, another object is not registered, a unit mismatch
// is an error naming the model.

#include "apps/pose_measurement.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <memory>
#include <random>

#include "calib/input_error.hpp"
#include "registration/icp.hpp"
#include "pose_scene.hpp"
#include "registration/test_shapes.hpp"

namespace lscan::apps {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

const PoseMeasurer& prismMeasurer() {
  static const auto kMeasurer =
      std::make_unique<PoseMeasurer>(test::prismTarget(), "models/prism.stl");
  return *kMeasurer;
}

double rotationErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() / kDeg;
}

TEST(SupportPlane, PlatformAroundTheObjectIsRemoved) {
  const test::Scene scene =
      test::sceneOnPlatform(test::prismTarget(), test::platformPose(0.5), 20000, 30000, 80, 0.03, 1);
  std::vector<Eigen::Vector3d> points = scene.points_base_mm;
  const SupportPlaneCrop crop = cropSupportPlane(points, Eigen::Vector3d(50, -200, 600));
  ASSERT_TRUE(crop.found) << crop.note;
  EXPECT_GT(crop.normal_base.z(), 0.999);
  EXPECT_NEAR(crop.offset_mm, 240.0, 0.05);
  // Every platform point goes, and the object loses at most its lowest 1.5 mm.
  EXPECT_GE(crop.removed, scene.platform_points);
  EXPECT_LT(crop.removed, scene.platform_points + scene.object_points / 50);
  for (const auto& p : points) EXPECT_GT(p.z(), 240.0 + 1.4);
}

TEST(SupportPlane, ObjectAloneKeepsItsTopFace) {
  // Without a platform the largest plane is a face of the object itself: not a support.
  const test::Scene scene =
      test::sceneOnPlatform(test::prismTarget(), test::platformPose(0.2), 30000, 0, 80, 0.03, 2);
  std::vector<Eigen::Vector3d> points = scene.points_base_mm;
  const SupportPlaneCrop crop = cropSupportPlane(points, Eigen::Vector3d(50, -200, 600));
  EXPECT_FALSE(crop.found);
  EXPECT_FALSE(crop.note.empty());
  EXPECT_EQ(points.size(), scene.points_base_mm.size());
}

TEST(SupportPlane, TooFewPoints) {
  std::vector<Eigen::Vector3d> points(10, Eigen::Vector3d::Zero());
  const SupportPlaneCrop crop = cropSupportPlane(points, Eigen::Vector3d(0, 0, 1000));
  EXPECT_FALSE(crop.found);
  EXPECT_EQ(points.size(), 10u);
}

// Formerly a known defect: at 122 deg the result was registered with fitness 1.000 but 1.88 mm /
// 0.09 deg from the truth. Cause: models/prism.stl is a union of overlapping solids; the end disc
// of its cylinder (y = 18, normal -y) lies inside the base block. Sampled into the model (and,
// without occlusion, into this scene), that disc shifted 1.9 mm along y sits 0.1 mm from the
// block's y = 20 wall: a consistent wrong minimum that no kernel width escapes. sampleSurface now
// drops interior samples (winding number), as no sensor can see them.
TEST(PoseMeasurer, FindsThePrismOnThePlatformAtAnyAngleFromNoGuess) {
  for (int k = 0; k < 6; ++k) {
    const Eigen::Isometry3d truth = test::platformPose(k * 61.0 * kDeg);
    const test::Scene scene = test::sceneOnPlatform(test::prismTarget(), truth, 40000, 40000, 80,
                                                    0.03, 10 + static_cast<std::uint64_t>(k));
    const PoseMeasurement m =
        prismMeasurer().measure(scene.points_base_mm, Eigen::Vector3d(50, -200, 570));
    ASSERT_TRUE(m.registered) << "angle " << k * 61 << ": " << m.reason;
    EXPECT_TRUE(m.support.found) << m.support.note;
    EXPECT_TRUE(m.global);
    const double t_err = (m.T_base_object.translation() - truth.translation()).norm();
    // Seen from above, the walls only at grazing angles: the horizontal position is the least
    // constrained (the bound on relative poses is 0.5 mm / 0.1 deg).
    EXPECT_LT(t_err, 0.1) << "angle " << k * 61;
    EXPECT_LT(rotationErrorDeg(m.T_base_object, truth), 0.05) << "angle " << k * 61;
    std::printf("[ platform %3d deg ] error %.4f mm, %.4f deg, fitness %.3f, %d iterations\n",
                k * 61, t_err, rotationErrorDeg(m.T_base_object, truth), m.icp.fitness,
                m.icp.iterations);
    EXPECT_GT(m.icp.fitness, 0.95);
  }
}

// From a 2-3 mm / 3 deg guess (formerly 1.90 mm off with fitness 1, the same wrong minimum).
TEST(PoseMeasurer, GuessRunsIcpOnly) {
  const Eigen::Isometry3d truth = test::platformPose(0.7);
  const test::Scene scene =
      test::sceneOnPlatform(test::prismTarget(), truth, 30000, 30000, 80, 0.03, 21);
  Eigen::Isometry3d guess = truth;
  guess.translation() += Eigen::Vector3d(2, -2, 1);
  guess.linear() = guess.linear() * Eigen::AngleAxisd(3 * kDeg, Eigen::Vector3d::UnitZ());
  const PoseMeasurement m = prismMeasurer().measure(scene.points_base_mm, {}, guess);
  ASSERT_TRUE(m.registered) << m.reason;
  EXPECT_FALSE(m.global);
  EXPECT_EQ(m.global_ns, 0);
  EXPECT_LT((m.T_base_object.translation() - truth.translation()).norm(), 0.1);
  EXPECT_LT(rotationErrorDeg(m.T_base_object, truth), 0.05);
}

// Seen from above, the horizontal position is held by walls at grazing angles only: starts 2 to 5
// mm off horizontally (and 3 deg in yaw) in 8 directions all reach the truth, none is registered
// away from it.
TEST(PoseMeasurer, HorizontalOffsetsUpToFiveMillimetresReachTheTruth) {
  for (const double angle_deg : {0.0, 122.0}) {
    const Eigen::Isometry3d truth = test::platformPose(angle_deg * kDeg);
    const test::Scene scene = test::sceneOnPlatform(test::prismTarget(), truth, 40000, 40000, 80,
                                                    0.03, 60 + static_cast<std::uint64_t>(angle_deg));
    double worst_mm = 0.0, worst_deg = 0.0;
    for (const double offset_mm : {2.0, 5.0}) {
      for (int d = 0; d < 8; ++d) {
        Eigen::Isometry3d guess = truth;
        guess.translation() +=
            offset_mm * Eigen::Vector3d(std::cos(d * 45 * kDeg), std::sin(d * 45 * kDeg), 0);
        guess.linear() =
            guess.linear() * Eigen::AngleAxisd((d % 2 ? 3 : -3) * kDeg, Eigen::Vector3d::UnitZ());
        const PoseMeasurement m =
            prismMeasurer().measure(scene.points_base_mm, Eigen::Vector3d(50, -200, 570), guess);
        ASSERT_TRUE(m.registered) << angle_deg << " deg, " << offset_mm << " mm, direction " << d
                                  << ": " << m.reason;
        worst_mm = std::max(worst_mm, (m.T_base_object.translation() - truth.translation()).norm());
        worst_deg = std::max(worst_deg, rotationErrorDeg(m.T_base_object, truth));
      }
    }
    std::printf("[ offsets ] platform %3.0f deg: worst error %.4f mm, %.4f deg over 16 starts\n",
                angle_deg, worst_mm, worst_deg);
    EXPECT_LT(worst_mm, 0.1);
    EXPECT_LT(worst_deg, 0.05);
  }
}

// Patches inside three faces whose normals lie in the x-z plane (the block top, the post top, the
// sloped face; model frame), away from every edge: nothing holds the position along y. Then a
// few points of the post's y = -6 wall, 0.1 % of the scan: held, but too weakly. Both refused,
// naming y.
TEST(PoseMeasurer, WeaklyHeldDirectionIsRefusedAndNamed) {
  const Eigen::Isometry3d truth = test::platformPose(0.0);
  const registration::OrientedCloud all =
      registration::sampleSurface(test::prismTarget(), {.point_count = 200000, .seed = 71});
  const auto inside = [](const Eigen::Vector3d& p, double x0, double x1, double y0, double y1) {
    return p.x() > x0 && p.x() < x1 && p.y() > y0 && p.y() < y1;
  };
  std::vector<Eigen::Vector3d> patches, wall;
  for (std::size_t i = 0; i < all.size(); ++i) {
    const Eigen::Vector3d& p = all.points_mm[i];
    const Eigen::Vector3d& n = all.normals[i];
    const bool block_top = n.z() > 0.99 && std::abs(p.z() - 24) < 1e-6 && inside(p, 8, 26, 0, 12);
    const bool post_top = n.z() > 0.99 && std::abs(p.z() - 32) < 1e-6 && inside(p, 19, 27, -17, -9);
    const bool slope = std::abs(n.x() - 0.659) < 0.01 && inside(p, -24, -2, -12, 12);
    if (block_top || post_top || slope) patches.push_back(truth * p);
    if (n.y() > 0.99 && std::abs(p.y() + 6) < 1e-6 && inside(p, 18, 28, -7, -5) && p.z() > 24 &&
        p.z() < 30)
      wall.push_back(truth * p);
  }
  ASSERT_GT(patches.size(), 5000u);
  for (const std::size_t walls : {std::size_t{0}, patches.size() / 1000}) {
    ASSERT_GE(wall.size(), walls);
    std::vector<Eigen::Vector3d> scan = patches;
    scan.insert(scan.end(), wall.begin(), wall.begin() + static_cast<std::ptrdiff_t>(walls));
    Eigen::Isometry3d guess = truth;
    guess.translation() += Eigen::Vector3d(0.2, 0.0, 0.1);
    const registration::IcpResult r =
        registration::alignScanToModel(prismMeasurer().model(), scan, guess.inverse());
    EXPECT_FALSE(r.registered) << walls << " wall points";
    EXPECT_NE(r.reason.find("weak direction: translation along"), std::string::npos) << r.reason;
    EXPECT_GT(std::abs(r.weak_direction.tail<3>().normalized().y()), 0.9) << r.reason;
    EXPECT_LT(r.weak_share, registration::IcpOptions{}.min_weak_share);
    std::printf("[ weak ] %zu of %zu points on a y wall: %s\n", walls, scan.size(),
                r.reason.c_str());
  }
}

TEST(PoseMeasurer, AnotherObjectIsNotRegistered) {
  // A plain 70 x 45 x 30 mm box and a cylinder (r 25, h 35) on the platform, scanned like the
  // prism: no face of the prism fits either.
  const registration::TriangleMesh box = registration::test::makeBox(70, 45, 30);
  const registration::TriangleMesh cylinder = registration::test::makeCylinder(25, 35);
  int k = 0;
  for (const registration::TriangleMesh* other : {&box, &cylinder}) {
    const test::Scene scene = test::sceneOnPlatform(*other, test::platformPose(0.3 + k), 30000,
                                                    30000, 80, 0.03, 31 + static_cast<std::uint64_t>(k));
    const PoseMeasurement m =
        prismMeasurer().measure(scene.points_base_mm, Eigen::Vector3d(50, -200, 570));
    EXPECT_FALSE(m.registered) << "object " << k << " registered with fitness " << m.icp.fitness;
    EXPECT_FALSE(m.reason.empty());
    std::printf("[ wrong object %d ] fitness %.3f, reason: %s\n", k, m.icp.fitness,
                m.reason.c_str());
    ++k;
  }
}

TEST(PoseMeasurer, UnitMismatchIsAnErrorNamingTheModel) {
  const test::Scene scene =
      test::sceneOnPlatform(test::prismTarget(), test::platformPose(0.1), 20000, 20000, 80, 0.03, 41);
  // A model 50 x too small (a file in metres read as mm would be 1000 x; loadMesh already refuses
  // that one for a part this size): the cloud is far larger than the model.
  const PoseMeasurer tiny(test::scaled(test::prismTarget(), 0.02), "tiny.stl");
  try {
    (void)tiny.measure(scene.points_base_mm);
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.file(), "tiny.stl");
    EXPECT_NE(std::string(e.what()).find("metres"), std::string::npos) << e.what();
  }
  // The cloud in metres against the model in mm.
  std::vector<Eigen::Vector3d> metres;
  for (const auto& p : scene.points_base_mm) metres.push_back(p * 1e-3);
  EXPECT_THROW((void)prismMeasurer().measure(metres), InputError);
}

TEST(PoseMeasurer, NonFiniteAndTooFewPointsAreReportedNotCrashed) {
  std::vector<Eigen::Vector3d> nan(5000, Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN()));
  const PoseMeasurement m = prismMeasurer().measure(nan);
  EXPECT_FALSE(m.registered);
  EXPECT_NE(m.reason.find("finite"), std::string::npos) << m.reason;
  const PoseMeasurement e = prismMeasurer().measure({});
  EXPECT_FALSE(e.registered);
  // NaN holes among good points are skipped.
  test::Scene scene =
      test::sceneOnPlatform(test::prismTarget(), test::platformPose(0.4), 30000, 30000, 80, 0.03, 51);
  for (std::size_t i = 0; i < scene.points_base_mm.size(); i += 10)
    scene.points_base_mm[i] = Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
  const PoseMeasurement h = prismMeasurer().measure(scene.points_base_mm, Eigen::Vector3d(50, -200, 570));
  EXPECT_TRUE(h.registered) << h.reason;
}

}  // namespace
}  // namespace lscan::apps
