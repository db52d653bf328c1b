// Hand-eye (paper III-D): Tsai-Lenz recovers a random true T_end_cam from exact synthetic poses,
// agrees with OpenCV's Tsai on noisy poses, every OpenCV method stays within the noise, and
// degenerate pose sets are refused with a reason.
#include "calib/hand_eye.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <opencv2/calib3d.hpp>
#include <random>
#include <vector>

namespace lscan::calib {
namespace {

Eigen::Isometry3d makePose(const Eigen::Vector3d& t, const Eigen::Vector3d& rotvec) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  if (rotvec.norm() > 0.0)
    T.linear() = Eigen::AngleAxisd(rotvec.norm(), rotvec.normalized()).matrix();
  T.translation() = t;
  return T;
}

double angleBetween(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b) {
  return Eigen::AngleAxisd(a.rotation().transpose() * b.rotation()).angle();
}

Eigen::Vector3d randomUnit(std::mt19937_64& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  return Eigen::Vector3d(g(rng), g(rng), g(rng)).normalized();
}

struct Scene {
  Eigen::Isometry3d T_end_cam;
  Eigen::Isometry3d T_base_target;
  std::vector<HandEyeView> views;
};

/// A random true T_end_cam (rotation up to ~90 deg, offset ~100 mm) and flange poses rotating by
/// 20-35 deg about random axes around a nominal pose above the target; T_cam_target from eq. (16).
Scene makeScene(std::uint64_t seed, int n_poses, const Eigen::Vector3d* single_axis = nullptr) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> uni(-1.0, 1.0);
  Scene s;
  s.T_end_cam = makePose(Eigen::Vector3d(60.0 * uni(rng), 60.0 * uni(rng), 100.0 + 20.0 * uni(rng)),
                         randomUnit(rng) * (0.8 + 0.7 * uni(rng)));
  s.T_base_target = makePose(Eigen::Vector3d(500.0, 100.0, 0.0), Eigen::Vector3d(0.0, 0.0, 0.3));
  const Eigen::Isometry3d T_nominal =
      makePose(Eigen::Vector3d(480.0, 90.0, 400.0), Eigen::Vector3d(M_PI, 0.0, 0.0));
  for (int i = 0; i < n_poses; ++i) {
    const Eigen::Vector3d axis = single_axis ? *single_axis : randomUnit(rng);
    // 0 for the first pose, then 20-35 deg of alternating sign (0.3 rad steps about one axis).
    const double angle = single_axis ? 0.3 * i
                         : i == 0    ? 0.0
                                     : (0.35 + 0.125 * (uni(rng) + 1.0)) * (i % 2 ? 1.0 : -1.0);
    const Eigen::Vector3d offset(50.0 * uni(rng), 50.0 * uni(rng), 30.0 * uni(rng));
    HandEyeView v;
    v.T_base_end = T_nominal * makePose(offset, axis * angle);
    v.T_cam_target = (v.T_base_end * s.T_end_cam).inverse() * s.T_base_target;
    s.views.push_back(v);
  }
  return s;
}

void addNoise(std::vector<HandEyeView>& views, std::uint64_t seed, double rot_sigma_rad,
              double trans_sigma_mm) {
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  for (HandEyeView& v : views) {
    const Eigen::Vector3d dr(g(rng), g(rng), g(rng));
    const Eigen::Vector3d dt(g(rng), g(rng), g(rng));
    v.T_cam_target = makePose(dt * trans_sigma_mm, dr * rot_sigma_rad) * v.T_cam_target;
  }
}

TEST(HandEye, ConventionMatchesEq16) {
  const Scene s = makeScene(1, 6);
  for (const HandEyeView& v : s.views) {
    const Eigen::Isometry3d T_base_target = v.T_base_end * s.T_end_cam * v.T_cam_target;
    EXPECT_LT((T_base_target.matrix() - s.T_base_target.matrix()).norm(), 1e-9);
  }
}

