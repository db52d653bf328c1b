// Eye-to-hand on the twin (`mount: eye_to_hand`: the camera fixed above the platform, the board on
// the flange): the calibration stage against truth (T_base_cam, T_end_board, laser plane) over 3
// seeds and 2 scenarios, its 1-sigma values against its errors, OpenCV's calibrateHandEye (poses
// inverted) and calibrateRobotWorldHandEye on the same board poses as independent cross-checks,
// and the bad inputs: too few distinct robot rotations, and the poses of a sensor on the arm.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <opencv2/calib3d.hpp>
#include <opencv2/core/persistence.hpp>

#include "calib/calibration_dataset.hpp"
#include "calib/pose.hpp"
#include "calib/sensor_model_io.hpp"
#include "pipeline/calibration_stage.hpp"
#include "sim/dataset_generator.hpp"
#include "sim/scenario.hpp"
#include "support/opencv_pose.hpp"
#include "support/temp_dir.hpp"

namespace lscan::pipeline {
namespace {

namespace fs = std::filesystem;

Eigen::Isometry3d readTruthPose(const fs::path& truth, const char* key) {
  cv::FileStorage fs(truth.string(), cv::FileStorage::READ);
  cv::Mat m;
  fs[key] >> m;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = m.at<double>(r, c);
    T.translation()(r) = m.at<double>(r, 3);
  }
  return T;
}

calib::SensorModel readTruth(const fs::path& dir) {
  calib::SensorModelRequirement require;
  require.eye_to_hand = true;
  return calib::readSensorModel(dir / "truth.yaml", require).model;
}

/// The second scenario: a square board (8 x 8 inner corners, numbered from the robot motion),
/// more blur and read noise than the paper's rig.
sim::Scenario squareNoisyScenario() {
  sim::Scenario s = sim::defaultScenario();
  s.board.square_rows = s.board.square_cols = 9;
  s.imaging.blur_sigma_px = 1.3;
  s.imaging.read_noise_dn = 4.0;
  return s;
}

fs::path generateEyeToHand(const sim::Scenario& s, std::uint64_t seed, const std::string& name) {
  const fs::path dir = test::freshTempPath(name);
  sim::GenerateOptions g;
  g.directory = dir;
  g.seed = seed;
  g.mount = calib::Mount::kEyeToHand;
  const sim::GenerateSummary summary = sim::generateCalibrationDataset(s, g);
  EXPECT_TRUE(summary.valid) << summary.reason;
  return dir;
}

TEST(EyeToHandStage, TruthRoundTripAndOpenCvCrossChecksOverSeedsAndScenarios) {
  struct Named {
    const char* name;
    sim::Scenario scenario;
  };
  const Named scenarios[2] = {{"paper", sim::defaultScenario()},
                              {"square-noisy", squareNoisyScenario()}};
  for (const Named& sc : scenarios) {
    for (std::uint64_t seed = 1; seed <= 3; ++seed) {
      const fs::path dir = generateEyeToHand(sc.scenario, seed, std::string("e2h-") + sc.name);
      const calib::CalibrationDataset dataset = calib::readCalibrationDataset(dir);
      ASSERT_EQ(dataset.mount, calib::Mount::kEyeToHand);
      ASSERT_EQ(dataset.captures.size(), 10u);
      const calib::SensorModel truth = readTruth(dir);
      ASSERT_EQ(truth.mount, calib::Mount::kEyeToHand);
      const Eigen::Isometry3d T_end_board_true = readTruthPose(dir / "truth.yaml", "T_end_board");
      const CalibrationImages images = loadCalibrationImages(dataset, GrayConversion::kRed);
      const CalibrationStageResult r = runCalibrationStage(dataset, images);
      fs::remove_all(dir);
      ASSERT_TRUE(r.complete()) << r.camera_status.reason << r.hand_eye_status.reason
                                << r.plane_status.reason;
      ASSERT_TRUE(r.refined && r.refined->converged) << r.refined->reason;
      ASSERT_TRUE(r.refined->has_covariance);
      EXPECT_EQ(r.camera.views.size(), 10u);
      EXPECT_EQ(r.model.mount, calib::Mount::kEyeToHand);

      // The stage's own board poses through OpenCV: calibrateHandEye with the inverted poses
      // (its documented eye-to-hand use) and calibrateRobotWorldHandEye with the poses as given.
      std::vector<cv::Mat> R_g2b, t_g2b, R_t2c, t_t2c, R_b2g, t_b2g;
      for (const calib::CalibratedView& v : r.camera.views) {
        const auto it = std::find_if(dataset.captures.begin(), dataset.captures.end(),
                                     [&](const calib::Capture& c) { return c.view == v.view; });
        ASSERT_TRUE(it != dataset.captures.end() && it->T_base_end);
        const Eigen::Isometry3d T_base_end = *it->T_base_end;
        R_g2b.push_back(test::rotationCv(T_base_end.inverse()));
        t_g2b.push_back(test::translationCv(T_base_end.inverse()));
        R_t2c.push_back(test::rotationCv(v.T_cam_target));
        t_t2c.push_back(test::translationCv(v.T_cam_target));
        R_b2g.push_back(test::rotationCv(T_base_end));
        t_b2g.push_back(test::translationCv(T_base_end));
      }
      cv::Mat R_he, t_he, R_b2w, t_b2w, R_g2c, t_g2c;
      cv::calibrateHandEye(R_g2b, t_g2b, R_t2c, t_t2c, R_he, t_he, cv::CALIB_HAND_EYE_PARK);
      cv::calibrateRobotWorldHandEye(R_t2c, t_t2c, R_b2g, t_b2g, R_b2w, t_b2w, R_g2c, t_g2c);
      const Eigen::Isometry3d T_base_cam_he = test::isometryFromCv(R_he, t_he);
      const Eigen::Isometry3d T_base_cam_rw = test::isometryFromCv(R_g2c, t_g2c).inverse();
      const Eigen::Isometry3d T_end_board_rw = test::isometryFromCv(R_b2w, t_b2w).inverse();

      const PoseDifference closed = poseDifference(r.closed_form.T_base_cam, truth.T_base_cam);
      const PoseDifference refined = poseDifference(r.model.T_base_cam, truth.T_base_cam);
      const PoseDifference cv_he = poseDifference(T_base_cam_he, truth.T_base_cam);
      const PoseDifference cv_rw = poseDifference(T_base_cam_rw, truth.T_base_cam);
      const PoseDifference board =
          poseDifference(r.eye_to_hand.T_end_board, T_end_board_true);
      const PoseDifference board_rw = poseDifference(T_end_board_rw, T_end_board_true);
      const double plane_deg =
          radToDeg(calib::angleBetweenRad(r.model.laser_plane, truth.laser_plane));
      const double plane_mm =
          std::abs(r.model.laser_plane.distance_mm - truth.laser_plane.distance_mm);
      std::printf(
          "[ measured ] %s seed %d: T_base_cam error closed form %.4f deg / %.3f mm, refined "
          "%.4f deg / %.3f mm, OpenCV calibrateHandEye(inverted) %.4f deg / %.3f mm, "
          "calibrateRobotWorldHandEye %.4f deg / %.3f mm; T_end_board %.3f mm (OpenCV RWHE "
          "%.3f mm); plane %.4f deg / %.4f mm; fx %.3f px\n",
          sc.name, static_cast<int>(seed), radToDeg(closed.rotation_rad), closed.translation_mm,
          radToDeg(refined.rotation_rad), refined.translation_mm, radToDeg(cv_he.rotation_rad),
          cv_he.translation_mm, radToDeg(cv_rw.rotation_rad), cv_rw.translation_mm,
          board.translation_mm, board_rw.translation_mm, plane_deg, plane_mm,
          r.model.camera.fx - truth.camera.fx);

      // The bounds of the eye-in-hand stage test (CalibratesAllThreeAgainstTruth), for the
      // closed form, the refinement and both OpenCV solutions.
      for (const PoseDifference& e : {closed, refined, cv_he, cv_rw}) {
        EXPECT_LT(radToDeg(e.rotation_rad), 0.1);
        EXPECT_LT(e.translation_mm, 0.6);
      }
      EXPECT_LT(board.translation_mm, 0.6);
      EXPECT_LT(board_rw.translation_mm, 0.6);
      EXPECT_NEAR(r.model.camera.fx, truth.camera.fx, 1e-3 * truth.camera.fx);
      EXPECT_NEAR(r.model.camera.cx, truth.camera.cx, 3.0);
      EXPECT_LT(plane_deg, 0.1);
      EXPECT_LT(plane_mm, 0.2);
      // lscan and OpenCV agree with each other too.
      EXPECT_LT(poseDifference(r.model.T_base_cam, T_base_cam_rw).translation_mm, 0.8);

      // The refinement's 1-sigma values hold its errors (5 sigma: one dataset).
      const calib::JointSigmas& s = r.refined->sigmas;
      const Eigen::Vector3d dt = r.model.T_base_cam.translation() - truth.T_base_cam.translation();
      for (int a = 0; a < 3; ++a) {
        EXPECT_LT(std::abs(dt[a]), 5 * s.T_end_cam_translation_mm[a]) << sc.name << " axis " << a;
      }
      EXPECT_LT(plane_mm, 5 * s.plane_distance_mm);
      // The file's sigmas are named after T_base_cam.
      EXPECT_EQ(r.info.sigmas.count("T_base_cam_tx_mm"), 1u);
      EXPECT_EQ(r.info.sigmas.count("T_end_cam_tx_mm"), 0u);
    }
  }
}

// Keeping only two views (two robot rotations, with the true camera so that the camera stage
// runs): the hand-eye stage fails with the reason.
TEST(EyeToHandStage, FewerThanThreeDistinctRotationsFailsTheHandEye) {
  const fs::path dir = generateEyeToHand(sim::defaultScenario(), 5, "e2h-rot");
  calib::CalibrationDataset dataset = calib::readCalibrationDataset(dir);
  std::vector<calib::Capture> kept;
  for (const calib::Capture& c : dataset.captures) {
    if (c.view == 4 || c.view == 6) kept.push_back(c);
  }
  ASSERT_EQ(kept.size(), 2u);
  dataset.captures = kept;
  const CalibrationImages images = loadCalibrationImages(dataset, GrayConversion::kRed);
  CalibrationStageOptions options;
  options.camera.fixed_camera = readTruth(dir).camera;  // two views are too few for Zhang
  const CalibrationStageResult r = runCalibrationStage(dataset, images, options);
  fs::remove_all(dir);
  EXPECT_TRUE(r.camera_status.ok) << r.camera_status.reason;
  EXPECT_TRUE(r.hand_eye_status.ran);
  EXPECT_FALSE(r.hand_eye_status.ok);
  EXPECT_NE(r.hand_eye_status.reason.find("at least 3 distinct robot rotations"),
            std::string::npos)
      << r.hand_eye_status.reason;
  EXPECT_FALSE(r.refined.has_value());
}

// An eye-in-hand dataset (the camera on the flange) that says `mount: eye_to_hand`: the poses
// are inconsistent with a fixed camera; the stage says so with both readings' residuals.
TEST(EyeToHandStage, PosesOfASensorOnTheArmAreInconsistent) {
  const fs::path dir = test::freshTempPath("e2h-wrong");
  sim::GenerateOptions g;
  g.directory = dir;
  g.seed = 2;
  ASSERT_TRUE(sim::generateCalibrationDataset(sim::defaultScenario(), g).valid);
  calib::CalibrationDataset dataset = calib::readCalibrationDataset(dir);
  dataset.mount = calib::Mount::kEyeToHand;
  const CalibrationImages images = loadCalibrationImages(dataset, GrayConversion::kRed);
  const CalibrationStageResult r = runCalibrationStage(dataset, images);
  fs::remove_all(dir);
  EXPECT_TRUE(r.camera_status.ok);
  EXPECT_TRUE(r.hand_eye_status.ran);
  EXPECT_FALSE(r.hand_eye_status.ok);
  EXPECT_NE(r.hand_eye_status.reason.find("do not fit a fixed camera"), std::string::npos)
      << r.hand_eye_status.reason;
  EXPECT_NE(r.hand_eye_status.reason.find("eye_in_hand) they fit"), std::string::npos)
      << r.hand_eye_status.reason;
  std::printf("[ measured ] %s\n", r.hand_eye_status.reason.c_str());
}

}  // namespace
}  // namespace lscan::pipeline
