// Triangulation: points on known planes, projected through a distorted camera, come back to
// themselves; each rejection reason is produced by the geometry it names.
#include "calib/triangulation.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "support/paper_rig.hpp"

namespace lscan::calib {
namespace {

constexpr double kDegToRad = 3.14159265358979323846 / 180.0;

using test::paperCamera;

bool insideImage(const CameraModel& camera, const Eigen::Vector2d& uv) {
  return uv.x() >= -0.5 && uv.y() >= -0.5 && uv.x() <= camera.width - 0.5 &&
         uv.y() <= camera.height - 0.5;
}

/// Projects points on `plane` through the camera, keeps those inside the image and triangulates
/// them back; fails on an error above tol_mm. Returns the number of points in view.
int roundTrip(const CameraModel& camera, const LaserPlane& plane,
              const std::vector<Eigen::Vector3d>& points_cam_mm, double tol_mm) {
  int in_view = 0;
  double max_error_mm = 0.0;
  for (const Eigen::Vector3d& p : points_cam_mm) {
    EXPECT_NEAR(signedDistanceMm(plane, p), 0.0, 1e-10);
    const std::optional<Eigen::Vector2d> uv = project(camera, p);
    if (!uv || !insideImage(camera, *uv)) continue;
    ++in_view;
    const Triangulated t = triangulatePixel(camera, plane, *uv);
    EXPECT_EQ(t.status, TriangulationStatus::kOk) << p.transpose();
    if (t.status != TriangulationStatus::kOk) continue;
    max_error_mm = std::max(max_error_mm, (t.p_cam_mm - p).norm());
  }
  char text[32];
  std::snprintf(text, sizeof(text), "%.3g", max_error_mm);
  ::testing::Test::RecordProperty("max_error_mm", text);  // in --gtest_output=xml
  EXPECT_LT(max_error_mm, tol_mm);
  return in_view;
}

TEST(Triangulation, PaperPlaneRoundTrip) {
  const CameraModel camera = paperCamera();
  // Eq. (19): z = 0.020 x + 5.269 y + 167.335.
  const LaserPlane plane = planeFromPaperForm({0.020, 5.269, 167.335});
  std::vector<Eigen::Vector3d> points;
  for (double z = 120.0; z <= 1500.0; z += 20.0) {
    for (int i = -12; i <= 12; ++i) {
      const double x = i * 0.02 * z;
      points.emplace_back(x, (z - 0.020 * x - 167.335) / 5.269, z);
    }
  }
  EXPECT_GT(roundTrip(camera, plane, points, 1e-9), 1000);
}

TEST(Triangulation, PlaneParallelToTheOpticalAxisRoundTrip) {
  // y = 30 mm: n = (0, 1, 0), d = 30; the paper's form cannot express it.
  const CameraModel camera = paperCamera();
  const LaserPlane plane{Eigen::Vector3d(0, 1, 0), 30.0};
  ASSERT_FALSE(paperFormFromPlane(plane).has_value());
  std::vector<Eigen::Vector3d> points;
  // Beyond z = 30 / tan(1 deg) = 1719 mm (less off-axis) rays graze the plane (1 deg limit).
  for (double z = 150.0; z <= 1200.0; z += 15.0) {
    for (int i = -12; i <= 12; ++i) points.emplace_back(i * 0.02 * z, 30.0, z);
  }
  EXPECT_GT(roundTrip(camera, plane, points, 1e-9), 1000);
}

TEST(Triangulation, IntersectionIsScaleInvariantInTheRay) {
  const LaserPlane plane = planeFromPaperForm({0.020, 5.269, 167.335});
  const Eigen::Vector3d ray(0.1, -0.05, 1.0);
  const Triangulated a = intersectRayWithPlane(ray, plane);
  const Triangulated b = intersectRayWithPlane(-3.0 * ray, plane);
  ASSERT_EQ(a.status, TriangulationStatus::kOk);
  ASSERT_EQ(b.status, TriangulationStatus::kOk);
  EXPECT_LT((a.p_cam_mm - b.p_cam_mm).norm(), 1e-12);
  EXPECT_NEAR(signedDistanceMm(plane, a.p_cam_mm), 0.0, 1e-12);
  EXPECT_LT(a.p_cam_mm.normalized().cross(ray.normalized()).norm(), 1e-15);
}

TEST(Triangulation, GrazingRays) {
  const LaserPlane plane{Eigen::Vector3d(0, 1, 0), 30.0};
  // In the plane's direction (parallel): never meets it.
  EXPECT_EQ(intersectRayWithPlane(Eigen::Vector3d(1, 0, 1), plane).status,
            TriangulationStatus::kGrazing);
  TriangulationOptions no_angle;
  no_angle.min_ray_plane_angle_rad = 0.0;
  EXPECT_EQ(intersectRayWithPlane(Eigen::Vector3d(1, 0, 1), plane, no_angle).status,
            TriangulationStatus::kGrazing);
  // 0.5 deg to the plane (default limit 1 deg) -> grazing; 2 deg -> a point (far but in range).
  const auto rayAtAngle = [](double angle_rad) {
    return Eigen::Vector3d(0, std::sin(angle_rad), std::cos(angle_rad));
  };
  EXPECT_EQ(intersectRayWithPlane(rayAtAngle(0.5 * kDegToRad), plane).status,
            TriangulationStatus::kGrazing);
  EXPECT_EQ(intersectRayWithPlane(rayAtAngle(0.5 * kDegToRad), plane, no_angle).status,
            TriangulationStatus::kOk);
  const Triangulated steep = intersectRayWithPlane(rayAtAngle(2.0 * kDegToRad), plane);
  ASSERT_EQ(steep.status, TriangulationStatus::kOk);
  EXPECT_NEAR(steep.p_cam_mm.y(), 30.0, 1e-12);
  EXPECT_NEAR(steep.p_cam_mm.z(), 30.0 / std::tan(2.0 * kDegToRad), 1e-9);
  // A zero or non-finite ray is degenerate.
  EXPECT_EQ(intersectRayWithPlane(Eigen::Vector3d::Zero(), plane).status,
            TriangulationStatus::kGrazing);
  EXPECT_EQ(
      intersectRayWithPlane(Eigen::Vector3d(0, std::numeric_limits<double>::quiet_NaN(), 1), plane)
          .status,
      TriangulationStatus::kGrazing);
}

TEST(Triangulation, PlaneThroughTheCameraCentreIsRejected) {
  const std::optional<LaserPlane> plane = makeLaserPlane(Eigen::Vector3d(0, -1, 0.2), 0.0);
  ASSERT_TRUE(plane.has_value());
  const CameraModel camera = paperCamera();
  for (int v = 0; v < camera.height; v += 128) {
    for (int u = 0; u < camera.width; u += 128) {
      EXPECT_EQ(triangulatePixel(camera, *plane, Eigen::Vector2d(u, v)).status,
                TriangulationStatus::kGrazing);
    }
  }
}

TEST(Triangulation, BehindCameraAndTooFar) {
  // Plane x = 50: a ray going left meets it behind the camera.
  const LaserPlane wall{Eigen::Vector3d(1, 0, 0), 50.0};
  const Triangulated behind = intersectRayWithPlane(Eigen::Vector3d(-1, 0, 1), wall);
  EXPECT_EQ(behind.status, TriangulationStatus::kBehindCamera);
  EXPECT_EQ(intersectRayWithPlane(Eigen::Vector3d(1, 0, 1), wall).status, TriangulationStatus::kOk);
  // z = 0.5 mm in front: below min_depth_mm = 1.
  const LaserPlane near_plane{Eigen::Vector3d(0, 0, 1), 0.5};
  EXPECT_EQ(intersectRayWithPlane(Eigen::Vector3d(0.1, 0, 1), near_plane).status,
            TriangulationStatus::kBehindCamera);
  TriangulationOptions close;
  close.min_depth_mm = 0.25;
  EXPECT_EQ(intersectRayWithPlane(Eigen::Vector3d(0.1, 0, 1), near_plane, close).status,
            TriangulationStatus::kOk);
  // z = 20 m: beyond max_depth_mm = 10 m; in range once the limit is raised.
  const LaserPlane far_plane{Eigen::Vector3d(0, 0, 1), 20000.0};
  EXPECT_EQ(intersectRayWithPlane(Eigen::Vector3d(0.1, 0, 1), far_plane).status,
            TriangulationStatus::kTooFar);
  TriangulationOptions deep;
  deep.max_depth_mm = 30000.0;
  const Triangulated ok = intersectRayWithPlane(Eigen::Vector3d(0.1, 0, 1), far_plane, deep);
  ASSERT_EQ(ok.status, TriangulationStatus::kOk);
  EXPECT_NEAR(ok.p_cam_mm.z(), 20000.0, 1e-9);
}

TEST(Triangulation, UndistortFailureIsReported) {
  CameraModel camera = paperCamera();
  camera.distortion = {-0.3, 0, 0, 0, 0, 0, 0, 0};
  const LaserPlane plane{Eigen::Vector3d(0, 0, 1), 100.0};
  // xd ~ (1.2, 0): beyond the fold of the strong barrel lens (0.70).
  const Triangulated t =
      triangulatePixel(camera, plane, Eigen::Vector2d(camera.cx + 1.2 * camera.fx, camera.cy));
  EXPECT_EQ(t.status, TriangulationStatus::kUndistortFailed);
}

TEST(Triangulation, StatusNames) {
  EXPECT_EQ(toString(TriangulationStatus::kOk), "ok");
  EXPECT_EQ(toString(TriangulationStatus::kUndistortFailed), "undistort_failed");
  EXPECT_EQ(toString(TriangulationStatus::kGrazing), "grazing");
  EXPECT_EQ(toString(TriangulationStatus::kBehindCamera), "behind_camera");
  EXPECT_EQ(toString(TriangulationStatus::kTooFar), "too_far");
  for (int i = 0; i < kTriangulationStatusCount; ++i) {
    EXPECT_NE(toString(static_cast<TriangulationStatus>(i)), "unknown");
  }
}

}  // namespace
}  // namespace lscan::calib
