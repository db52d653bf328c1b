// The procedures' poses: reachable, the board fully in view, the stripe on the board, and the
// true transforms composing as eq. (2) says. Checked with OpenCV's projection, not the renderer.
#include "sim/procedure.hpp"

#include <gtest/gtest.h>

#include <Eigen/Core>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/eigen.hpp>
#include <vector>

#include "calib/pose.hpp"
#include "sim/scenario.hpp"

namespace lscan::sim {
namespace {

/// OpenCV projection of target-frame points (ignores the 0.005 skew: < 0.002 px here).
std::vector<cv::Point2d> projectCv(const Scenario& s, const Eigen::Isometry3d& T_cam_target,
                                   const std::vector<cv::Point3d>& pts) {
  cv::Mat R, rvec, K, dist;
  cv::eigen2cv(Eigen::Matrix3d(T_cam_target.linear()), R);
  cv::Rodrigues(R, rvec);
  const Eigen::Vector3d t = T_cam_target.translation();
  const cv::Mat tvec = (cv::Mat_<double>(3, 1) << t.x(), t.y(), t.z());
  const auto& m = s.camera.model;
  K = (cv::Mat_<double>(3, 3) << m.fx, 0, m.cx, 0, m.fy, m.cy, 0, 0, 1);
  dist = (cv::Mat_<double>(1, 5) << m.distortion[0], m.distortion[1], m.distortion[2],
          m.distortion[3], m.distortion[4]);
  std::vector<cv::Point2d> uv;
  cv::projectPoints(pts, rvec, tvec, K, dist, uv);
  return uv;
}

TEST(Procedure, CalibrationHasThePapersShape) {
  const Scenario s = defaultScenario();
  const ProcedurePlan plan = planCalibration(s);
  ASSERT_TRUE(plan.valid) << plan.reason;
  ASSERT_EQ(plan.views.size(), 10u);
  int images = 0;
  for (const PlannedView& v : plan.views) images += 1 + (v.laser_image ? 1 : 0);
  EXPECT_EQ(images, 16);
  for (int k = 0; k < 4; ++k) {
    EXPECT_EQ(plan.views[k].target, k);
    EXPECT_FALSE(plan.views[k].laser_image);
    // Pose I for all of step 1.
    EXPECT_LT((plan.views[k].T_base_end.matrix() - plan.views[0].T_base_end.matrix()).norm(),
              1e-12);
  }
  for (int k = 4; k < 10; ++k) {
    EXPECT_EQ(plan.views[k].target, 4);
    EXPECT_TRUE(plan.views[k].laser_image);
  }
  // Step 2: large relative rotations between the robot poses (Tsai & Lenz), 20-60 degrees.
  for (int i = 4; i < 10; ++i) {
    for (int j = i + 1; j < 10; ++j) {
      const Eigen::AngleAxisd rel(plan.views[i].T_base_end.linear().transpose() *
                                  plan.views[j].T_base_end.linear());
      EXPECT_GT(rel.angle(), degToRad(15.0)) << i << " " << j;
    }
  }
}

TEST(Procedure, TruePosesComposeAndComeFromTheJoints) {
  const Scenario s = defaultScenario();
  for (const ProcedurePlan& plan : {planCalibration(s), planVerification(s)}) {
    ASSERT_TRUE(plan.valid);
    for (const PlannedView& v : plan.views) {
      const Eigen::Isometry3d T_base_target = v.T_base_end * s.T_end_cam * v.T_cam_target;
      EXPECT_LT((T_base_target.matrix() - v.T_base_target.matrix()).norm(), 1e-9);
      EXPECT_LT((ur5Forward(Ur5Dh{s.robot.dh_d_mm, s.robot.dh_a_mm}, v.joints).matrix() -
                 v.T_base_end.matrix())
                    .norm(),
                1e-12);
    }
  }
  const ProcedurePlan cal = planCalibration(s);
  for (int k = 5; k < 10; ++k) {  // step 2: one fixed target
    EXPECT_LT((cal.views[k].T_base_target.matrix() - cal.views[4].T_base_target.matrix()).norm(),
              1e-12);
  }
}

TEST(Procedure, BoardFullyInViewAndStripeOnTheBoard) {
  const Scenario s = defaultScenario();
  const ProcedurePlan plan = planCalibration(s);
  ASSERT_TRUE(plan.valid);
  const double sq = s.board.square_mm;
  std::vector<cv::Point3d> outer;  // the squares' outer corners and edge midpoints
  for (int i = 0; i <= 4; ++i) {
    const double x = -sq + i * (s.board.square_cols * sq) / 4,
                 y = -sq + i * (s.board.square_rows * sq) / 4;
    outer.push_back({x, -sq, 0});
    outer.push_back({x, (s.board.square_rows - 1) * sq, 0});
    outer.push_back({-sq, y, 0});
    outer.push_back({(s.board.square_cols - 1) * sq, y, 0});
  }
  for (const PlannedView& v : plan.views) {
    for (const cv::Point2d& p : projectCv(s, v.T_cam_target, outer)) {
      EXPECT_GT(p.x, 10.0) << "view " << v.view;
      EXPECT_GT(p.y, 10.0) << "view " << v.view;
      EXPECT_LT(p.x, s.camera.model.width - 11.0) << "view " << v.view;
      EXPECT_LT(p.y, s.camera.model.height - 11.0) << "view " << v.view;
    }
    if (!v.laser_image) continue;
    // The laser plane meets the board plane in a line; in target coordinates it must cross the
    // inner corners' full width on the squares (not the margin).
    const Eigen::Isometry3d T_target_cam = v.T_cam_target.inverse();
    const Eigen::Vector3d n_t = T_target_cam.linear() * s.laser.plane.normal_cam;
    const double d_t = s.laser.plane.distance_mm + n_t.dot(T_target_cam.translation());
    // n_t . (x, y, 0) = d_t  ->  y = (d_t - n_x x) / n_y
    for (double x : {0.0, (s.board.square_cols - 2) * sq}) {
      const double y = (d_t - n_t.x() * x) / n_t.y();
      EXPECT_GT(y, -sq) << "view " << v.view;
      EXPECT_LT(y, (s.board.square_rows - 1) * sq) << "view " << v.view;
    }
  }
}

TEST(Procedure, TiltedBoardsClearThePlatform) {
  const Scenario s = defaultScenario();
  const ProcedurePlan plan = planCalibration(s);
  ASSERT_TRUE(plan.valid);
  const double sq = s.board.square_mm, m = s.board.margin_mm;
  const double z_platform = s.platform.centre_base_mm.z();
  for (const PlannedView& v : plan.views) {
    for (double x : {-sq - m, (s.board.square_cols - 1) * sq + m}) {
      for (double y : {-sq - m, (s.board.square_rows - 1) * sq + m}) {
        EXPECT_GE((v.T_base_target * Eigen::Vector3d(x, y, 0.0)).z(), z_platform)
            << "view " << v.view;
      }
    }
  }
}

TEST(Procedure, VerificationStripesAre20mmApart) {
  const Scenario s = defaultScenario();
  const ProcedurePlan plan = planVerification(s);
  ASSERT_TRUE(plan.valid) << plan.reason;
  ASSERT_EQ(plan.views.size(), 4u);
  std::vector<double> y_stripe;
  for (const PlannedView& v : plan.views) {
    const Eigen::Isometry3d T_target_cam = v.T_cam_target.inverse();
    const Eigen::Vector3d n_t = T_target_cam.linear() * s.laser.plane.normal_cam;
    const double d_t = s.laser.plane.distance_mm + n_t.dot(T_target_cam.translation());
    y_stripe.push_back((d_t - n_t.x() * 50.0) / n_t.y());
  }
  for (int k = 1; k < 4; ++k) EXPECT_NEAR(y_stripe[k] - y_stripe[k - 1], 20.0, 1e-6);
  // On the squares, crossing every vertical grid line of the inner corners.
  EXPECT_GT(y_stripe.front(), 0.0);
  EXPECT_LT(y_stripe.back(), (s.board.square_rows - 2) * s.board.square_mm);
}

}  // namespace
}  // namespace lscan::sim
