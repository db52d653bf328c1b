// Profile triangulation through the ray table against calib::triangulatePixel (exact
// undistortion), and the move to the base frame.
#include "pipeline/triangulate_profile.hpp"

#include <gtest/gtest.h>

#include <array>
#include <cmath>
#include <cstring>
#include <iostream>
#include <random>

#include "calib/triangulation.hpp"

namespace lscan::pipeline {
namespace {

calib::CameraModel testCamera() {
  calib::CameraModel c;
  c.width = 640;  // a 1280 x 1024 sensor binned 2x2 (keeps the table fast to build in Debug)
  c.height = 512;
  c.fx = 1200.0;
  c.fy = 1199.0;
  c.cx = 320.6;
  c.cy = 254.9;
  c.skew = 0.4;
  c.distortion = {-0.12, 0.09, 4e-4, -3e-4, -0.02, 0.0, 0.0, 0.0};
  return c;
}

// One table for all tests (building it undistorts every pixel).
const calib::RayTable& testRays() {
  static const calib::RayTable rays(testCamera());
  return rays;
}

// The paper's rig: z = 0.020 x + 5.269 y + 167.335 (mm).
calib::LaserPlane paperPlane() { return calib::planeFromPaperForm({0.020, 5.269, 167.335}); }

TEST(TriangulateProfile, MatchesExactTriangulationOfEachPixel) {
  const calib::CameraModel camera = testCamera();
  const calib::RayTable& rays = testRays();
  ASSERT_TRUE(rays.complete());
  const calib::LaserPlane plane = paperPlane();

  StripeProfile profile;
  profile.reset(ScanAxis::kPerColumn, camera.width, 1);
  std::mt19937 rng(3);
  std::uniform_real_distribution<double> row(0.0, camera.height - 1.0);
  std::array<int, calib::kTriangulationStatusCount> expected{};
  for (int u = 0; u < camera.width; ++u) {
    if (u % 7 == 3) continue;           // some columns without a point
    profile.position_px[u] = row(rng);  // anywhere: some rows miss the plane or graze it
    profile.status[u] = PointStatus::kValid;
    if (u != 5) {
      const auto exact = calib::triangulatePixel(camera, plane, profile.pixel(u));
      ++expected[static_cast<int>(exact.status)];
    }
  }
  profile.position_px[5] = -0.7;  // outside the table: counted, not triangulated
  profile.status[5] = PointStatus::kValid;

  ProfilePoints points;
  points.reserve(profile.line_count);
  const ProfileTriangulationStats stats = triangulateProfile(profile, rays, plane, points);
  EXPECT_EQ(stats.input, profile.validCount());
  EXPECT_EQ(stats.outside_table, 1);
  EXPECT_EQ(stats.by_status, expected);  // the same verdict as exact undistortion, pixel by pixel
  EXPECT_EQ(stats.by_status[0], points.count);
  EXPECT_GT(points.count, 300);
  double worst = 0.0;
  int previous = -1;
  for (int i = 0; i < points.count; ++i) {
    const int u = points.line[i];
    EXPECT_GT(u, previous);  // line order
    previous = u;
    const calib::Triangulated exact = calib::triangulatePixel(camera, plane, profile.pixel(u));
    ASSERT_EQ(exact.status, calib::TriangulationStatus::kOk);
    // The table's bilinear ray error (about (1/f)^2 / 8 times the second derivative of the
    // undistortion, ~1e-8 in normalised units for this f = 1200 px lens) grows with depth and with
    // 1 / sin(ray-plane angle): compare relative to the exact point's range.
    const Eigen::Vector3d& p = exact.p_cam_mm;
    const Eigen::Vector3d ray = p / p.z();
    const double sin_angle = std::abs(plane.normal_cam.dot(ray)) / ray.norm();
    worst = std::max(worst, (points.points_mm[i] - p).norm() / p.norm() * sin_angle);
    EXPECT_LT(std::abs(calib::signedDistanceMm(plane, points.points_mm[i])), 1e-9 * p.norm());
  }
  std::cout << "ray table vs exact: worst |dp| / |p| * sin(angle) = " << worst << "\n";
  EXPECT_LT(worst, 5e-8);  // measured 1.2e-8
}

// Per column the table is read along v only: bit for bit RayTable::interpolate followed by
// calib::intersectRayWithPlane, including the last row and column and integer rows, and the
// grazing verdicts near the angle threshold (decided without a square root when clear).
TEST(TriangulateProfile, PerColumnPathIsBitIdenticalToTheBilinearTable) {
  const calib::CameraModel camera = testCamera();
  const calib::RayTable& rays = testRays();
  const calib::LaserPlane plane = paperPlane();
  StripeProfile profile;
  profile.reset(ScanAxis::kPerColumn, camera.width, 1);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> row(0.0, camera.height - 1.0);
  for (int u = 0; u < camera.width; ++u) {
    const int kind = u % 5;
    profile.position_px[u] = kind == 0 ? camera.height - 1.0           // last row
                             : kind == 1 ? std::floor(row(rng))       // an integer row
                             : kind == 2 ? 0.0                        // first row
                                         : row(rng);
    profile.status[u] = PointStatus::kValid;
  }
  for (double min_angle_deg : {0.0, 10.0, 60.0, 80.0}) {
    SCOPED_TRACE(::testing::Message() << "min angle " << min_angle_deg << " deg");
    calib::TriangulationOptions options;
    options.min_ray_plane_angle_rad = min_angle_deg * M_PI / 180.0;
    ProfilePoints points;
    points.reserve(profile.line_count);
    const ProfileTriangulationStats stats =
        triangulateProfile(profile, rays, plane, points, options);
    std::array<int, calib::kTriangulationStatusCount> expected{};
    int k = 0;
    for (int u = 0; u < camera.width; ++u) {
      const Eigen::Vector2d xy = rays.interpolate(u, profile.position_px[u]);
      const calib::Triangulated t =
          calib::intersectRayWithPlane(Eigen::Vector3d(xy.x(), xy.y(), 1.0), plane, options);
      ++expected[static_cast<int>(t.status)];
      if (t.status != calib::TriangulationStatus::kOk) continue;
      ASSERT_LT(k, points.count);
      EXPECT_EQ(points.line[k], u);
      EXPECT_EQ(points.points_mm[k], t.p_cam_mm) << u;  // bitwise
      ++k;
    }
    EXPECT_EQ(k, points.count);
    EXPECT_EQ(stats.by_status, expected);
    const int grazing = stats.by_status[static_cast<int>(calib::TriangulationStatus::kGrazing)];
    if (min_angle_deg == 0.0) {
      EXPECT_GT(points.count, 300);
    }
    if (min_angle_deg == 80.0) {
      EXPECT_GT(grazing, 0);
    }
  }
}

TEST(TriangulateProfile, PerRowProfilesUseTheSwappedPixel) {
  const calib::CameraModel camera = testCamera();
  const calib::RayTable& rays = testRays();
  const calib::LaserPlane plane = paperPlane();
  StripeProfile profile;
  profile.reset(ScanAxis::kPerRow, camera.height, 1);
  profile.position_px[100] = 333.25;  // column u of row 100
  profile.status[100] = PointStatus::kValid;
  ProfilePoints points;
  points.reserve(profile.line_count);
  triangulateProfile(profile, rays, plane, points);
  ASSERT_EQ(points.count, 1);
  const calib::Triangulated exact =
      calib::triangulatePixel(camera, plane, Eigen::Vector2d(333.25, 100.0));
  EXPECT_LT((points.points_mm[0] - exact.p_cam_mm).norm(), 1e-5);
}

TEST(TriangulateProfile, GrazingRaysAreCountedAndToBaseIsTheRigidMove) {
  const calib::CameraModel camera = testCamera();
  const calib::RayTable& rays = testRays();
  // A plane containing the optical axis direction (x = 0 plane shifted): rays near u = cx graze.
  const calib::LaserPlane plane = *calib::makeLaserPlane(Eigen::Vector3d(1.0, 0.0, 0.0), 10.0);
  StripeProfile profile;
  profile.reset(ScanAxis::kPerColumn, camera.width, 1);
  for (int u : {0, 320, 639}) {
    profile.position_px[u] = 500.0;
    profile.status[u] = PointStatus::kValid;
  }
  ProfilePoints points;
  points.reserve(profile.line_count);
  const ProfileTriangulationStats stats = triangulateProfile(profile, rays, plane, points);
  EXPECT_EQ(stats.input, 3);
  int rejected = 0;
  for (int s = 1; s < calib::kTriangulationStatusCount; ++s) rejected += stats.by_status[s];
  EXPECT_EQ(rejected + points.count, 3);
  EXPECT_GE(stats.by_status[static_cast<int>(calib::TriangulationStatus::kGrazing)] +
                stats.by_status[static_cast<int>(calib::TriangulationStatus::kBehindCamera)],
            2);  // u = 0 (ray with x < 0 meets x = 10 behind) and u = 320 (parallel)

  // toBase: a rigid move of every point.
  const calib::LaserPlane paper = paperPlane();
  profile.reset(ScanAxis::kPerColumn, camera.width, 1);
  for (int u = 0; u < camera.width; u += 10) {
    profile.position_px[u] = 400.0 + 0.05 * u;
    profile.status[u] = PointStatus::kValid;
  }
  triangulateProfile(profile, rays, paper, points);
  const ProfilePoints cam = points;
  Eigen::Isometry3d T_base_cam = Eigen::Isometry3d::Identity();
  T_base_cam.linear() =
      Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, -2, 3).normalized()).toRotationMatrix();
  T_base_cam.translation() = Eigen::Vector3d(400.0, -20.0, 650.0);
  transformPoints(T_base_cam, points);
  ASSERT_EQ(points.count, cam.count);
  for (int i = 0; i < points.count; ++i) {
    EXPECT_LT((T_base_cam.inverse() * points.points_mm[i] - cam.points_mm[i]).norm(), 1e-9);
  }
}