TEST(HandEye, TsaiLenzRecoversExactPoses) {
  for (std::uint64_t seed : {1u, 2u, 3u, 4u, 5u}) {
    const Scene s = makeScene(seed, 6);
    const HandEyeResult r = calibrateHandEye(s.views);
    ASSERT_TRUE(r.valid) << r.reason;
    EXPECT_TRUE(r.reason.empty());
    EXPECT_EQ(r.pairs_used.size(), 10u);  // the paper's Fig. 4: 10 of the 15 pairs
    EXPECT_LT(angleBetween(r.T_end_cam, s.T_end_cam), 1e-9) << "seed " << seed;
    EXPECT_LT((r.T_end_cam.translation() - s.T_end_cam.translation()).norm(), 1e-9);
    EXPECT_LT(r.max_rotation_rad, 1e-9);
    EXPECT_LT(r.max_translation_mm, 1e-9);
    EXPECT_GT(r.axis_spread_rad, 0.2);
    EXPECT_GT(r.rotation_system_min_singular, 0.0);
    EXPECT_TRUE(std::isfinite(r.rotation_system_condition));
  }
}

TEST(HandEye, SelectsTheTenLargestRotations) {
  const Scene s = makeScene(7, 6);
  HandEyeOptions all;
  all.max_pairs = 0;
  const std::vector<HandEyePair> every = selectHandEyePairs(s.views, all);
  ASSERT_EQ(every.size(), 15u);
  const std::vector<HandEyePair> ten = selectHandEyePairs(s.views);
  ASSERT_EQ(ten.size(), 10u);
  double smallest_kept = 1e9;
  for (const HandEyePair& p : ten) smallest_kept = std::min(smallest_kept, p.rotation_rad);
  int larger = 0;
  for (const HandEyePair& p : every) larger += p.rotation_rad >= smallest_kept ? 1 : 0;
  EXPECT_EQ(larger, 10);
  for (std::size_t k = 1; k < ten.size(); ++k)  // sorted by (i, j)
    EXPECT_TRUE(ten[k - 1].i < ten[k].i || (ten[k - 1].i == ten[k].i && ten[k - 1].j < ten[k].j));
}

TEST(HandEye, DropsPairsWithTooLittleRotation) {
  Scene s = makeScene(8, 6);
  // A 7th pose 2 degrees from pose 3: the pair (3, 6) must be dropped.
  HandEyeView extra = s.views[3];
  extra.T_base_end =
      extra.T_base_end * makePose(Eigen::Vector3d(5, 0, 0), Eigen::Vector3d(0.035, 0, 0));
  extra.T_cam_target = (extra.T_base_end * s.T_end_cam).inverse() * s.T_base_target;
  s.views.push_back(extra);
  HandEyeOptions all;
  all.max_pairs = 0;
  const std::vector<HandEyePair> pairs = selectHandEyePairs(s.views, all);
  EXPECT_EQ(pairs.size(), 20u);  // 21 pairs minus (3, 6)
  for (const HandEyePair& p : pairs) {
    EXPECT_FALSE(p.i == 3 && p.j == 6);
    EXPECT_GE(p.rotation_rad, all.min_pair_rotation_rad);
  }
}

TEST(HandEye, PairsOnlyWithinOnePlacement) {
  Scene a = makeScene(11, 3);
  Scene b = makeScene(12, 3);
  // Same hand-eye, a second target placement.
  for (HandEyeView& v : b.views) {
    v.T_cam_target = (v.T_base_end * a.T_end_cam).inverse() * b.T_base_target *
                     makePose(Eigen::Vector3d(30, -20, 5), Eigen::Vector3d(0.1, 0.2, 0.4));
    v.target = 1;
    a.views.push_back(v);
  }
  HandEyeOptions all;
  all.max_pairs = 0;
  const HandEyeResult r = calibrateHandEye(a.views, all);
  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_EQ(r.pairs_used.size(), 6u);  // 3 + 3, none across placements
  for (const HandEyePair& p : r.pairs_used) EXPECT_EQ(a.views[p.i].target, a.views[p.j].target);
  EXPECT_LT(angleBetween(r.T_end_cam, a.T_end_cam), 1e-9);
  EXPECT_LT((r.T_end_cam.translation() - a.T_end_cam.translation()).norm(), 1e-9);
}

