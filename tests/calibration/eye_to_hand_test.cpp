// Eye-to-hand calibration (calib/eye_to_hand.hpp) on synthetic poses with a known T_base_cam and
// T_end_board: exact and noisy round trips, OpenCV's calibrateHandEye (inverted poses) and
// calibrateRobotWorldHandEye as independent cross-checks, and the bad inputs (too few distinct
// rotations, poses of a sensor on the arm) as clear failures.
#include "calib/eye_to_hand.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/calib3d.hpp>
#include <random>

#include "calib/pose.hpp"
#include "support/opencv_pose.hpp"

namespace lscan::calib {
namespace {

Eigen::Isometry3d pose(const Eigen::Vector3d& rotvec, const Eigen::Vector3d& t) {
  return isometryFromAxisAngle(t, rotvec);
}

/// A fixed camera 700 mm above the base's work area looking down, a board on a plate beside the
/// flange, and n robot poses presenting it turned about varied axes.
struct Rig {
  Eigen::Isometry3d T_base_cam;
  Eigen::Isometry3d T_end_board;
  std::vector<Eigen::Isometry3d> T_base_end;
};

Rig makeRig(int n, std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  Rig rig;
  rig.T_base_cam = pose({3.1, 0.05, -0.02}, {400, -150, 900});
  rig.T_end_board = pose({0.02, -0.03, 0.09}, {5, 140, 40});
  // The board centre about 350 mm below the camera; the flange turned up to ~25 degrees.
  const Eigen::Isometry3d T_base_board0 = rig.T_base_cam * pose({0, 0, 0}, {0, 0, 350});
  for (int i = 0; i < n; ++i) {
    const Eigen::Vector3d w(0.45 * u(rng), 0.45 * u(rng), 0.6 * u(rng));
    const Eigen::Vector3d t(40 * u(rng), 40 * u(rng), 30 * u(rng));
    const Eigen::Isometry3d T_base_board = T_base_board0 * pose(w, t);
    rig.T_base_end.push_back(T_base_board * rig.T_end_board.inverse());
  }
  return rig;
}

/// Views of the rig: T_cam_board_i = T_base_cam^-1 T_base_end_i T_end_board, with noise of
/// sigma_rad / sigma_mm on the board poses and the robot poses.
std::vector<EyeToHandView> viewsOf(const Rig& rig, double sigma_rad, double sigma_mm,
                                   std::uint32_t seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> g(0.0, 1.0);
  auto noise = [&]() {
    return pose({sigma_rad * g(rng), sigma_rad * g(rng), sigma_rad * g(rng)},
                {sigma_mm * g(rng), sigma_mm * g(rng), sigma_mm * g(rng)});
  };
  std::vector<EyeToHandView> views;
  for (const Eigen::Isometry3d& T : rig.T_base_end) {
    EyeToHandView v;
    v.T_base_end = T * noise();
    v.T_cam_board = rig.T_base_cam.inverse() * T * rig.T_end_board * noise();
    views.push_back(v);
  }
  return views;
}

TEST(EyeToHand, ExactPosesGiveTheTruth) {
  const Rig rig = makeRig(8, 1);
  const EyeToHandResult r = calibrateEyeToHand(viewsOf(rig, 0.0, 0.0, 2));
  ASSERT_TRUE(r.valid) << r.reason;
  EXPECT_EQ(r.distinct_rotations, 8);
  const PoseDifference d = poseDifference(r.T_base_cam, rig.T_base_cam);
  EXPECT_LT(d.rotation_rad, 1e-9);
  EXPECT_LT(d.translation_mm, 1e-6);
  const PoseDifference b = poseDifference(r.T_end_board, rig.T_end_board);
  EXPECT_LT(b.rotation_rad, 1e-9);
  EXPECT_LT(b.translation_mm, 1e-6);
  EXPECT_LT(r.board_rms_translation_mm, 1e-6);
}

// With realistic noise (0.01 deg, 0.05 mm on every pose) lscan, OpenCV's calibrateHandEye on the
// inverted poses and calibrateRobotWorldHandEye on the poses as given all land near the truth and
// near each other, over several seeds.
TEST(EyeToHand, NoisyPosesAgreeWithTruthAndWithOpenCv) {
  for (std::uint32_t seed = 1; seed <= 5; ++seed) {
    const Rig rig = makeRig(10, seed);
    const std::vector<EyeToHandView> views = viewsOf(rig, degToRad(0.01), 0.05, 100 + seed);
    const EyeToHandResult r = calibrateEyeToHand(views);
    ASSERT_TRUE(r.valid) << r.reason;

    // OpenCV, eye-to-hand as its documentation says: gripper2base = T_end_base (inverted),
    // target2cam = T_cam_board; cam2gripper is then T_base_cam.
    std::vector<cv::Mat> R_g2b, t_g2b, R_t2c, t_t2c, R_b2g, t_b2g;
    for (const EyeToHandView& v : views) {
      R_g2b.push_back(test::rotationCv(v.T_base_end.inverse()));
      t_g2b.push_back(test::translationCv(v.T_base_end.inverse()));
      R_t2c.push_back(test::rotationCv(v.T_cam_board));
      t_t2c.push_back(test::translationCv(v.T_cam_board));
      R_b2g.push_back(test::rotationCv(v.T_base_end));
      t_b2g.push_back(test::translationCv(v.T_base_end));
    }
    cv::Mat R_he, t_he;
    cv::calibrateHandEye(R_g2b, t_g2b, R_t2c, t_t2c, R_he, t_he, cv::CALIB_HAND_EYE_PARK);
    const Eigen::Isometry3d T_base_cam_cv = test::isometryFromCv(R_he, t_he);
    // calibrateRobotWorldHandEye: T_cam_world_i T_world_base = T_cam_gripper T_gripper_base_i.
    // Here T_cam_board_i T_board_end = T_cam_base T_base_end_i: world = the board, "gripper" =
    // our base, "base" = our flange; base2gripper is T_base_end as given.
    cv::Mat R_b2w, t_b2w, R_g2c, t_g2c;
    cv::calibrateRobotWorldHandEye(R_t2c, t_t2c, R_b2g, t_b2g, R_b2w, t_b2w, R_g2c, t_g2c,
                                   cv::CALIB_ROBOT_WORLD_HAND_EYE_SHAH);
    const Eigen::Isometry3d T_base_cam_rw = test::isometryFromCv(R_g2c, t_g2c).inverse();
    const Eigen::Isometry3d T_end_board_rw = test::isometryFromCv(R_b2w, t_b2w).inverse();

    const PoseDifference e_lscan = poseDifference(r.T_base_cam, rig.T_base_cam);
    const PoseDifference e_cv = poseDifference(T_base_cam_cv, rig.T_base_cam);
    const PoseDifference e_rw = poseDifference(T_base_cam_rw, rig.T_base_cam);
    std::printf("[ measured ] seed %u: T_base_cam error lscan %.4f deg / %.3f mm, OpenCV "
                "calibrateHandEye %.4f deg / %.3f mm, calibrateRobotWorldHandEye %.4f deg / "
                "%.3f mm\n",
                seed, radToDeg(e_lscan.rotation_rad), e_lscan.translation_mm,
                radToDeg(e_cv.rotation_rad), e_cv.translation_mm, radToDeg(e_rw.rotation_rad),
                e_rw.translation_mm);
    // 0.01 deg of noise on poses 350 mm from the camera: errors of a few tenths of a mm.
    for (const PoseDifference& e : {e_lscan, e_cv, e_rw}) {
      EXPECT_LT(radToDeg(e.rotation_rad), 0.05);
      EXPECT_LT(e.translation_mm, 1.5);
    }
    const PoseDifference lscan_vs_cv = poseDifference(r.T_base_cam, T_base_cam_cv);
    const PoseDifference lscan_vs_rw = poseDifference(r.T_base_cam, T_base_cam_rw);
    EXPECT_LT(radToDeg(lscan_vs_cv.rotation_rad), 0.05);
    EXPECT_LT(lscan_vs_cv.translation_mm, 1.5);
    EXPECT_LT(radToDeg(lscan_vs_rw.rotation_rad), 0.05);
    EXPECT_LT(lscan_vs_rw.translation_mm, 1.5);
    EXPECT_LT(poseDifference(r.T_end_board, T_end_board_rw).translation_mm, 1.5);
    EXPECT_LT(poseDifference(r.T_end_board, rig.T_end_board).translation_mm, 1.5);
  }
}

// Through calibrateHandEye's OpenCV methods (HandEyeOptions::method), the same inverted-pose
// solve as calling OpenCV directly.
TEST(EyeToHand, OpenCvMethodsThroughTheOptions) {
  const Rig rig = makeRig(8, 9);
  const std::vector<EyeToHandView> views = viewsOf(rig, degToRad(0.005), 0.02, 19);
  for (HandEyeMethod m : {HandEyeMethod::kOpenCvTsai, HandEyeMethod::kOpenCvPark,
                          HandEyeMethod::kOpenCvHoraud, HandEyeMethod::kOpenCvDaniilidis}) {
    EyeToHandOptions o;
    o.hand_eye.method = m;
    const EyeToHandResult r = calibrateEyeToHand(views, o);
    ASSERT_TRUE(r.valid) << r.reason;
    const PoseDifference e = poseDifference(r.T_base_cam, rig.T_base_cam);
    EXPECT_LT(radToDeg(e.rotation_rad), 0.05) << static_cast<int>(m);
    EXPECT_LT(e.translation_mm, 1.5) << static_cast<int>(m);
  }
}

// A camera looking straight down is a half turn from the base frame, where Tsai-Lenz's
// parameters diverge: solved as accurately as a camera turned any other way (and as OpenCV's
// calibrateRobotWorldHandEye), over several seeds.
TEST(EyeToHand, ACameraLookingStraightDownIsSolvedAsAccurately) {
  for (std::uint32_t seed = 1; seed <= 5; ++seed) {
    Rig rig = makeRig(10, seed);
    const Eigen::Isometry3d T_base_board0 = rig.T_base_cam * pose({0, 0, 0}, {0, 0, 350});
    rig.T_base_cam = pose({3.14159265358979323846, 0, 0}, {400, -150, 900});  // exactly down
    // The same board motions below the new camera.
    for (Eigen::Isometry3d& T : rig.T_base_end) {
      T = rig.T_base_cam * pose({0, 0, 0}, {0, 0, 350}) * T_base_board0.inverse() * T;
    }
    const std::vector<EyeToHandView> views = viewsOf(rig, degToRad(0.01), 0.05, 300 + seed);
    const EyeToHandResult r = calibrateEyeToHand(views);
    ASSERT_TRUE(r.valid) << r.reason;
    const PoseDifference e = poseDifference(r.T_base_cam, rig.T_base_cam);
    std::printf("[ measured ] seed %u, camera looking straight down: T_base_cam error %.4f deg / "
                "%.3f mm\n",
                seed, radToDeg(e.rotation_rad), e.translation_mm);
    EXPECT_LT(radToDeg(e.rotation_rad), 0.05);
    EXPECT_LT(e.translation_mm, 1.5);
  }
}

// Fewer than 3 distinct robot rotations: one clear reason, whatever the number of poses.
TEST(EyeToHand, FewerThanThreeDistinctRotationsIsAClearFailure) {
  const Rig rig = makeRig(2, 3);
  Rig shifted = rig;
  // Six poses, but only two rotations: the others are pure translations of the first two.
  for (int k = 0; k < 4; ++k) {
    Eigen::Isometry3d T = rig.T_base_end[k % 2];
    T.translation() += Eigen::Vector3d(10.0 * k, -7.0 * k, 5.0);
    shifted.T_base_end.push_back(T);
  }
  const EyeToHandResult r = calibrateEyeToHand(viewsOf(shifted, 0.0, 0.0, 4));
  EXPECT_FALSE(r.valid);
  EXPECT_EQ(r.distinct_rotations, 2);
  EXPECT_NE(r.reason.find("at least 3 distinct robot rotations"), std::string::npos) << r.reason;
  EXPECT_NE(r.reason.find("have 2 in 6 posed views"), std::string::npos) << r.reason;
  EXPECT_TRUE(r.T_base_cam.isApprox(Eigen::Isometry3d::Identity()));
}

TEST(EyeToHand, CountsDistinctRotations) {
  const Eigen::Isometry3d a = pose({0, 0, 0}, {0, 0, 0});
  const Eigen::Isometry3d b = pose({0.03, 0, 0}, {50, 0, 0});  // 1.7 deg from a
  const Eigen::Isometry3d c = pose({0.3, 0, 0}, {0, 0, 0});
  EXPECT_EQ(countDistinctRotations({}, degToRad(5)), 0);
  EXPECT_EQ(countDistinctRotations({a, b}, degToRad(5)), 1);
  EXPECT_EQ(countDistinctRotations({a, b, c}, degToRad(5)), 2);
}

// The poses of a sensor on the arm (the board fixed, the camera on the flange) given as
// eye_to_hand: the solution is inconsistent, and the reason says so with both readings'
// residuals.
TEST(EyeToHand, PosesOfASensorOnTheArmAreRefusedWithTheResiduals) {
  for (std::uint32_t seed = 1; seed <= 4; ++seed) {
    std::mt19937 rng(seed);
    std::uniform_real_distribution<double> u(-1.0, 1.0);
    const Eigen::Isometry3d T_end_cam = pose({0.01, -0.02, 1.5}, {60, -20, 90});
    const Eigen::Isometry3d T_base_target = pose({3.14, 0, 0}, {450, -100, 240});
    std::vector<EyeToHandView> views;
    for (int i = 0; i < 8; ++i) {
      const Eigen::Isometry3d T_target_cam =
          pose({0.45 * u(rng), 0.45 * u(rng), 0.6 * u(rng)}, {40 * u(rng), 40 * u(rng), 0}) *
          pose({0, 0, 0}, {0, 0, -350});
      const Eigen::Isometry3d T_base_end =
          T_base_target * T_target_cam * T_end_cam.inverse();
      // A little noise, as real poses have.
      const Eigen::Isometry3d n = pose({1e-4 * u(rng), 1e-4 * u(rng), 1e-4 * u(rng)},
                                       {0.03 * u(rng), 0.03 * u(rng), 0.03 * u(rng)});
      views.push_back({T_base_end * n, T_target_cam.inverse(), 0});
    }
    const EyeToHandResult r = calibrateEyeToHand(views);
    ASSERT_FALSE(r.valid) << "seed " << seed;
    EXPECT_TRUE(r.eye_in_hand_valid);
    EXPECT_GT(r.solve.rms_rotation_rad, 50 * r.eye_in_hand_rms_rotation_rad);
    EXPECT_NE(r.reason.find("do not fit a fixed camera"), std::string::npos) << r.reason;
    EXPECT_NE(r.reason.find("read as a sensor on the arm (eye_in_hand) they fit"),
              std::string::npos)
        << r.reason;
    EXPECT_NE(r.reason.find("is `mount` right?"), std::string::npos) << r.reason;
    std::printf("[ measured ] seed %u: %s\n", seed, r.reason.c_str());
  }
}

// The same check passes real eye-to-hand data at several noise levels (no false alarm).
TEST(EyeToHand, ConsistentPosesPassTheCheckAtEveryNoiseLevel) {
  for (double sigma_deg : {0.0, 0.002, 0.01, 0.05}) {
    for (std::uint32_t seed = 1; seed <= 10; ++seed) {
      const Rig rig = makeRig(6, seed);
      const EyeToHandResult r =
          calibrateEyeToHand(viewsOf(rig, degToRad(sigma_deg), 5 * sigma_deg, 50 + seed));
      EXPECT_TRUE(r.valid) << "sigma " << sigma_deg << " deg, seed " << seed << ": " << r.reason;
    }
  }
}

}  // namespace
}  // namespace lscan::calib
