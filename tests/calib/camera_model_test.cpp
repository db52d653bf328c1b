// CameraModel: projection cross-checked against OpenCV, distort/undistort and project/unproject
// round trips over the paper's camera (eq. 18), the analytic Jacobian against central differences,
// and the RayTable against exact unprojection.
#include "calib/camera_model.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include <Eigen/Geometry>
#include <Eigen/LU>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>

#include "support/paper_rig.hpp"

namespace lscan::calib {
namespace {

using test::paperCamera;

struct NamedLens {
  std::string name;
  std::array<double, 8> distortion;
  DistortionModel model;
};

/// The lenses every round trip runs over.
std::vector<NamedLens> lenses() {
  using DM = DistortionModel;
  return {
      {"none", {}, DM::kRadialTangential5},
      {"twin", {-0.08, 0.12, 0.0005, -0.0003, 0.0, 0, 0, 0}, DM::kRadialTangential5},
      {"strong_barrel", {-0.3, 0, 0, 0, 0, 0, 0, 0}, DM::kRadialTangential5},
      {"rational", {0.4, -0.25, 0.0008, -0.0006, 0.05, 0.5, -0.2, 0.04}, DM::kRational8},
  };
}

/// Records a measured maximum in the test's XML output (--gtest_output=xml), e.g. for reports.
void RecordMax(const std::string& name, double value) {
  char text[32];
  std::snprintf(text, sizeof(text), "%.3g", value);
  ::testing::Test::RecordProperty(name, text);
}

cv::Mat cvK(const CameraModel& camera) {
  return (cv::Mat_<double>(3, 3) << camera.fx, camera.skew, camera.cx, 0, camera.fy, camera.cy, 0,
          0, 1);
}

cv::Mat cvDistortion(const CameraModel& camera) {
  cv::Mat d(1, camera.distortionCount(), CV_64F);
  for (int i = 0; i < camera.distortionCount(); ++i) d.at<double>(i) = camera.distortion[i];
  return d;
}

/// Normalised undistorted coordinates of a grid of pixels covering the image (and its border).
std::vector<Eigen::Vector2d> normalizedGrid(const CameraModel& camera, int steps) {
  std::vector<Eigen::Vector2d> grid;
  for (int j = 0; j <= steps; ++j) {
    for (int i = 0; i <= steps; ++i) {
      const Eigen::Vector2d uv(-0.5 + (camera.width) * i / double(steps),
                               -0.5 + (camera.height) * j / double(steps));
      grid.push_back(normalizedFromPixel(camera, uv));
    }
  }
  return grid;
}

TEST(CameraModel, KAndValidity) {
  const CameraModel camera = paperCamera({});
  const Eigen::Matrix3d K = camera.K();
  EXPECT_EQ(K(0, 0), 2545.694);
  EXPECT_EQ(K(0, 1), 0.005);
  EXPECT_EQ(K(0, 2), 637.162);
  EXPECT_EQ(K(1, 1), 2545.396);
  EXPECT_EQ(K(1, 2), 509.826);
  EXPECT_EQ(K(1, 0), 0.0);
  EXPECT_EQ(K(2, 2), 1.0);
  EXPECT_TRUE(camera.isValid());
  EXPECT_EQ(camera.distortionCount(), 5);
  EXPECT_EQ(paperCamera({}, 0, DistortionModel::kRational8).distortionCount(), 8);

  CameraModel bad = camera;
  bad.fx = 0;
  EXPECT_FALSE(bad.isValid());
  bad = camera;
  bad.cy = std::numeric_limits<double>::quiet_NaN();
  EXPECT_FALSE(bad.isValid());
  bad = camera;
  bad.width = 0;
  EXPECT_FALSE(bad.isValid());
  bad = camera;
  bad.distortion[6] = 0.1;  // k5 with the 5-coefficient model
  EXPECT_FALSE(bad.isValid());
  bad.distortion_model = DistortionModel::kRational8;
  EXPECT_TRUE(bad.isValid());
  bad.distortion[0] = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(bad.isValid());
}

TEST(CameraModel, ProjectMatchesOpenCvProjectPoints) {
  for (const NamedLens& lens : lenses()) {
    SCOPED_TRACE(lens.name);
    const CameraModel camera = paperCamera(lens.distortion, 0.0, lens.model);
    std::vector<cv::Point3d> cv_points;
    std::vector<Eigen::Vector3d> points;
    for (double z : {50.0, 250.0, 1200.0}) {
      for (int j = -6; j <= 6; ++j) {
        for (int i = -6; i <= 6; ++i) {
          // Covers the field (|x| <= 0.3) and a bit beyond.
          const Eigen::Vector3d p(0.05 * i * z, 0.04 * j * z + 1.0, z);
          points.push_back(p);
          cv_points.emplace_back(p.x(), p.y(), p.z());
        }
      }
    }
    std::vector<cv::Point2d> cv_uv;
    cv::projectPoints(cv_points, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), cvK(camera),
                      cvDistortion(camera), cv_uv);
    std::vector<Eigen::Vector2d> uv(points.size());
    std::vector<unsigned char> valid(points.size());
    projectPoints(camera, points, uv, valid);
    double max_error_px = 0.0;
    for (std::size_t i = 0; i < points.size(); ++i) {
      ASSERT_TRUE(valid[i]);
      const std::optional<Eigen::Vector2d> single = project(camera, points[i]);
      ASSERT_TRUE(single.has_value());
      EXPECT_EQ(*single, uv[i]);
      max_error_px =
          std::max(max_error_px, (uv[i] - Eigen::Vector2d(cv_uv[i].x, cv_uv[i].y)).norm());
    }
    RecordMax("max_error_px_" + lens.name, max_error_px);
    EXPECT_LT(max_error_px, 1e-9);
  }
}

TEST(CameraModel, SkewFollowsTheHeaderFormula) {
  // u = fx xd + skew yd + cx, v = fy yd + cy; OpenCV (skew-free) gives the skew-free u.
  for (const NamedLens& lens : lenses()) {
    SCOPED_TRACE(lens.name);
    const CameraModel skewed = paperCamera(lens.distortion, 3.5, lens.model);
    CameraModel plain = skewed;
    plain.skew = 0.0;
    for (double x : {-0.3, -0.1, 0.0, 0.17, 0.28}) {
      for (double y : {-0.22, 0.0, 0.09, 0.2}) {
        const Eigen::Vector3d p(x * 400.0, y * 400.0, 400.0);
        std::vector<cv::Point2d> cv_uv;
        cv::projectPoints(std::vector<cv::Point3d>{{p.x(), p.y(), p.z()}}, cv::Vec3d(0, 0, 0),
                          cv::Vec3d(0, 0, 0), cvK(plain), cvDistortion(plain), cv_uv);
        const double yd = (cv_uv[0].y - plain.cy) / plain.fy;
        const Eigen::Vector2d expected(cv_uv[0].x + skewed.skew * yd, cv_uv[0].y);
        const std::optional<Eigen::Vector2d> uv = project(skewed, p);
        ASSERT_TRUE(uv.has_value());
        EXPECT_LT((*uv - expected).norm(), 1e-9);
        // And K^-1 undoes K with skew.
        const Eigen::Vector2d xd = distortNormalized(skewed, Eigen::Vector2d(x, y));
        EXPECT_LT((normalizedFromPixel(skewed, pixelFromNormalized(skewed, xd)) - xd).norm(),
                  1e-15);
        const Eigen::Vector3d K_xd = skewed.K() * Eigen::Vector3d(xd.x(), xd.y(), 1.0);
        EXPECT_LT((pixelFromNormalized(skewed, xd) - K_xd.head<2>()).norm(), 1e-9);
      }
    }
  }
}

TEST(CameraModel, ProjectRejectsPointsBehindTheCamera) {
  const CameraModel camera = paperCamera(lenses()[1].distortion);
  EXPECT_FALSE(project(camera, Eigen::Vector3d(1, 2, 0)).has_value());
  EXPECT_FALSE(project(camera, Eigen::Vector3d(1, 2, -5)).has_value());
  EXPECT_FALSE(
      project(camera, Eigen::Vector3d(1, 2, std::numeric_limits<double>::quiet_NaN())).has_value());
  const std::vector<Eigen::Vector3d> points{{0, 0, 100}, {0, 0, -100}, {10, 0, 0}};
  std::vector<Eigen::Vector2d> uv(points.size());
  std::vector<unsigned char> valid(points.size(), 7);
  projectPoints(camera, points, uv, valid);
  EXPECT_EQ(valid, (std::vector<unsigned char>{1, 0, 0}));
  EXPECT_LT((uv[0] - Eigen::Vector2d(camera.cx, camera.cy)).norm(), 1e-12);
}

TEST(CameraModel, DistortionJacobianMatchesCentralDifferences) {
  for (const NamedLens& lens : lenses()) {
    SCOPED_TRACE(lens.name);
    const CameraModel camera = paperCamera(lens.distortion, 0.005, lens.model);
    for (const Eigen::Vector2d& xy : normalizedGrid(camera, 6)) {
      const Eigen::Matrix2d J = distortNormalizedJacobian(camera, xy);
      const double h = 1e-6;
      Eigen::Matrix2d numeric;
      for (int c = 0; c < 2; ++c) {
        const Eigen::Vector2d step = Eigen::Vector2d::Unit(c) * h;
        numeric.col(c) =
            (distortNormalized(camera, xy + step) - distortNormalized(camera, xy - step)) / (2 * h);
      }
      EXPECT_LT((J - numeric).cwiseAbs().maxCoeff(), 1e-8) << xy.transpose();
    }
  }
}

TEST(CameraModel, UndistortInvertsDistortOverTheImage) {
  for (const NamedLens& lens : lenses()) {
    SCOPED_TRACE(lens.name);
    const CameraModel camera = paperCamera(lens.distortion, 0.005, lens.model);
    double max_error = 0.0;
    for (const Eigen::Vector2d& xy : normalizedGrid(camera, 40)) {
      const std::optional<Eigen::Vector2d> back =
          undistortNormalized(camera, distortNormalized(camera, xy));
      ASSERT_TRUE(back.has_value()) << xy.transpose();
      max_error = std::max(max_error, (*back - xy).cwiseAbs().maxCoeff());
    }
    RecordMax("max_error_" + lens.name, max_error);
    EXPECT_LT(max_error, 1e-12);
  }
}

TEST(CameraModel, UnprojectRayIsParallelToTheProjectedPoint) {
  for (const NamedLens& lens : lenses()) {
    SCOPED_TRACE(lens.name);
    const CameraModel camera = paperCamera(lens.distortion, 0.005, lens.model);
    double max_angle_rad = 0.0;
    int count = 0;
    for (int v = 0; v < camera.height; v += 64) {
      for (int u = 0; u < camera.width; u += 64) {
        const std::optional<Eigen::Vector3d> ray = unprojectRay(camera, Eigen::Vector2d(u, v));
        ASSERT_TRUE(ray.has_value());
        EXPECT_EQ(ray->z(), 1.0);
        for (double z : {30.0, 300.0, 3000.0}) {
          const Eigen::Vector3d p = *ray * z;
          const std::optional<Eigen::Vector2d> uv = project(camera, p);
          ASSERT_TRUE(uv.has_value());
          EXPECT_LT((*uv - Eigen::Vector2d(u, v)).norm(), 1e-9);
          const std::optional<Eigen::Vector3d> back = unprojectRay(camera, *uv);
          ASSERT_TRUE(back.has_value());
          max_angle_rad = std::max(max_angle_rad, std::atan2(back->cross(p).norm(), back->dot(p)));
          ++count;
        }
      }
    }
    EXPECT_GT(count, 900);
    RecordMax("max_angle_rad_" + lens.name, max_angle_rad);
    EXPECT_LT(max_angle_rad, 1e-12);
  }
}

TEST(CameraModel, UndistortMatchesOpenCvUndistortPoints) {
  for (const NamedLens& lens : lenses()) {
    SCOPED_TRACE(lens.name);
    const CameraModel camera = paperCamera(lens.distortion, 0.0, lens.model);  // OpenCV: no skew
    std::vector<cv::Point2d> pixels;
    for (int v = 0; v <= camera.height; v += 32) {
      for (int u = 0; u <= camera.width; u += 32) pixels.emplace_back(u - 0.5, v - 0.5);
    }
    std::vector<cv::Point2d> cv_xy;
    // OpenCV's fixed-point iteration, run long enough to converge.
    cv::undistortPoints(
        pixels, cv_xy, cvK(camera), cvDistortion(camera), cv::noArray(), cv::noArray(),
        cv::TermCriteria(cv::TermCriteria::COUNT | cv::TermCriteria::EPS, 500, 1e-13));
    double max_error_px = 0.0;
    for (std::size_t i = 0; i < pixels.size(); ++i) {
      const std::optional<Eigen::Vector3d> ray =
          unprojectRay(camera, Eigen::Vector2d(pixels[i].x, pixels[i].y));
      ASSERT_TRUE(ray.has_value());
      max_error_px = std::max(max_error_px, std::abs(ray->x() - cv_xy[i].x) * camera.fx);
      max_error_px = std::max(max_error_px, std::abs(ray->y() - cv_xy[i].y) * camera.fy);
    }
    RecordMax("max_error_px_" + lens.name, max_error_px);
    EXPECT_LT(max_error_px, 1e-9);  // measured 4.3e-13 px at worst
  }
}

TEST(CameraModel, UndistortFailsCleanlyOutsideTheField) {
  // k1 = -0.3: r (1 - 0.3 r^2) peaks at r = 1/sqrt(0.9), rd = 0.7027; no inverse beyond.
  const CameraModel camera = paperCamera(lenses()[2].distortion);
  for (const Eigen::Vector2d& xd :
       {Eigen::Vector2d(0.75, 0.0), Eigen::Vector2d(1.0, 0.0), Eigen::Vector2d(0.6, -0.6),
        Eigen::Vector2d(-3.0, 2.0), Eigen::Vector2d(40.0, 1.0)}) {
    EXPECT_FALSE(undistortNormalized(camera, xd).has_value()) << xd.transpose();
  }
  // Just inside the fold it still inverts, to the branch on the lens's side.
  const std::optional<Eigen::Vector2d> inside =
      undistortNormalized(camera, Eigen::Vector2d(0.70, 0.0));
  ASSERT_TRUE(inside.has_value());
  EXPECT_LT(inside->norm(), 1.0 / std::sqrt(0.9));
  EXPECT_LT((distortNormalized(camera, *inside) - Eigen::Vector2d(0.70, 0.0)).norm(), 1e-14);

  // A lens that folds and then rises again: r - 0.3 r^3 + 0.02 r^5 has a maximum at r = 1.14 and a
  // minimum at r = 2.77. Far points have a preimage on the third branch (with det J > 0); it is
  // rejected, not returned as a ray.
  CameraModel folding = camera;
  folding.distortion = {-0.3, 0.02, 0, 0, 0, 0, 0, 0};
  const Eigen::Vector2d beyond(3.95, 0.3);
  EXPECT_GT(distortNormalizedJacobian(folding, beyond).determinant(), 0.0);
  EXPECT_FALSE(undistortNormalized(folding, distortNormalized(folding, beyond)).has_value());
  const Eigen::Vector2d within(0.5, 0.1);
  const std::optional<Eigen::Vector2d> recovered =
      undistortNormalized(folding, distortNormalized(folding, within));
  ASSERT_TRUE(recovered.has_value());
  EXPECT_LT((*recovered - within).norm(), 1e-15);

  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  EXPECT_FALSE(undistortNormalized(camera, Eigen::Vector2d(nan, 0.0)).has_value());
  EXPECT_FALSE(undistortNormalized(camera, Eigen::Vector2d(0.1, inf)).has_value());
  EXPECT_FALSE(unprojectRay(camera, Eigen::Vector2d(nan, 10.0)).has_value());
  // A point far off the image of the paper's camera: pixel -> xd ~ (1.2, 0).
  EXPECT_FALSE(unprojectRay(camera, Eigen::Vector2d(637.162 + 1.2 * 2545.694, 509.826)));
}

TEST(RayTable, MatchesUnprojectAndInterpolatesWithinTolerance) {
  const CameraModel camera = paperCamera(lenses()[1].distortion);  // the twin's lens
  const RayTable table(camera);
  ASSERT_EQ(table.width(), 1280);
  ASSERT_EQ(table.height(), 1024);
  ASSERT_EQ(table.data().size(), 2u * 1280u * 1024u);
  EXPECT_TRUE(table.complete());
  for (int v = 0; v < camera.height; v += 7) {
    for (int u = 0; u < camera.width; u += 5) {
      const std::optional<Eigen::Vector3d> ray = unprojectRay(camera, Eigen::Vector2d(u, v));
      ASSERT_TRUE(ray.has_value());
      ASSERT_EQ(table.at(u, v), ray->head<2>()) << u << " " << v;  // bit-identical
    }
  }
  // Bilinear interpolation error at random sub-pixel positions, including the borders.
  // Measured max error 2.42e-9 (normalised units, 6.2e-6 px) over these samples and over 200000
  // others; 1.84e-9 inside the central half of the image. Bilinear interpolation cannot reach
  // 1e-9 for this lens: its error is h^2/8 times the second derivative of the undistortion,
  // ~6 k1 x / fx^2 = 1.9e-8 at the image's edge (h = 1 px).
  std::mt19937 rng(42);
  std::uniform_real_distribution<double> du(0.0, camera.width - 1.0);
  std::uniform_real_distribution<double> dv(0.0, camera.height - 1.0);
  double max_error = 0.0;
  std::vector<Eigen::Vector2d> samples{
      {0, 0}, {1279, 1023}, {1279, 0}, {0, 1023}, {1278.5, 1022.5}};
  for (int i = 0; i < 20000; ++i) samples.emplace_back(du(rng), dv(rng));
  for (const Eigen::Vector2d& uv : samples) {
    const std::optional<Eigen::Vector3d> ray = unprojectRay(camera, uv);
    ASSERT_TRUE(ray.has_value());
    max_error = std::max(max_error, (table.interpolate(uv.x(), uv.y()) - ray->head<2>()).norm());
  }
  RecordMax("interpolation_max_error", max_error);
  EXPECT_LT(max_error, 3e-9);
}

TEST(RayTable, IncompleteWhenPixelsLieBeyondTheLensField) {
  // A wide-angle camera with the strong barrel lens: corners at rd ~ 1.3, beyond the fold (0.70).
  CameraModel camera = paperCamera(lenses()[2].distortion, 0.0);
  camera.width = 200;
  camera.height = 160;
  camera.fx = camera.fy = 78.0;
  camera.cx = 99.5;
  camera.cy = 79.5;
  const RayTable table(camera);
  EXPECT_FALSE(table.complete());
  EXPECT_TRUE(std::isnan(table.at(0, 0).x()));
  EXPECT_TRUE(std::isnan(table.at(199, 159).y()));
  const std::optional<Eigen::Vector3d> centre = unprojectRay(camera, Eigen::Vector2d(100, 80));
  ASSERT_TRUE(centre.has_value());
  EXPECT_EQ(table.at(100, 80), centre->head<2>());
}

}  // namespace
}  // namespace lscan::calib