TEST(HandEye, OpenCvMethodsOnExactPoses) {
  const Scene s = makeScene(3, 6);
  for (HandEyeMethod m :
       {HandEyeMethod::kOpenCvTsai, HandEyeMethod::kOpenCvPark, HandEyeMethod::kOpenCvHoraud,
        HandEyeMethod::kOpenCvAndreff, HandEyeMethod::kOpenCvDaniilidis}) {
    HandEyeOptions o;
    o.method = m;
    const HandEyeResult r = calibrateHandEye(s.views, o);
    ASSERT_TRUE(r.valid) << static_cast<int>(m) << ": " << r.reason;
    EXPECT_EQ(r.pairs_used.size(), 15u);
    EXPECT_LT(angleBetween(r.T_end_cam, s.T_end_cam), 1e-6) << static_cast<int>(m);
    EXPECT_LT((r.T_end_cam.translation() - s.T_end_cam.translation()).norm(), 1e-5)
        << static_cast<int>(m);
  }
}

TEST(HandEye, NoisyPosesAgreeWithOpenCvTsai) {
  Scene s = makeScene(21, 6);
  addNoise(s.views, 99, 0.001, 0.1);  // 0.06 deg, 0.1 mm per axis on T_cam_target
  // The same pairs as OpenCV (all i < j): the two implementations must agree to rounding.
  HandEyeOptions mine;
  mine.max_pairs = 0;
  mine.min_pair_rotation_rad = 0.0;
  const HandEyeResult r = calibrateHandEye(s.views, mine);
  ASSERT_TRUE(r.valid) << r.reason;
  ASSERT_EQ(r.pairs_used.size(), 15u);

  std::vector<cv::Mat> Rg, tg, Rc, tc;
  for (const HandEyeView& v : s.views) {
    cv::Mat R(3, 3, CV_64F), t(3, 1, CV_64F), R2(3, 3, CV_64F), t2(3, 1, CV_64F);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) {
        R.at<double>(i, j) = v.T_base_end.linear()(i, j);
        R2.at<double>(i, j) = v.T_cam_target.linear()(i, j);
      }
      t.at<double>(i) = v.T_base_end.translation()(i);
      t2.at<double>(i) = v.T_cam_target.translation()(i);
    }
    Rg.push_back(R);
    tg.push_back(t);
    Rc.push_back(R2);
    tc.push_back(t2);
  }
  cv::Mat R_out, t_out;
  cv::calibrateHandEye(Rg, tg, Rc, tc, R_out, t_out, cv::CALIB_HAND_EYE_TSAI);
  Eigen::Isometry3d X_cv = Eigen::Isometry3d::Identity();
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) X_cv.linear()(i, j) = R_out.at<double>(i, j);
    X_cv.translation()(i) = t_out.at<double>(i);
  }
  EXPECT_LT(angleBetween(r.T_end_cam, X_cv), 1e-9);
  EXPECT_LT((r.T_end_cam.translation() - X_cv.translation()).norm(), 1e-7);
  std::printf("[ measured ] lscan vs OpenCV Tsai: %.2e rad, %.2e mm\n",
              angleBetween(r.T_end_cam, X_cv),
              (r.T_end_cam.translation() - X_cv.translation()).norm());

  // Every method (lscan's default pair selection included) within the noise of the truth.
  for (HandEyeMethod m : {HandEyeMethod::kTsaiLenz, HandEyeMethod::kOpenCvTsai,
                          HandEyeMethod::kOpenCvPark, HandEyeMethod::kOpenCvHoraud,
                          HandEyeMethod::kOpenCvAndreff, HandEyeMethod::kOpenCvDaniilidis}) {
    HandEyeOptions o;
    o.method = m;
    const HandEyeResult rm = calibrateHandEye(s.views, o);
    ASSERT_TRUE(rm.valid) << static_cast<int>(m) << ": " << rm.reason;
    std::printf("[ measured ] method %d: error %.4f deg, %.3f mm; rms residual %.4f deg, %.3f mm\n",
                static_cast<int>(m), angleBetween(rm.T_end_cam, s.T_end_cam) * 180 / M_PI,
                (rm.T_end_cam.translation() - s.T_end_cam.translation()).norm(),
                rm.rms_rotation_rad * 180 / M_PI, rm.rms_translation_mm);
    EXPECT_LT(angleBetween(rm.T_end_cam, s.T_end_cam), 0.005) << static_cast<int>(m);
    EXPECT_LT((rm.T_end_cam.translation() - s.T_end_cam.translation()).norm(), 2.0)
        << static_cast<int>(m);
    EXPECT_GT(rm.rms_rotation_rad, 0.0);  // noise shows up in the residuals
    EXPECT_LT(rm.rms_rotation_rad, 0.01);
    EXPECT_LT(rm.rms_translation_mm, 2.0);
  }
}

