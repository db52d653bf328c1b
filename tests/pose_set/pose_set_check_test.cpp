// The pose-set check: the twin's paper poses (Fig. 3) pass; all rotations about one axis and tiny
// rotations are flagged, and the suggested extra pose really improves the conditioning (and makes
// the hand-eye solver recover the true T_end_cam where it could not before).
#include "calib/pose_set_check.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "calib/hand_eye.hpp"
#include "calib/pose.hpp"
#include "sim/procedure.hpp"
#include "sim/scenario.hpp"

namespace lscan::calib {
namespace {

// The twin's 11 x 8 inner-corner board of 10 mm squares: centre of the corner grid.
const Eigen::Vector3d kBoardCentre(50.0, 35.0, 0.0);

struct PoseSet {
  std::vector<HandEyeView> views;
  Eigen::Isometry3d T_end_cam;
};

/// The step-2 views of the twin's calibration procedure (target 4, 6 poses), exact.
PoseSet paperPoses() {
  const sim::Scenario scenario = sim::defaultScenario();
  const sim::ProcedurePlan plan = sim::planCalibration(scenario);
  EXPECT_TRUE(plan.valid) << plan.reason;
  PoseSet set{{}, scenario.T_end_cam};
  for (const sim::PlannedView& v : plan.views) {
    if (v.target == 4) set.views.push_back({v.T_base_end, v.T_cam_target, v.target});
  }
  return set;
}

/// Poses made from the first paper pose by rotating the flange about the board centre, about the
/// given end-frame axes by the given angles; T_cam_target follows from the fixed board.
PoseSet rotatedAboutBoard(const std::vector<std::pair<Eigen::Vector3d, double>>& motions) {
  const PoseSet paper = paperPoses();
  const HandEyeView& ref = paper.views.front();
  const Eigen::Isometry3d& X = paper.T_end_cam;
  const Eigen::Isometry3d T_base_target = ref.T_base_end * X * ref.T_cam_target;
  const Eigen::Vector3d pivot = X * (ref.T_cam_target * kBoardCentre);
  PoseSet set{{}, X};
  for (const auto& [axis, angle] : motions) {
    Eigen::Isometry3d M = Eigen::Isometry3d::Identity();
    M.linear() = Eigen::AngleAxisd(angle, axis.normalized()).toRotationMatrix();
    M.translation() = pivot - M.linear() * pivot;
    const Eigen::Isometry3d T_base_end = ref.T_base_end * M;
    set.views.push_back({T_base_end, (T_base_end * X).inverse() * T_base_target, ref.target});
  }
  return set;
}

PoseSetInput inputOf(const PoseSet& set) {
  PoseSetInput in;
  in.views = set.views;
  in.T_end_cam = set.T_end_cam;
  in.board_centre_target_mm = kBoardCentre;
  return in;
}

bool anyWarningContains(const PoseSetCheck& c, const std::string& text) {
  for (const std::string& w : c.warnings)
    if (w.find(text) != std::string::npos) return true;
  return false;
}

TEST(HandEyeConditioning, InformationOfOnePairIsTheClosedForm) {
  // One pair rotating by theta about a: H = 2 (1 - cos theta) (I - a a^T).
  const Eigen::Vector3d a = Eigen::Vector3d(1.0, -2.0, 0.5).normalized();
  const double theta = degToRad(30.0);
  PoseSet set = rotatedAboutBoard({{a, 0.0}, {a, theta}});
  const HandEyeConditioning c = handEyeConditioning(set.views);
  ASSERT_EQ(c.pairs_used, 1);
  const double l = 2.0 * (1.0 - std::cos(theta));
  EXPECT_NEAR(c.information_eigenvalues(0), 0.0, 1e-12);
  EXPECT_NEAR(c.information_eigenvalues(1), l, 1e-12);
  EXPECT_NEAR(c.information_eigenvalues(2), l, 1e-12);
  EXPECT_FALSE(std::isfinite(c.information_condition));
  EXPECT_NEAR(std::abs(c.weakest_direction_end.dot(a)), 1.0, 1e-9);
}

TEST(PoseSetCheck, PaperPosesPass) {
  const PoseSet paper = paperPoses();
  ASSERT_EQ(paper.views.size(), 6u);
  PoseSetInput in = inputOf(paper);
  for (int i = 0; i <= 100; ++i) in.stripe_depths_mm.push_back(300.0 + 0.6 * i);  // 60 mm span
  const PoseSetCheck c = checkPoseSet(in);
  EXPECT_EQ(c.posed_views, 6);
  EXPECT_EQ(c.placements, 1);
  EXPECT_EQ(c.pairs.size(), 15u);
  EXPECT_EQ(c.conditioning.pairs_used, 10);  // the paper's 10 best of 15 pairs
  int used = 0;
  for (const PosePair& p : c.pairs) used += p.used ? 1 : 0;
  EXPECT_EQ(used, 10);
  // docs/twin.md: every pair differs by more than 15 deg.
  EXPECT_GT(c.min_rotation_rad, degToRad(15.0));
  EXPECT_LT(c.conditioning.information_condition, 25.0);
  EXPECT_GT(c.conditioning.axis_spread_rad, degToRad(15.0));
  EXPECT_FALSE(c.hand_eye_weak) << (c.warnings.empty() ? "" : c.warnings.front());
  EXPECT_FALSE(c.depth_weak);
  EXPECT_TRUE(c.warnings.empty());
  EXPECT_FALSE(c.suggestion.has_value());
  EXPECT_NEAR(c.depth_span_mm, 60.0, 1e-9);
  // The axis spread and Tsai condition are the solver's own.
  const HandEyeResult he = calibrateHandEye(paper.views);
  ASSERT_TRUE(he.valid) << he.reason;
  EXPECT_DOUBLE_EQ(c.conditioning.axis_spread_rad, he.axis_spread_rad);
  EXPECT_DOUBLE_EQ(c.conditioning.tsai_rotation_condition, he.rotation_system_condition);
}

TEST(PoseSetCheck, RotationsAboutOneAxisAreFlaggedAndTheSuggestionFixesThem) {
  // Five poses all rotating about one end-frame axis (the camera's optical axis, so the board
  // stays in view): rotation about that axis is unobservable.
  const PoseSet paper = paperPoses();
  const Eigen::Vector3d axis = paper.T_end_cam.linear().col(2);
  const PoseSet bad = rotatedAboutBoard({{axis, 0.0},
                                         {axis, degToRad(20.0)},
                                         {axis, degToRad(40.0)},
                                         {axis, degToRad(-20.0)},
                                         {axis, degToRad(-35.0)}});
  const HandEyeResult before = calibrateHandEye(bad.views);
  EXPECT_FALSE(before.valid);  // the solver refuses: parallel axes
  const PoseSetCheck c = checkPoseSet(inputOf(bad));
  EXPECT_TRUE(c.hand_eye_weak);
  EXPECT_TRUE(anyWarningContains(c, "information condition infinite")) << c.warnings.front();
  EXPECT_TRUE(anyWarningContains(c, "spread only"));
  EXPECT_NEAR(std::abs(c.conditioning.weakest_direction_end.dot(axis)), 1.0, 1e-6);
  ASSERT_TRUE(c.suggestion.has_value());
  const SuggestedPose& s = *c.suggestion;
  // The suggested rotation is perpendicular to the one axis used so far.
  EXPECT_LT(std::abs(s.rotation_axis_end.dot(axis)), 1e-6);
  EXPECT_TRUE(std::isfinite(s.after.information_condition));
  EXPECT_LT(s.after.information_condition, 25.0);
  EXPECT_GT(s.after.information_eigenvalues(0), 0.05);
  EXPECT_LE(s.view_tilt_rad, degToRad(45.0));
  // The board centre stays where the camera saw it in the reference view.
  const Eigen::Vector3d c_ref = bad.views[s.reference_view].T_cam_target * kBoardCentre;
  EXPECT_LT((s.T_cam_target * kBoardCentre - c_ref).norm(), 1e-9);
  // With the suggested pose added (its board pose as the camera would see it), the solver
  // succeeds and recovers the true hand-eye transform.
  std::vector<HandEyeView> fixed = bad.views;
  fixed.push_back({s.T_base_end, s.T_cam_target, bad.views.front().target});
  const HandEyeResult after = calibrateHandEye(fixed);
  ASSERT_TRUE(after.valid) << after.reason;
  const PoseDifference d = poseDifference(after.T_end_cam, bad.T_end_cam);
  EXPECT_LT(d.rotation_rad, 1e-9);
  EXPECT_LT(d.translation_mm, 1e-6);
  // The check of the fixed set agrees with the predicted conditioning.
  PoseSetInput fixed_in = inputOf(bad);
  fixed_in.views = fixed;
  const PoseSetCheck again = checkPoseSet(fixed_in);
  EXPECT_DOUBLE_EQ(again.conditioning.information_condition, s.after.information_condition);
}

TEST(PoseSetCheck, TinyRotationsAreFlaggedAndTheSuggestionImprovesTheCondition) {
  // Rotations of 6-8 deg, about two axes only.
  const PoseSet paper = paperPoses();
  const Eigen::Vector3d x = paper.T_end_cam.linear().col(0), y = paper.T_end_cam.linear().col(1);
  const PoseSet tiny = rotatedAboutBoard({{x, 0.0},
                                          {x, degToRad(7.0)},
                                          {y, degToRad(6.0)},
                                          {x, degToRad(-4.0)},
                                          {y, degToRad(-3.0)}});
  const PoseSetCheck c = checkPoseSet(inputOf(tiny));
  EXPECT_TRUE(c.hand_eye_weak);
  EXPECT_LT(c.max_rotation_rad, degToRad(15.0));
  EXPECT_TRUE(anyWarningContains(c, "largest flange rotation")) << c.warnings.front();
  // The condition number is fine here (relative rotations between x- and y-rotated poses excite
  // all directions); what is wrong is the size: every eigenvalue of H is small.
  EXPECT_LT(c.conditioning.information_condition, 25.0);
  ASSERT_TRUE(c.suggestion.has_value());
  const SuggestedPose& s = *c.suggestion;
  EXPECT_GT(s.after.information_eigenvalues(0), 2.0 * c.conditioning.information_eigenvalues(0));
  EXPECT_GE(std::abs(s.rotation_rad), degToRad(15.0) - 1e-12);
  // The suggestion rotates about the axis the set excites least (the optical axis here).
  EXPECT_GT(std::abs(s.rotation_axis_end.dot(paper.T_end_cam.linear().col(2))), 0.9);
  // Re-checked with the pose added, the set has no "tiny rotations" finding any more.
  PoseSetInput fixed = inputOf(tiny);
  fixed.views.push_back({s.T_base_end, s.T_cam_target, tiny.views.front().target});
  const PoseSetCheck again = checkPoseSet(fixed);
  EXPECT_FALSE(anyWarningContains(again, "largest flange rotation"));
  EXPECT_DOUBLE_EQ(again.conditioning.information_eigenvalues(0), s.after.information_eigenvalues(0));
}

TEST(PoseSetCheck, TooFewPosesAndNoTransformGiveWarningsButNoPose) {
  const PoseSet paper = paperPoses();
  PoseSetInput in = inputOf(paper);
  in.views.resize(2);
  in.T_end_cam.reset();  // without T_end_cam no pose can be suggested
  const PoseSetCheck c = checkPoseSet(in);
  EXPECT_TRUE(anyWarningContains(c, "at least 3 are needed"));
  EXPECT_FALSE(c.suggestion.has_value());
  const PoseSetCheck empty = checkPoseSet(PoseSetInput{});
  EXPECT_EQ(empty.posed_views, 0);
  EXPECT_TRUE(empty.pairs.empty());
  EXPECT_FALSE(empty.suggestion.has_value());
}

TEST(PoseSetCheck, ShallowDepthCoverageIsFlagged) {
  PoseSetInput in = inputOf(paperPoses());
  in.stripe_depths_mm = {300.0, 301.5, 304.0, NAN, 302.0};
  const PoseSetCheck c = checkPoseSet(in);
  EXPECT_EQ(c.depth_points, 4);
  EXPECT_NEAR(c.depth_span_mm, 4.0, 1e-12);
  EXPECT_TRUE(c.depth_weak);
  EXPECT_FALSE(c.hand_eye_weak);
  EXPECT_TRUE(anyWarningContains(c, "span only 4.0 mm"));
  EXPECT_FALSE(c.suggestion.has_value());  // no pose fixes depth coverage by rotation
}

TEST(PoseSetCheck, ConditionTracksTheHandEyeErrorUnderNoise) {
  // Same noise on the board poses: the weakly conditioned set gives a larger T_end_cam error.
  std::mt19937 rng(11);
  std::normal_distribution<double> noise(0.0, 1.0);
  auto perturbed = [&](std::vector<HandEyeView> views) {
    for (HandEyeView& v : views) {
      const Eigen::Vector3d w(noise(rng), noise(rng), noise(rng));
      v.T_cam_target.linear() = rotationFromVector(degToRad(0.02) * w) * v.T_cam_target.linear();
      v.T_cam_target.translation() += 0.05 * Eigen::Vector3d(noise(rng), noise(rng), noise(rng));
    }
    return views;
  };
  const PoseSet paper = paperPoses();
  const Eigen::Vector3d x = paper.T_end_cam.linear().col(0), y = paper.T_end_cam.linear().col(1);
  const PoseSet weak = rotatedAboutBoard({{x, 0.0},
                                          {x, degToRad(7.0)},
                                          {y, degToRad(7.0)},
                                          {x, degToRad(-6.0)},
                                          {y, degToRad(-6.0)},
                                          {(x + y).normalized(), degToRad(6.0)}});
  const double cond_paper = handEyeConditioning(paper.views).information_eigenvalues(0);
  const double cond_weak = handEyeConditioning(weak.views).information_eigenvalues(0);
  ASSERT_GT(cond_paper, 10.0 * cond_weak);
  double err_paper = 0.0, err_weak = 0.0;
  for (int trial = 0; trial < 20; ++trial) {
    const HandEyeResult a = calibrateHandEye(perturbed(paper.views));
    const HandEyeResult b = calibrateHandEye(perturbed(weak.views));
    ASSERT_TRUE(a.valid && b.valid) << a.reason << b.reason;
    err_paper += poseDifference(a.T_end_cam, paper.T_end_cam).translation_mm;
    err_weak += poseDifference(b.T_end_cam, weak.T_end_cam).translation_mm;
  }
  EXPECT_GT(err_weak, 3.0 * err_paper);
}

}  // namespace
}  // namespace lscan::calib
