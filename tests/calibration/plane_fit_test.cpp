// Laser-plane fit (paper III-C): TLS + RANSAC on known planes, the paper's eq. (12)-(14) least
// squares as the baseline, degenerate inputs, the covariance against Monte Carlo, and the
// stripe-pixel -> board-plane back-projection (eqs. 8-10 with distortion) as a round trip.
#include "calib/plane_fit.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <random>
#include <string>
#include <vector>

#include "support/paper_rig.hpp"

namespace lscan::calib {
namespace {

/// A laser plane as in the paper's set-up: tilted ~30 deg to the optical axis, d = 150 mm.
LaserPlane truePlane() {
  return {Eigen::Vector3d(0.0, -0.5, 0.8660254037844386).normalized(), 150.0};
}

/// Points on `plane` (in-plane spread ~100 mm around the point closest to the camera axis).
std::vector<Eigen::Vector3d> pointsOnPlane(const LaserPlane& plane, int n, std::uint64_t seed,
                                           double noise_mm = 0.0) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(-50.0, 50.0);
  std::normal_distribution<double> g(0.0, 1.0);
  const Eigen::Vector3d& nrm = plane.normal_cam;
  const Eigen::Vector3d e0 = nrm.unitOrthogonal();
  const Eigen::Vector3d e1 = nrm.cross(e0);
  // A point of the plane on the optical axis (z axis): t * n_z = d.
  const Eigen::Vector3d origin(0.0, 0.0, plane.distance_mm / nrm.z());
  std::vector<Eigen::Vector3d> pts;
  for (int i = 0; i < n; ++i)
    pts.push_back(origin + uni(rng) * e0 + uni(rng) * e1 + noise_mm * g(rng) * nrm);
  return pts;
}

double normalAngle(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

TEST(PlaneFit, ExactPointsToRounding) {
  const LaserPlane truth = truePlane();
  const std::vector<Eigen::Vector3d> pts = pointsOnPlane(truth, 200, 1);
  for (bool ransac : {false, true}) {
    PlaneFitOptions o;
    o.use_ransac = ransac;
    const std::optional<PlaneFit> fit = fitLaserPlane(pts, o);
    ASSERT_TRUE(fit.has_value());
    EXPECT_LT(normalAngle(fit->plane.normal_cam, truth.normal_cam), 1e-12);
    EXPECT_NEAR(fit->plane.distance_mm, truth.distance_mm, 1e-12 * truth.distance_mm);
    EXPECT_NEAR(fit->plane.normal_cam.norm(), 1.0, 1e-15);
    EXPECT_GE(fit->plane.distance_mm, 0.0);
    EXPECT_LT(fit->rms_mm, 1e-12);
    EXPECT_EQ(fit->inliers, 200);
    EXPECT_NEAR(fit->tangent_cam.col(0).cross(fit->tangent_cam.col(1)).dot(fit->plane.normal_cam),
                1.0, 1e-12);
  }
}

TEST(PlaneFit, RansacRejectsThirtyPercentOutliers) {
  const LaserPlane truth = truePlane();
  std::vector<Eigen::Vector3d> pts = pointsOnPlane(truth, 700, 2, 0.02);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  const Eigen::Vector3d centre(0.0, 0.0, truth.distance_mm / truth.normal_cam.z());
  while (pts.size() < 1000) {  // 300 outliers, 1 to 20 mm off the plane
    const Eigen::Vector3d p = centre + Eigen::Vector3d(60 * uni(rng), 60 * uni(rng), 60 * uni(rng));
    if (std::abs(signedDistanceMm(truth, p)) > 1.0) pts.push_back(p);
  }
  PlaneFitOptions o;
  o.inlier_threshold_mm = 0.1;  // 5 sigma of the 0.02 mm noise
  const std::optional<PlaneFit> fit = fitLaserPlane(pts, o);
  ASSERT_TRUE(fit.has_value());
  EXPECT_LT(normalAngle(fit->plane.normal_cam, truth.normal_cam), 2e-4);
  EXPECT_NEAR(fit->plane.distance_mm, truth.distance_mm, 0.01);
  EXPECT_NEAR(fit->rms_mm, 0.02, 0.003);
  for (std::size_t i = 700; i < pts.size(); ++i) EXPECT_EQ(fit->inlier_mask[i], 0) << i;
  EXPECT_GE(fit->inliers, 695);
  EXPECT_LE(fit->inliers, 700);

  // Without RANSAC the outliers pull the plane away, and the same seed gives the same fit.
  PlaneFitOptions plain = o;
  plain.use_ransac = false;
  const std::optional<PlaneFit> naive = fitLaserPlane(pts, plain);
  ASSERT_TRUE(naive.has_value());
  EXPECT_GT(normalAngle(naive->plane.normal_cam, truth.normal_cam), 1e-2);
  const std::optional<PlaneFit> again = fitLaserPlane(pts, o);
  ASSERT_TRUE(again.has_value());
  EXPECT_EQ(again->plane.normal_cam, fit->plane.normal_cam);
  EXPECT_EQ(again->inlier_mask, fit->inlier_mask);
}

TEST(PlaneFit, PaperLeastSquaresMatchesTlsWithoutNoise) {
  const LaserPlane truth = truePlane();
  const std::vector<Eigen::Vector3d> pts = pointsOnPlane(truth, 100, 4);
  const std::optional<PaperPlane> paper = fitPaperPlane(pts);
  ASSERT_TRUE(paper.has_value());
  const std::optional<PaperPlane> expected = paperFormFromPlane(truth);
  ASSERT_TRUE(expected.has_value());
  EXPECT_NEAR(paper->l1, expected->l1, 1e-9);
  EXPECT_NEAR(paper->l2, expected->l2, 1e-9);
  EXPECT_NEAR(paper->l3_mm, expected->l3_mm, 1e-9);
  const std::optional<PlaneFit> tls = fitLaserPlane(pts);
  ASSERT_TRUE(tls.has_value());
  const LaserPlane from_paper = planeFromPaperForm(*paper);
  EXPECT_LT(normalAngle(from_paper.normal_cam, tls->plane.normal_cam), 1e-10);
  EXPECT_NEAR(from_paper.distance_mm, tls->plane.distance_mm, 1e-9);
}

TEST(PlaneFit, DegenerateInputs) {
  std::string why;
  const std::vector<Eigen::Vector3d> two = {{0, 0, 100}, {1, 0, 100}};
  EXPECT_FALSE(fitLaserPlane(two, {}, &why).has_value());
  EXPECT_NE(why.find("at least 3"), std::string::npos) << why;
  EXPECT_FALSE(fitLaserPlane({}, {}, &why).has_value());
  EXPECT_FALSE(fitPaperPlane(two, &why).has_value());

  std::vector<Eigen::Vector3d> line;
  for (int i = 0; i < 50; ++i) line.emplace_back(1.0 + i, 2.0 - 0.5 * i, 200.0 + 0.25 * i);
  EXPECT_FALSE(fitLaserPlane(line, {}, &why).has_value());
  EXPECT_NE(why.find("collinear"), std::string::npos) << why;
  EXPECT_FALSE(fitPaperPlane(line, &why).has_value());
  EXPECT_NE(why.find("rank"), std::string::npos) << why;

  // A plane containing the optical axis direction: fine for TLS, not representable by eq. (11).
  std::vector<Eigen::Vector3d> vertical;
  for (int i = 0; i < 50; ++i) vertical.emplace_back(20.0, -30.0 + i, 100.0 + 3.0 * (i % 7));
  EXPECT_TRUE(fitLaserPlane(vertical).has_value());
  EXPECT_FALSE(fitPaperPlane(vertical).has_value());

  std::vector<Eigen::Vector3d> with_nan = pointsOnPlane(truePlane(), 10, 5);
  with_nan[3].x() = std::nan("");
  EXPECT_FALSE(fitLaserPlane(with_nan, {}, &why).has_value());
  EXPECT_NE(why.find("finite"), std::string::npos) << why;

  // All outliers: no plane holds half of the points.
  std::mt19937_64 rng(6);
  std::uniform_real_distribution<double> uni(-100.0, 100.0);
  std::vector<Eigen::Vector3d> cloud;
  for (int i = 0; i < 200; ++i) cloud.emplace_back(uni(rng), uni(rng), 300.0 + uni(rng));
  EXPECT_FALSE(fitLaserPlane(cloud, {}, &why).has_value());
  EXPECT_NE(why.find("within"), std::string::npos) << why;
}

/// Stripe lines: the laser plane cut by board planes with the given normals (camera frame).
void stripeLines(const LaserPlane& laser, const std::vector<Eigen::Vector3d>& board_normals,
                 std::vector<Eigen::Vector3d>& pts, std::vector<int>& ids) {
  for (std::size_t v = 0; v < board_normals.size(); ++v) {
    // Board plane through a point of the laser plane at depth 250 + 20 v.
    const Eigen::Vector3d p0(0.0, 0.0, 250.0 + 20.0 * v);
    const Eigen::Vector3d q0 = p0 - laser.normal_cam * signedDistanceMm(laser, p0);
    const Eigen::Vector3d dir = laser.normal_cam.cross(board_normals[v]).normalized();
    for (int k = -20; k <= 20; ++k) {
      pts.push_back(q0 + 2.0 * k * dir);
      ids.push_back(static_cast<int>(v));
    }
  }
}

TEST(PlaneFit, NeedsTwoNonParallelBoards) {
  const LaserPlane laser = truePlane();
  const Eigen::Vector3d n0 = Eigen::Vector3d(0.1, 0.2, 1.0).normalized();
  std::string why;
  {  // Three views, boards all parallel (translated only): refused.
    std::vector<Eigen::Vector3d> pts;
    std::vector<int> ids;
    const std::vector<Eigen::Vector3d> normals = {n0, n0, n0};
    stripeLines(laser, normals, pts, ids);
    EXPECT_FALSE(fitLaserPlane(pts, ids, normals, {}, &why).has_value());
    EXPECT_NE(why.find("tilted"), std::string::npos) << why;
  }
  {  // One view: a single line -> collinear.
    std::vector<Eigen::Vector3d> pts;
    std::vector<int> ids;
    const std::vector<Eigen::Vector3d> normals = {n0};
    stripeLines(laser, normals, pts, ids);
    EXPECT_FALSE(fitLaserPlane(pts, ids, normals, {}, &why).has_value());
  }
  {  // A second board tilted by 20 deg: accepted, exact.
    std::vector<Eigen::Vector3d> pts;
    std::vector<int> ids;
    const Eigen::Vector3d n1 = Eigen::AngleAxisd(0.35, Eigen::Vector3d::UnitX()) * n0;
    const std::vector<Eigen::Vector3d> normals = {n0, n0, n1};
    stripeLines(laser, normals, pts, ids);
    const std::optional<PlaneFit> fit = fitLaserPlane(pts, ids, normals, {}, &why);
    ASSERT_TRUE(fit.has_value()) << why;
    EXPECT_LT(normalAngle(fit->plane.normal_cam, laser.normal_cam), 1e-12);
    EXPECT_NEAR(fit->plane.distance_mm, laser.distance_mm, 1e-10);
  }
}

TEST(PlaneFit, CovarianceMatchesMonteCarlo) {
  const LaserPlane truth = truePlane();
  const double sigma = 0.05;
  const int trials = 400;
  PlaneFitOptions o;
  o.use_ransac = false;
  const std::optional<PlaneFit> reference = fitLaserPlane(pointsOnPlane(truth, 100, 7, sigma), o);
  ASSERT_TRUE(reference.has_value());
  // Every trial uses the same in-plane positions (seed 7 for positions, fresh noise).
  const std::vector<Eigen::Vector3d> base = pointsOnPlane(truth, 100, 7);
  std::mt19937_64 rng(8);
  std::normal_distribution<double> g(0.0, sigma);
  double sum_d = 0.0, sum_d2 = 0.0, sum_tilt2 = 0.0, predicted_d = 0.0, predicted_tilt2 = 0.0;
  for (int t = 0; t < trials; ++t) {
    std::vector<Eigen::Vector3d> pts = base;
    for (Eigen::Vector3d& p : pts) p += g(rng) * truth.normal_cam;
    const std::optional<PlaneFit> fit = fitLaserPlane(pts, o);
    ASSERT_TRUE(fit.has_value());
    const double dd = fit->plane.distance_mm - truth.distance_mm;
    sum_d += dd;
    sum_d2 += dd * dd;
    const double tilt = normalAngle(fit->plane.normal_cam, truth.normal_cam);
    sum_tilt2 += tilt * tilt;
    predicted_d += fit->covariance(2, 2);
    predicted_tilt2 += fit->covariance(0, 0) + fit->covariance(1, 1);
  }
  const double emp_sd_d = std::sqrt(sum_d2 / trials - std::pow(sum_d / trials, 2));
  const double pred_sd_d = std::sqrt(predicted_d / trials);
  const double emp_tilt = std::sqrt(sum_tilt2 / trials);
  const double pred_tilt = std::sqrt(predicted_tilt2 / trials);
  EXPECT_NEAR(emp_sd_d / pred_sd_d, 1.0, 0.12) << emp_sd_d << " vs " << pred_sd_d;
  EXPECT_NEAR(emp_tilt / pred_tilt, 1.0, 0.12) << emp_tilt << " vs " << pred_tilt;
  EXPECT_GT(reference->normal_sigma_rad, 0.0);
  EXPECT_GT(reference->distance_sigma_mm, 0.0);
}

TEST(PointsOnBoardPlane, RoundTripThroughADistortedCamera) {
  const CameraModel cam = test::paperCamera({-0.08, 0.12, 0.0005, -0.0003, 0.01, 0, 0, 0}, 0.0);
  Eigen::Isometry3d T_cam_target = Eigen::Isometry3d::Identity();
  T_cam_target.linear() = (Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitX()) *
                           Eigen::AngleAxisd(-0.2, Eigen::Vector3d::UnitY()) *
                           Eigen::AngleAxisd(0.5, Eigen::Vector3d::UnitZ()))
                              .toRotationMatrix();
  T_cam_target.translation() = Eigen::Vector3d(-40.0, -30.0, 260.0);

  std::vector<cv::Point3d> board;
  std::vector<Eigen::Vector3d> truth_cam;
  for (int r = 0; r <= 8; ++r)
    for (int c = 0; c <= 11; ++c) {
      board.emplace_back(c * 10.0 - 5.0, r * 10.0 - 3.0, 0.0);
      truth_cam.push_back(T_cam_target * Eigen::Vector3d(c * 10.0 - 5.0, r * 10.0 - 3.0, 0.0));
    }
  // Project with OpenCV (independent of lscan's camera model).
  cv::Mat K = (cv::Mat_<double>(3, 3) << cam.fx, 0, cam.cx, 0, cam.fy, cam.cy, 0, 0, 1);
  cv::Mat dist = (cv::Mat_<double>(1, 5) << -0.08, 0.12, 0.0005, -0.0003, 0.01);
  cv::Mat R(3, 3, CV_64F), rvec, tvec(3, 1, CV_64F);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) R.at<double>(i, j) = T_cam_target.linear()(i, j);
    tvec.at<double>(i) = T_cam_target.translation()(i);
  }
  cv::Rodrigues(R, rvec);
  std::vector<cv::Point2d> uv_cv;
  cv::projectPoints(board, rvec, tvec, K, dist, uv_cv);
  std::vector<Eigen::Vector2d> uv;
  for (const cv::Point2d& p : uv_cv) uv.emplace_back(p.x, p.y);

  const BoardPlanePoints out = pointsOnBoardPlane(cam, T_cam_target, uv);
  ASSERT_EQ(out.points_cam_mm.size(), truth_cam.size());
  double worst = 0.0;
  for (std::size_t k = 0; k < out.points_cam_mm.size(); ++k) {
    EXPECT_EQ(out.source_index[k], k);
    worst = std::max(worst, (out.points_cam_mm[k] - truth_cam[k]).norm());
  }
  EXPECT_LT(worst, 1e-9);

  // A board seen from behind (rays meet its plane at z < 0) gives no points.
  Eigen::Isometry3d behind = T_cam_target;
  behind.translation().z() = -260.0;
  EXPECT_TRUE(pointsOnBoardPlane(cam, behind, uv).points_cam_mm.empty());
}

}  // namespace
}  // namespace lscan::calib
