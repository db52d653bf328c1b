// MeasurementWorkspace (the buffers the line keeps across parts): the support-plane crop and the
// pose measurement give the same result with a reserved, reused workspace as without one, and
// once reserved the workspace's buffers are used in place (no reallocation: the memory a
// measurement at a sweep's end touches was mapped before).
#include <gtest/gtest.h>

#include <Eigen/Geometry>
#include <vector>

#include "apps/pose_measurement.hpp"
#include "registration_pose/pose_scene.hpp"

namespace lscan::apps {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;
const Eigen::Vector3d kViewpoint(50, -200, 570);

TEST(MeasurementWorkspace, ReserveMapsEveryBufferOnceAndKeepsIt) {
  MeasurementWorkspace workspace;
  workspace.reserve(5000);
  EXPECT_GE(workspace.points.capacity(), 5000u);
  EXPECT_GE(workspace.signed_mm.capacity(), 5000u);
  EXPECT_GE(workspace.values.capacity(), 5000u);
  EXPECT_TRUE(workspace.points.empty());
  const Eigen::Vector3d* points = workspace.points.data();
  workspace.reserve(3000);  // smaller: nothing happens
  EXPECT_EQ(workspace.points.data(), points);
}

TEST(MeasurementWorkspace, CropWithAReusedWorkspaceIsTheCropWithout) {
  MeasurementWorkspace workspace;
  workspace.reserve(60000);
  const double* signed_mm = workspace.signed_mm.data();
  const double* values = workspace.values.data();
  for (int k = 0; k < 2; ++k) {
    const test::Scene scene =
        test::sceneOnPlatform(test::prismTarget(), test::platformPose(0.5 + k), 20000 + 5000 * k,
                              30000, 80, 0.03, static_cast<std::uint64_t>(1 + k));
    std::vector<Eigen::Vector3d> fresh = scene.points_base_mm;
    std::vector<Eigen::Vector3d> reused = scene.points_base_mm;
    const SupportPlaneCrop a = cropSupportPlane(fresh, kViewpoint);
    const SupportPlaneCrop b = cropSupportPlane(reused, kViewpoint, {}, workspace);
    ASSERT_TRUE(a.found) << a.note;
    ASSERT_TRUE(b.found) << b.note;
    EXPECT_EQ(a.normal_base, b.normal_base);
    EXPECT_EQ(a.offset_mm, b.offset_mm);
    EXPECT_EQ(a.removed, b.removed);
    EXPECT_EQ(fresh, reused);
    EXPECT_EQ(workspace.signed_mm.data(), signed_mm) << "scene " << k;
    EXPECT_EQ(workspace.values.data(), values) << "scene " << k;
  }
}

TEST(MeasurementWorkspace, MeasureWithAReusedWorkspaceIsTheMeasureWithout) {
  const PoseMeasurer measurer(test::prismTarget(), "models/prism.stl");
  MeasurementWorkspace workspace;
  workspace.reserve(100000);
  const Eigen::Vector3d* points = workspace.points.data();
  for (int k = 0; k < 2; ++k) {
    const Eigen::Isometry3d truth = test::platformPose((30.0 + 100.0 * k) * kDeg);
    const test::Scene scene = test::sceneOnPlatform(test::prismTarget(), truth, 40000, 40000, 80,
                                                    0.03, static_cast<std::uint64_t>(20 + k));
    const PoseMeasurement a = measurer.measure(scene.points_base_mm, kViewpoint);
    const PoseMeasurement b = measurer.measure(scene.points_base_mm, workspace, kViewpoint);
    ASSERT_TRUE(a.registered) << a.reason;
    ASSERT_TRUE(b.registered) << b.reason;
    EXPECT_TRUE(a.T_base_object.isApprox(b.T_base_object, 1e-9));
    EXPECT_EQ(a.points_used, b.points_used);
    EXPECT_NEAR((b.T_base_object.translation() - truth.translation()).norm(), 0.0, 0.5);
    // From a guess (ICP only), as the line's end of sweep after an early registration.
    Eigen::Isometry3d guess = truth;
    guess.translation() += Eigen::Vector3d(1.0, -0.5, 0.3);
    const PoseMeasurement c = measurer.measure(scene.points_base_mm, kViewpoint, guess);
    const PoseMeasurement d = measurer.measure(scene.points_base_mm, workspace, kViewpoint, guess);
    ASSERT_TRUE(c.registered) << c.reason;
    EXPECT_TRUE(c.T_base_object.isApprox(d.T_base_object, 1e-9));
    EXPECT_FALSE(d.global);
    EXPECT_EQ(workspace.points.data(), points) << "scene " << k;  // used in place
  }
}

}  // namespace
}  // namespace lscan::apps
