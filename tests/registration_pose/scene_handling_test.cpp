// Pose measurement in real scenes (synthetic clouds with known truth): the support is found when
// it is seen on one side only and never taken from the part's own faces; a configured support
// plane is used as given; clamps and a neighbour beside the part do not sink the right pose; a
// part cut by the sweep still registers; a cloud of nothing but clutter is refused; the fitness
// counts the model's bounding region only and the coverage tells a right pose from one hanging
// over other surfaces.

#include <gtest/gtest.h>

#include <cstdio>
#include <memory>

#include "apps/pose_measurement.hpp"
#include "pose_scene.hpp"
#include "registration/icp.hpp"
#include "registration/test_shapes.hpp"
#include "registration/view_coverage.hpp"

namespace lscan::apps::scene_test {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;
const Eigen::Vector3d kViewpoint(50, -200, 570);

const PoseMeasurer& prismMeasurer() {
  static const auto kMeasurer =
      std::make_unique<PoseMeasurer>(test::prismTarget(), "models/prism.stl");
  return *kMeasurer;
}

double rotationErrorDeg(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle() / kDeg;
}

double translationErrorMm(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return (a.translation() - b.translation()).norm();
}

/// Points of `scene` kept by `keep` (base frame).
template <typename Keep>
test::Scene filtered(const test::Scene& scene, Keep keep) {
  test::Scene out;
  for (std::size_t i = 0; i < scene.points_base_mm.size(); ++i) {
    const Eigen::Vector3d& p = scene.points_base_mm[i];
    if (!keep(p)) continue;
    out.points_base_mm.push_back(p);
    (i < scene.object_points ? out.object_points : out.platform_points)++;
  }
  return out;
}

/// The visible side of `mesh` at T_base_mesh (no platform), noise 0.03 mm.
std::vector<Eigen::Vector3d> clutter(const registration::TriangleMesh& mesh,
                                     const Eigen::Isometry3d& T_base_mesh, int points,
                                     std::uint64_t seed) {
  return test::sceneOnPlatform(mesh, T_base_mesh, points, 0, 80, 0.03, seed).points_base_mm;
}

Eigen::Isometry3d beside(const Eigen::Isometry3d& T_base_object, const Eigen::Vector3d& offset) {
  Eigen::Isometry3d T = T_base_object;
  T.translation() += T_base_object.linear() * offset;
  return T;
}

TEST(SceneSupport, SeenOnOneSideOnlyIsFoundAndTheObjectKept) {
  for (int k = 0; k < 3; ++k) {
    const Eigen::Isometry3d truth = test::platformPose(0.4 + k);
    const test::Scene full = test::sceneOnPlatform(test::prismTarget(), truth, 30000, 40000, 90,
                                                   0.03, 31 + static_cast<std::uint64_t>(k));
    // A pallet edge: the support only on the -x side of the part, 40 mm from its centre.
    const test::Scene scene = filtered(full, [&](const Eigen::Vector3d& p) {
      return p.z() > 240.5 || p.x() < truth.translation().x() - 40.0;
    });
    ASSERT_GT(scene.platform_points, 3000u);
    std::vector<Eigen::Vector3d> points = scene.points_base_mm;
    const SupportPlaneCrop crop = cropSupportPlane(points, kViewpoint);
    ASSERT_TRUE(crop.found) << crop.note;
    EXPECT_FALSE(crop.configured);
    EXPECT_GT(crop.normal_base.z(), 0.999);
    EXPECT_NEAR(crop.offset_mm, 240.0, 0.05);
    EXPECT_GE(crop.removed, scene.platform_points);
    EXPECT_LT(crop.removed, scene.platform_points + scene.object_points / 50);
    const PoseMeasurement m = prismMeasurer().measure(scene.points_base_mm, kViewpoint);
    ASSERT_TRUE(m.registered) << m.reason;
    EXPECT_LT(translationErrorMm(m.T_base_object, truth), 0.1);
    EXPECT_LT(rotationErrorDeg(m.T_base_object, truth), 0.05);
  }
}

TEST(SceneSupport, AStripOfSupportBesideTheTopFaceIsTheSupportNotTheTopFace) {
  // The base block's top (z 24, 60 x 40 minus the wedge) is a larger plane than this strip of
  // belt: the strip is still the support, the top face stays.
  const Eigen::Isometry3d truth = test::platformPose(0.0);
  const test::Scene full =
      test::sceneOnPlatform(test::prismTarget(), truth, 40000, 120000, 90, 0.03, 41);
  // A belt 80 mm wide seen behind the part only (the sweep started on the part).
  const test::Scene scene = filtered(full, [&](const Eigen::Vector3d& p) {
    return p.z() > 240.5 || (p.y() > truth.translation().y() + 21.0 &&
                             p.y() < truth.translation().y() + 60.0 &&
                             std::abs(p.x() - truth.translation().x()) < 40.0);
  });
  std::size_t top_before = 0;
  for (const Eigen::Vector3d& p : scene.points_base_mm) top_before += std::abs(p.z() - 264.0) < 0.2;
  ASSERT_LT(scene.platform_points, top_before);
  std::vector<Eigen::Vector3d> points = scene.points_base_mm;
  const SupportPlaneCrop crop = cropSupportPlane(points, kViewpoint);
  ASSERT_TRUE(crop.found) << crop.note;
  EXPECT_NEAR(crop.offset_mm, 240.0, 0.05);
  EXPECT_GE(crop.candidates, 1);
  std::size_t top = 0;
  for (const Eigen::Vector3d& p : points) top += std::abs(p.z() - 264.0) < 0.2;
  EXPECT_EQ(top, top_before);
}

TEST(SceneSupport, ConfiguredPlaneIsUsedAsGiven) {
  const Eigen::Isometry3d truth = test::platformPose(1.1);
  // The object alone (no support seen at all): only the configured plane can be removed.
  const test::Scene scene =
      test::sceneOnPlatform(test::prismTarget(), truth, 30000, 2000, 90, 0.03, 51);
  SupportPlaneOptions options;
  options.plane_given = true;
  options.plane_base = Eigen::Vector4d(0, 0, -2, -480);  // any scale, either sign
  std::vector<Eigen::Vector3d> points = scene.points_base_mm;
  const SupportPlaneCrop crop = cropSupportPlane(points, kViewpoint, options);
  ASSERT_TRUE(crop.found);
  EXPECT_TRUE(crop.configured);
  EXPECT_NEAR(crop.normal_base.z(), 1.0, 1e-12);
  EXPECT_NEAR(crop.offset_mm, 240.0, 1e-9);
  for (const Eigen::Vector3d& p : points) EXPECT_GT(p.z(), 241.5);
  options.plane_base = Eigen::Vector4d(0, 0, 0, 5);
  std::vector<Eigen::Vector3d> again = scene.points_base_mm;
  const SupportPlaneCrop none = cropSupportPlane(again, kViewpoint, options);
  EXPECT_FALSE(none.found);
  EXPECT_NE(none.note.find("normal"), std::string::npos);
  // The measurement with a known support (the production line's learned plane) uses it.
  const PoseMeasurement m = prismMeasurer().measure(scene.points_base_mm, kViewpoint, {}, &crop);
  ASSERT_TRUE(m.registered) << m.reason;
  EXPECT_TRUE(m.support.configured);
  EXPECT_LT(translationErrorMm(m.T_base_object, truth), 0.1);
}

TEST(SceneClutter, ClampsAndANeighbourDoNotSinkTheRightPose) {
  const registration::TriangleMesh clamp = registration::test::makeBox(14, 20, 14);
  const registration::TriangleMesh neighbour = registration::test::makeCylinder(20, 40);
  for (int k = 0; k < 3; ++k) {
    const Eigen::Isometry3d truth = test::platformPose(0.3 + 2.1 * k);
    test::Scene scene = test::sceneOnPlatform(test::prismTarget(), truth, 30000, 30000, 110, 0.03,
                                              61 + static_cast<std::uint64_t>(k));
    // Clamps touching the base block's +x and -x walls, the cylinder 10 mm past the part.
    for (const auto& [offset, n] :
         {std::pair{Eigen::Vector3d(37, 0, 0), 4000}, std::pair{Eigen::Vector3d(-37, 5, 0), 4000},
          std::pair{Eigen::Vector3d(0, 66, 0), 9000}}) {
      const auto& mesh = n > 5000 ? neighbour : clamp;
      for (const Eigen::Vector3d& p : clutter(mesh, beside(truth, offset), n, 70 + k)) {
        scene.points_base_mm.push_back(p);
      }
    }
    const PoseMeasurement m = prismMeasurer().measure(scene.points_base_mm, kViewpoint);
    ASSERT_TRUE(m.registered) << k << ": " << m.reason;
    std::printf("[ clutter ] %d: fitness %.3f, coverage %.3f, error %.4f mm / %.4f deg\n", k,
                m.icp.fitness, m.coverage.share(), translationErrorMm(m.T_base_object, truth),
                rotationErrorDeg(m.T_base_object, truth));
    EXPECT_LT(translationErrorMm(m.T_base_object, truth), 0.1);
    EXPECT_LT(rotationErrorDeg(m.T_base_object, truth), 0.05);
    EXPECT_GT(m.coverage.share(), 0.95);
  }
}

TEST(SceneClutter, NothingButClutterIsRefused) {
  const registration::TriangleMesh blocks[] = {registration::test::makeBox(14, 20, 14),
                                               registration::test::makeBox(30, 20, 24),
                                               registration::test::makeCylinder(20, 40)};
  for (int k = 0; k < 4; ++k) {
    const Eigen::Isometry3d at = test::platformPose(0.7 * k);
    test::Scene scene =
        test::sceneOnPlatform(blocks[0], at, 3000, 30000, 110, 0.03, 81 + static_cast<std::uint64_t>(k));
    for (const auto& [offset, i] : {std::pair{Eigen::Vector3d(30, 0, 0), 1},
                                    std::pair{Eigen::Vector3d(-10, 50, 0), 2}}) {
      for (const Eigen::Vector3d& p : clutter(blocks[i], beside(at, offset), 8000, 90 + k)) {
        scene.points_base_mm.push_back(p);
      }
    }
    const PoseMeasurement m = prismMeasurer().measure(scene.points_base_mm, kViewpoint);
    EXPECT_FALSE(m.registered) << k << ": registered with fitness " << m.icp.fitness
                               << ", coverage " << m.coverage.share();
    EXPECT_FALSE(m.reason.empty());
  }
}

TEST(ScenePartial, PartCutByTheSweepStillRegisters) {
  for (int k = 0; k < 3; ++k) {
    const Eigen::Isometry3d truth = test::platformPose(0.9 + 1.7 * k);
    const test::Scene full = test::sceneOnPlatform(test::prismTarget(), truth, 40000, 40000, 90,
                                                   0.03, 101 + static_cast<std::uint64_t>(k));
    // The sweep started 10 mm before the part's centre: nothing seen before that.
    const test::Scene scene = filtered(
        full, [&](const Eigen::Vector3d& p) { return p.y() > truth.translation().y() - 10.0; });
    const PoseMeasurement m = prismMeasurer().measure(scene.points_base_mm, kViewpoint);
    ASSERT_TRUE(m.registered) << k << ": " << m.reason;
    EXPECT_TRUE(m.support.found) << m.support.note;
    EXPECT_LT(translationErrorMm(m.T_base_object, truth), 0.1);
    EXPECT_LT(rotationErrorDeg(m.T_base_object, truth), 0.05);
    EXPECT_GT(m.coverage.share(), 0.95);  // what was not swept is not expected
  }
}

TEST(SceneFitness, IcpFitnessCountsTheModelsRegionOnly) {
  const registration::OrientedCloud model_cloud =
      registration::sampleSurface(test::prismTarget(), {.point_count = 20000, .seed = 3});
  const registration::RegistrationModel model(model_cloud);
  std::vector<Eigen::Vector3d> scan = model_cloud.points_mm;
  const std::size_t on_model = scan.size();
  // As many clutter points far outside the model's box: they are not the model's business.
  for (std::size_t i = 0; i < on_model; ++i) {
    scan.push_back(model_cloud.points_mm[i] + Eigen::Vector3d(200, 0, 0));
  }
  const registration::IcpResult r =
      registration::alignScanToModel(model, scan, Eigen::Isometry3d::Identity());
  ASSERT_TRUE(r.registered) << r.reason;
  EXPECT_EQ(r.region_count, static_cast<int>(on_model));
  EXPECT_GT(r.fitness, 0.999);
}

TEST(SceneFitness, CoverageTellsTheRightPoseFromOneOverOtherSurfaces) {
  const Eigen::Isometry3d truth = test::platformPose(0.5);
  const test::Scene scene =
      test::sceneOnPlatform(test::prismTarget(), truth, 40000, 40000, 90, 0.03, 111);
  const registration::ViewFootprint footprint(scene.points_base_mm, kViewpoint, 2.0);
  std::vector<Eigen::Vector3d> object(scene.points_base_mm.begin(),
                                      scene.points_base_mm.begin() +
                                          static_cast<std::ptrdiff_t>(scene.object_points));
  const registration::RegistrationModel& model = prismMeasurer().model();
  const registration::ViewCoverage right =
      registration::viewCoverage(model, truth.inverse(), object, footprint);
  EXPECT_GT(right.expected, 1000);
  EXPECT_GT(right.share(), 0.98);
  // Shifted by 30 mm across the platform: half the model hangs over the (seen) platform.
  Eigen::Isometry3d shifted = truth;
  shifted.translation() += Eigen::Vector3d(30, 0, 0);
  EXPECT_LT(registration::viewCoverage(model, shifted.inverse(), object, footprint).share(), 0.7);
  // Outside the footprint (beyond what was swept), nothing is expected.
  shifted.translation() += Eigen::Vector3d(500, 0, 0);
  EXPECT_EQ(registration::viewCoverage(model, shifted.inverse(), object, footprint).expected, 0);
}

}  // namespace
}  // namespace lscan::apps::scene_test

