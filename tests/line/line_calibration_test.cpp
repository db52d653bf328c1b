// The limits an on-site calibration must meet before the line starts: each one, on its own,
// stops the line with a sentence naming the figure and the limit.
#include "apps/line/line_calibration.hpp"

#include <gtest/gtest.h>

#include "calib/pose.hpp"

namespace lscan::apps {
namespace {

pipeline::CalibrationStageResult goodResult() {
  pipeline::CalibrationStageResult r;
  for (pipeline::StageStatus* s : {&r.camera_status, &r.hand_eye_status, &r.plane_status}) {
    s->ran = true;
    s->ok = true;
  }
  r.camera.rms_px = 0.9;  // closed form: worse than the refined figures below
  r.plane = calib::PlaneFit{};
  r.plane->rms_mm = 0.9;
  calib::JointRefinementResult j;
  j.converged = true;
  j.has_covariance = true;
  j.feature_rms_px = 0.12;
  j.stripe_rms_mm = 0.02;
  j.sigmas.T_end_cam_translation_mm = Eigen::Vector3d(0.05, 0.07, 0.06);
  j.sigmas.T_end_cam_rotation_rad = Eigen::Vector3d(1e-5, 2e-5, 3e-5);
  r.refined = j;
  return r;
}

bool mentions(const std::vector<std::string>& failures, const std::string& text) {
  for (const std::string& f : failures) {
    if (f.find(text) != std::string::npos) return true;
  }
  return false;
}

TEST(LineCalibration, RefinedFiguresWithinTheLimitsPass) {
  EXPECT_TRUE(calibrationLimitFailures(goodResult(), CalibrationLimits{}).empty());
}

TEST(LineCalibration, EachLimitStopsTheLineOnItsOwn) {
  CalibrationLimits limits;
  limits.max_reprojection_rms_px = 0.1;
  auto f = calibrationLimitFailures(goodResult(), limits);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0], "reprojection RMS 0.12 px > 0.1 px");

  limits = {};
  limits.max_plane_rms_mm = 0.01;
  f = calibrationLimitFailures(goodResult(), limits);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0], "laser plane RMS 0.02 mm > 0.01 mm");

  limits = {};
  limits.max_hand_eye_sigma_mm = 0.06;
  f = calibrationLimitFailures(goodResult(), limits);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0], "hand-eye translation 1-sigma 0.07 mm > 0.06 mm");

  limits = {};
  limits.max_hand_eye_sigma_rad = 2.5e-5;
  f = calibrationLimitFailures(goodResult(), limits);
  ASSERT_EQ(f.size(), 1u);
  EXPECT_TRUE(mentions(f, "hand-eye rotation 1-sigma 0.001719 deg")) << f[0];
}

TEST(LineCalibration, WithoutTheRefinementTheClosedFormFiguresAndNoSigma) {
  pipeline::CalibrationStageResult r = goodResult();
  r.refined->converged = false;
  r.refined->reason = "too few views";
  const auto f = calibrationLimitFailures(r, CalibrationLimits{});
  EXPECT_TRUE(mentions(f, "reprojection RMS 0.9 px > 0.5 px"));
  EXPECT_TRUE(mentions(f, "laser plane RMS 0.9 mm > 0.1 mm"));
  EXPECT_TRUE(mentions(f, "no hand-eye uncertainty"));
  EXPECT_TRUE(mentions(f, "too few views"));
}

TEST(LineCalibration, AStageThatDidNotRunIsAFailure) {
  pipeline::CalibrationStageResult r = goodResult();
  r.plane_status.ok = false;
  r.plane_status.reason = "no laser images";
  const auto f = calibrationLimitFailures(r, CalibrationLimits{});
  ASSERT_EQ(f.size(), 1u);
  EXPECT_EQ(f[0], "laser plane not calibrated: no laser images");
}

}  // namespace
}  // namespace lscan::apps