TEST(HandEye, TwoPosesAreRefusedWithAFix) {
  const Scene s = makeScene(5, 2);
  for (HandEyeMethod m : {HandEyeMethod::kTsaiLenz, HandEyeMethod::kOpenCvTsai}) {
    HandEyeOptions o;
    o.method = m;
    const HandEyeResult r = calibrateHandEye(s.views, o);
    EXPECT_FALSE(r.valid);
    EXPECT_NE(r.reason.find("at least 3 robot poses"), std::string::npos) << r.reason;
    EXPECT_NE(r.reason.find("add a pose"), std::string::npos) << r.reason;
    EXPECT_TRUE(r.T_end_cam.isApprox(Eigen::Isometry3d::Identity()));
  }
  EXPECT_FALSE(calibrateHandEye({}).valid);
  EXPECT_FALSE(calibrateHandEye({s.views[0]}).valid);
}

TEST(HandEye, RotationsAboutOneAxisAreRefused) {
  const Eigen::Vector3d axis = Eigen::Vector3d(0.2, -0.3, 1.0).normalized();
  const Scene s = makeScene(6, 6, &axis);
  for (HandEyeMethod m : {HandEyeMethod::kTsaiLenz, HandEyeMethod::kOpenCvPark}) {
    HandEyeOptions o;
    o.method = m;
    const HandEyeResult r = calibrateHandEye(s.views, o);
    EXPECT_FALSE(r.valid);
    EXPECT_NE(r.reason.find("nearly parallel"), std::string::npos) << r.reason;
    EXPECT_LT(r.axis_spread_rad, 1e-6);
    // The suggested axis is perpendicular to the one the poses share.
    EXPECT_NEAR(r.weakest_axis_end.norm(), 1.0, 1e-9);
    EXPECT_LT(std::abs(r.weakest_axis_end.dot(axis)), 1e-6);
  }
}

TEST(HandEye, AxisSpreadIsTheAngleBetweenTwoAxes) {
  // Three poses: 0 -> 1 rotates about x, 0 -> 2 about an axis 40 deg from x; pair (1, 2) is
  // dropped by max_pairs so exactly two axes remain.
  std::vector<HandEyeView> views(3);
  const Eigen::Isometry3d X = makePose(Eigen::Vector3d(10, 20, 30), Eigen::Vector3d(0.1, 0.2, 0.3));
  const Eigen::Vector3d b(std::cos(0.698132), std::sin(0.698132), 0.0);
  views[1].T_base_end = makePose(Eigen::Vector3d(10, 0, 0), Eigen::Vector3d(0.9, 0, 0));
  views[2].T_base_end = makePose(Eigen::Vector3d(0, 10, 0), b * 0.9);
  for (HandEyeView& v : views) v.T_cam_target = (v.T_base_end * X).inverse();
  HandEyeOptions o;
  o.max_pairs = 2;
  const HandEyeResult r = calibrateHandEye(views, o);
  ASSERT_TRUE(r.valid) << r.reason;
  ASSERT_EQ(r.pairs_used.size(), 2u);
  EXPECT_LT(angleBetween(r.T_end_cam, X), 1e-9);
  // Both pairs involve view 0, whose flange frame is the base: axes x and b in the end frame.
  EXPECT_NEAR(r.axis_spread_rad, 0.698132, 1e-6);
  EXPECT_NEAR(std::abs(r.weakest_axis_end.z()), 1.0, 1e-9);  // normal of the plane of x and b
}

}  // namespace
}  // namespace lscan::calib