// The fused move to the base frame against triangulateProfile + transformPoints, bit for bit, on
// both scan axes, with several candidates per line, for every SIMD level of the fused path, with
// gates that reject points inside the SIMD groups (their scalar fallback), and the records copied
// from the profile.
TEST(TriangulateProfile, FusedToBaseEqualsTriangulateThenTransformBitForBit) {
  const calib::CameraModel camera = testCamera();
  const calib::RayTable& rays = testRays();
  const calib::LaserPlane plane = paperPlane();
  Eigen::Isometry3d T_base_cam = Eigen::Isometry3d::Identity();
  T_base_cam.linear() =
      Eigen::AngleAxisd(-1.3, Eigen::Vector3d(0.3, 2, -1).normalized()).toRotationMatrix();
  T_base_cam.translation() = Eigen::Vector3d(-412.7, 95.25, 1033.1);
  calib::TriangulationOptions strict;  // rejects about half the points, grazing or too far
  strict.min_ray_plane_angle_rad = 0.25;
  strict.max_depth_mm = 170.0;
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> unit(0.0, 1.0);
  int compared = 0, rejected = 0;
  for (const calib::TriangulationOptions& options : {calib::TriangulationOptions{}, strict}) {
    for (ScanAxis axis : {ScanAxis::kPerColumn, ScanAxis::kPerRow}) {
      for (int slots : {1, 3}) {
        const int lines = axis == ScanAxis::kPerColumn ? camera.width : camera.height;
        const double span = axis == ScanAxis::kPerColumn ? camera.height - 1.0 : camera.width - 1.0;
        StripeProfile profile;
        profile.reset(axis, lines, slots);
        for (int i = 0; i < lines * slots; ++i) {
          profile.position_px[i] = unit(rng) < 0.02 ? -1.5 : span * unit(rng);  // some outside
          profile.width_px[i] = static_cast<float>(2.0 + 5.0 * unit(rng));
          profile.peak_intensity[i] = static_cast<std::uint8_t>(40 + i % 200);
          profile.status[i] = unit(rng) < 0.9 ? PointStatus::kValid : PointStatus::kNoPeak;
        }
        ProfilePoints cam, base;
        cam.reserve(lines);
        base.reserve(lines);
        const ProfileTriangulationStats a = triangulateProfile(profile, rays, plane, cam, options);
        transformPoints(T_base_cam, cam);
        rejected += a.input - a.outside_table - cam.count;
        for (SimdLevel simd : {SimdLevel::kScalar, SimdLevel::kSse2, SimdLevel::kAvx2}) {
          if (!simdLevelSupported(simd)) continue;
          const ProfileTriangulationStats b =
              triangulateProfileToBase(profile, rays, plane, T_base_cam, base, options, simd);
          EXPECT_EQ(a.input, b.input);
          EXPECT_EQ(a.outside_table, b.outside_table);
          EXPECT_EQ(a.by_status, b.by_status);
          EXPECT_GT(a.outside_table, 0);
          ASSERT_EQ(cam.count, base.count);
          ASSERT_GT(cam.count, lines / 8);
          for (int i = 0; i < cam.count; ++i) {
            ASSERT_EQ(std::memcmp(cam.points_mm[i].data(), base.points_mm[i].data(),
                                  3 * sizeof(double)),
                      0)
                << i;
            ASSERT_EQ(cam.line[i], base.line[i]);
            const int slot = profile.index(base.line[i]);
            ASSERT_TRUE(profile.valid(slot));
            ASSERT_EQ(base.intensity[i], profile.peak_intensity[slot]);
            ASSERT_EQ(base.width_px[i], profile.width_px[slot]);
            ++compared;
          }
        }
      }
    }
  }
  EXPECT_GT(compared, 2000);
  EXPECT_GT(rejected, 500);  // the fallback inside SIMD groups was exercised
}

}  // namespace
}  // namespace lscan::pipeline