namespace lscan::apps::scene_test {
namespace {

// A plain block has 4 equally good poses: the measurer detects that from the model, registers
// it (no ambiguity among the equivalent poses) and reports the canonical one, which matches the
// truth up to the symmetry; with the symmetry ignored the same scan is refused as ambiguous.
TEST(SceneSymmetry, PlainBlockIsMeasuredUpToItsSymmetry) {
  const registration::TriangleMesh block = registration::test::makeBox(70, 45, 30);
  const PoseMeasurer measurer(block, "block.stl");
  ASSERT_EQ(measurer.symmetry().order(), 4);
  PoseMeasurementOptions ignore;
  ignore.symmetry = SymmetrySource::kNone;
  const PoseMeasurer plain(block, "block.stl", ignore);
  EXPECT_TRUE(plain.symmetry().none());
  for (int k = 0; k < 2; ++k) {
    const Eigen::Isometry3d truth = test::platformPose(0.3 + 1.7 * k);
    const test::Scene scene = test::sceneOnPlatform(block, truth, 30000, 30000, 90, 0.03,
                                                    61 + static_cast<std::uint64_t>(k));
    const PoseMeasurement m = measurer.measure(scene.points_base_mm, kViewpoint);
    ASSERT_TRUE(m.registered) << m.reason;
    EXPECT_EQ(m.symmetry.name(), "discrete");
    const registration::SymmetricDifference d = registration::differenceUpToSymmetry(
        m.symmetry, m.T_base_object, truth, Eigen::Vector3d::Zero());
    // Not a wrong pose (1 mm / 0.5 deg): a plain block's turn about the vertical rests on its
    // side walls, seen at grazing angles in this synthetic view (0.28 and 0.47 deg here).
    EXPECT_LT(d.translation_mm, 0.5);
    EXPECT_LT(d.rotation_rad / kDeg, 0.5);
    // The canonical pose: no equivalent one has a rotation nearer the identity.
    for (const Eigen::Isometry3d& S : m.symmetry.S_model_model) {
      EXPECT_LE((m.T_base_object * S).linear().trace(), m.T_base_object.linear().trace() + 1e-9);
    }
    const PoseMeasurement refused = plain.measure(scene.points_base_mm, kViewpoint);
    EXPECT_FALSE(refused.registered);
    EXPECT_NE(refused.reason.find("ambiguous"), std::string::npos) << refused.reason;
  }
}

}  // namespace
}  // namespace lscan::apps::scene_test
