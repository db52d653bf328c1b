// The calibration stage on a twin dataset: every stage runs, the results agree with the twin's
// truth within loose bounds, the joint refinement's sigmas are consistent with its errors, and bad
// or weak inputs give clear errors or statuses. (The tight accuracy figures are benchmarks:
// bench/calibration_accuracy.sh.)
#include "pipeline/calibration_stage.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <fstream>
#include <random>

#include "calib/calibration_dataset.hpp"
#include "calib/input_error.hpp"
#include "calib/pose.hpp"
#include "calib/sensor_model_io.hpp"
#include "sim/dataset_generator.hpp"
#include "sim/scenario.hpp"
#include "support/temp_dir.hpp"

namespace lscan::pipeline {
namespace {

namespace fs = std::filesystem;

/// One twin dataset shared by the tests of this file (rendering takes a few seconds).
class CalibrationStageTest : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new fs::path(test::freshTempPath("paper"));
    sim::GenerateOptions g;
    g.directory = *dir_;
    g.seed = 7;
    const sim::GenerateSummary summary = sim::generateCalibrationDataset(sim::defaultScenario(), g);
    ASSERT_TRUE(summary.valid) << summary.reason;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static fs::path* dir_;
};
fs::path* CalibrationStageTest::dir_ = nullptr;

TEST_F(CalibrationStageTest, CalibratesAllThreeAgainstTruth) {
  const calib::CalibrationDataset dataset = calib::readCalibrationDataset(*dir_);
  ASSERT_EQ(dataset.captures.size(), 10u);
  const CalibrationImages images = loadCalibrationImages(dataset, GrayConversion::kRed);
  const CalibrationStageResult r = runCalibrationStage(dataset, images);
  ASSERT_TRUE(r.camera_status.ok) << r.camera_status.reason;
  ASSERT_TRUE(r.plane_status.ok) << r.plane_status.reason;
  ASSERT_TRUE(r.hand_eye_status.ok) << r.hand_eye_status.reason;
  ASSERT_TRUE(r.refined.has_value());
  ASSERT_TRUE(r.refined->converged) << r.refined->reason;
  ASSERT_TRUE(r.refined->has_covariance);

  const calib::SensorModel truth = calib::readSensorModel(*dir_ / "truth.yaml").model;
  for (const calib::SensorModel* m : {&r.closed_form, &r.model}) {
    EXPECT_NEAR(m->camera.fx, truth.camera.fx, 1e-3 * truth.camera.fx);
    EXPECT_NEAR(m->camera.fy, truth.camera.fy, 1e-3 * truth.camera.fy);
    EXPECT_NEAR(m->camera.cx, truth.camera.cx, 3.0);
    EXPECT_NEAR(m->camera.cy, truth.camera.cy, 3.0);
    EXPECT_LT(radToDeg(calib::angleBetweenRad(m->laser_plane, truth.laser_plane)), 0.1);
    EXPECT_NEAR(m->laser_plane.distance_mm, truth.laser_plane.distance_mm, 0.2);
    const PoseDifference he = poseDifference(m->T_end_cam, truth.T_end_cam);
    EXPECT_LT(radToDeg(he.rotation_rad), 0.1);
    EXPECT_LT(he.translation_mm, 0.6);
  }
  // The refined 1-sigma values are consistent with the actual errors (5 sigma: one dataset).
  const calib::JointSigmas& s = r.refined->sigmas;
  EXPECT_LT(std::abs(r.model.camera.fx - truth.camera.fx), 5 * s.fx_px + 1e-9);
  EXPECT_LT(std::abs(r.model.laser_plane.distance_mm - truth.laser_plane.distance_mm),
            5 * s.plane_distance_mm);
  const Eigen::Vector3d dt = r.model.T_end_cam.translation() - truth.T_end_cam.translation();
  for (int a = 0; a < 3; ++a) EXPECT_LT(std::abs(dt[a]), 5 * s.T_end_cam_translation_mm[a]) << a;
  // Every laser view gave stripe points on the board.
  ASSERT_EQ(r.laser_views.size(), 6u);
  for (const LaserViewReport& lv : r.laser_views) {
    EXPECT_GT(lv.on_board, 100) << "view " << lv.view;
    EXPECT_LT(lv.rms_mm, 0.1) << "view " << lv.view;
  }
}

TEST_F(CalibrationStageTest, RunsOnlyTheStagesTheDataAllows) {
  calib::CalibrationDataset dataset = calib::readCalibrationDataset(*dir_);
  // Camera only: no laser images, no poses.
  for (auto& c : dataset.captures) {
    c.laser_image.clear();
    c.T_base_end.reset();
  }
  const CalibrationImages images = loadCalibrationImages(dataset, GrayConversion::kRed);
  const CalibrationStageResult r = runCalibrationStage(dataset, images);
  EXPECT_TRUE(r.camera_status.ok);
  EXPECT_FALSE(r.hand_eye_status.ran);
  EXPECT_NE(r.hand_eye_status.reason.find("robot poses"), std::string::npos);
  EXPECT_FALSE(r.plane_status.ran);
  EXPECT_FALSE(r.refined.has_value());
}

TEST_F(CalibrationStageTest, TooFewRobotPosesIsAClearHandEyeFailure) {
  calib::CalibrationDataset dataset = calib::readCalibrationDataset(*dir_);
  // Keep two of the six step-2 poses.
  int kept = 0;
  for (auto& c : dataset.captures) {
    if (c.target == 4 && kept++ >= 2) c.T_base_end.reset();
  }
  const CalibrationImages images = loadCalibrationImages(dataset, GrayConversion::kRed);
  const CalibrationStageResult r = runCalibrationStage(dataset, images);
  EXPECT_TRUE(r.camera_status.ok);
  EXPECT_TRUE(r.hand_eye_status.ran);
  EXPECT_FALSE(r.hand_eye_status.ok);
  EXPECT_FALSE(r.hand_eye_status.reason.empty());
}

TEST_F(CalibrationStageTest, AnImageOfTheWrongSizeNamesItsCsvLine) {
  const fs::path copy = test::freshTempPath("wrongsize");
  fs::copy(*dir_, copy, fs::copy_options::recursive);
  calib::CalibrationDataset dataset = calib::readCalibrationDataset(copy);
  // Overwrite one image with a smaller one.
  GrayImage small(64, 48, 128);
  saveGrayPng(copy / dataset.captures[2].board_image, small.view());
  try {
    loadCalibrationImages(dataset, GrayConversion::kRed);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("captures.csv"), std::string::npos) << e.what();
    EXPECT_EQ(e.line(), dataset.captures[2].csv_line);
    EXPECT_NE(std::string(e.what()).find("64x48"), std::string::npos) << e.what();
  }
  fs::remove_all(copy);
}

TEST_F(CalibrationStageTest, BlankImagesAreSkippedAndNamed) {
  const fs::path copy = test::freshTempPath("blank");
  fs::copy(*dir_, copy, fs::copy_options::recursive);
  calib::CalibrationDataset dataset = calib::readCalibrationDataset(copy);
  GrayImage blank(dataset.image_width, dataset.image_height, 30);
  saveGrayPng(copy / dataset.captures[1].board_image, blank.view());
  const CalibrationImages images = loadCalibrationImages(dataset, GrayConversion::kRed);
  const CalibrationStageResult r = runCalibrationStage(dataset, images);
  EXPECT_TRUE(r.camera_status.ok);
  bool named = false;
  for (const auto& s : r.camera.skipped) named |= s.view == dataset.captures[1].view;
  EXPECT_TRUE(named);
  bool warned = false;
  for (const auto& w : r.warnings) {
    warned |= w.find(dataset.captures[1].board_image.string()) != std::string::npos;
  }
  EXPECT_TRUE(warned);
  fs::remove_all(copy);
}

TEST_F(CalibrationStageTest, ALaserImageWithoutStripeIsSkippedAndNamed) {
  const fs::path copy = test::freshTempPath("nostripe");
  fs::copy(*dir_, copy, fs::copy_options::recursive);
  calib::CalibrationDataset dataset = calib::readCalibrationDataset(copy);
  // The laser image of the first laser view becomes its clear twin: no stripe in the difference.
  std::size_t k = 0;
  while (k < dataset.captures.size() && dataset.captures[k].laser_image.empty()) ++k;
  ASSERT_LT(k, dataset.captures.size());
  fs::copy_file(copy / dataset.captures[k].board_image, copy / dataset.captures[k].laser_image,
                fs::copy_options::overwrite_existing);
  const CalibrationImages images = loadCalibrationImages(dataset, GrayConversion::kRed);
  const CalibrationStageResult r = runCalibrationStage(dataset, images);
  EXPECT_TRUE(r.plane_status.ok) << r.plane_status.reason;  // five laser views remain
  bool reported = false;
  for (const LaserViewReport& lv : r.laser_views) {
    if (lv.view == dataset.captures[k].view) {
      reported = true;
      EXPECT_EQ(lv.on_board, 0);
      EXPECT_FALSE(lv.skipped.empty());
    }
  }
  EXPECT_TRUE(reported);
  bool warned = false;
  for (const auto& w : r.warnings) {
    warned |= w.find(dataset.captures[k].laser_image.string()) != std::string::npos;
  }
  EXPECT_TRUE(warned);
  fs::remove_all(copy);
}

// Too few usable views: the camera's reason lists every view with its problem and board image.
TEST_F(CalibrationStageTest, TooFewViewsNameEveryViewAndItsImage) {
  const fs::path copy = test::freshTempPath("fewviews");
  fs::copy(*dir_, copy, fs::copy_options::recursive);
  calib::CalibrationDataset dataset = calib::readCalibrationDataset(copy);
  dataset.captures.resize(3);
  GrayImage blank(dataset.image_width, dataset.image_height, 30);
  saveGrayPng(copy / dataset.captures[1].board_image, blank.view());
  saveGrayPng(copy / dataset.captures[2].board_image, blank.view());
  const CalibrationImages images = loadCalibrationImages(dataset, GrayConversion::kRed);
  const CalibrationStageResult r = runCalibrationStage(dataset, images);
  EXPECT_FALSE(r.camera_status.ok);
  const std::string& why = r.camera_status.reason;
  EXPECT_NE(why.find("only 1 of 3 views usable (need 3)"), std::string::npos) << why;
  for (int k : {1, 2}) {
    const calib::Capture& c = dataset.captures[k];
    const std::string line = "  view " + std::to_string(c.view) + " (" +
                             c.board_image.generic_string() + "): not found: no 11 x 8 chessboard";
    EXPECT_NE(why.find(line), std::string::npos) << why;
  }
  fs::remove_all(copy);
}

/// The weak-intrinsics twin (bench/scenario-weak-intrinsics.yaml): noisy, blurred images and an
/// exact robot, one target placement seen from six robot poses (the paper's step 2 alone).
sim::Scenario weakIntrinsicsScenario() {
  sim::Scenario s = sim::defaultScenario();
  s.imaging.electrons_per_dn = 10.0;
  s.imaging.read_noise_dn = 8.0;
  s.imaging.blur_sigma_px = 1.5;
  s.robot.pose_sigma_mm = 0.0;
  s.robot.pose_sigma_rad = 0.0;
  return s;
}

// Known intrinsics (the twin's true camera, as `lscan calibrate --camera truth.yaml` hands them
// in) are used as they are, and the hand-eye translation error falls: RMS over four datasets.
TEST(CalibrationStageKnownIntrinsics, TrueIntrinsicsLowerTheHandEyeError) {
  double sq_self = 0.0, sq_known = 0.0;
  int n = 0;
  for (std::uint64_t seed = 1; seed <= 4; ++seed) {
    const fs::path dir = test::freshTempPath("weak" + std::to_string(seed));
    sim::GenerateOptions g;
    g.directory = dir;
    g.seed = seed;
    ASSERT_TRUE(sim::generateCalibrationDataset(weakIntrinsicsScenario(), g).valid);
    calib::CalibrationDataset dataset = calib::readCalibrationDataset(dir);
    std::erase_if(dataset.captures, [](const calib::Capture& c) { return c.target != 4; });
    ASSERT_EQ(dataset.captures.size(), 6u);
    const calib::SensorModel truth = calib::readSensorModel(dir / "truth.yaml").model;
    const CalibrationImages images = loadCalibrationImages(dataset, GrayConversion::kRed);
    const CalibrationStageResult self = runCalibrationStage(dataset, images);
    CalibrationStageOptions known_options;
    known_options.camera.fixed_camera = truth.camera;
    const CalibrationStageResult known = runCalibrationStage(dataset, images, known_options);
    fs::remove_all(dir);
    ASSERT_TRUE(self.complete() && known.complete()) << known.camera_status.reason;
    ASSERT_TRUE(known.refined && known.refined->converged) << known.refined->reason;
    EXPECT_TRUE(known.camera.intrinsics_fixed);
    // The model keeps the given camera exactly, through the joint refinement.
    EXPECT_EQ(known.model.camera.fx, truth.camera.fx);
    EXPECT_EQ(known.model.camera.cy, truth.camera.cy);
    EXPECT_EQ(known.model.camera.distortion[1], truth.camera.distortion[1]);
    EXPECT_EQ(known.refined->sigmas.fx_px, 0.0);
    const double e_self = poseDifference(self.model.T_end_cam, truth.T_end_cam).translation_mm;
    const double e_known = poseDifference(known.model.T_end_cam, truth.T_end_cam).translation_mm;
    std::printf("[ measured ] seed %d: hand-eye translation error %.4f mm self-calibrated, "
                "%.4f mm with the true intrinsics (fx error self %.3f px)\n",
                static_cast<int>(seed), e_self, e_known, self.model.camera.fx - truth.camera.fx);
    sq_self += e_self * e_self;
    sq_known += e_known * e_known;
    ++n;
  }
  const double rms_self = std::sqrt(sq_self / n), rms_known = std::sqrt(sq_known / n);
  std::printf("[ measured ] RMS hand-eye translation error: %.4f mm self-calibrated, %.4f mm "
              "with the true intrinsics\n",
              rms_self, rms_known);
  EXPECT_LT(rms_known, rms_self);
}

// Square chessboards (8 x 8 and 7 x 7 inner corners: quarter-turn and half-turn ambiguous) on
// the twin's paper procedure (step 2: one placement seen from six robot poses) calibrate as well as
// the 11 x 8 board of the same seed: within the same bounds against truth.
TEST(CalibrationStageSquareGrid, SquareBoardsMatchTruthLikeThe11x8Board) {
  struct Errors {
    double fx_rel, plane_deg, plane_mm, he_deg, he_mm;
  };
  auto run = [](int squares_a_side, std::uint64_t seed) {
    sim::Scenario s = sim::defaultScenario();
    if (squares_a_side > 0) s.board.square_rows = s.board.square_cols = squares_a_side;
    const fs::path dir = test::freshTempPath("square" + std::to_string(squares_a_side));
    sim::GenerateOptions g;
    g.directory = dir;
    g.seed = seed;
    EXPECT_TRUE(sim::generateCalibrationDataset(s, g).valid);
    const calib::CalibrationDataset dataset = calib::readCalibrationDataset(dir);
    if (squares_a_side > 0) {
      EXPECT_EQ(dataset.board.cols, dataset.board.rows);
    }
    const calib::SensorModel truth = calib::readSensorModel(dir / "truth.yaml").model;
    const CalibrationImages images = loadCalibrationImages(dataset, GrayConversion::kRed);
    const CalibrationStageResult r = runCalibrationStage(dataset, images);
    fs::remove_all(dir);
    EXPECT_TRUE(r.complete()) << r.camera_status.reason << r.hand_eye_status.reason
                              << r.plane_status.reason;
    EXPECT_EQ(r.camera.views.size(), 10u);
    const PoseDifference he = poseDifference(r.model.T_end_cam, truth.T_end_cam);
    return Errors{std::abs(r.model.camera.fx / truth.camera.fx - 1.0),
                  radToDeg(calib::angleBetweenRad(r.model.laser_plane, truth.laser_plane)),
                  std::abs(r.model.laser_plane.distance_mm - truth.laser_plane.distance_mm),
                  radToDeg(he.rotation_rad), he.translation_mm};
  };
  for (std::uint64_t seed : {3u}) {  // one seed: a square dataset takes about 2 s to render
    const Errors ref = run(0, seed);
    for (int n : {9, 8}) {
      const Errors e = run(n, seed);
      std::printf("[ measured ] seed %d, %d x %d corners vs 11 x 8: fx %.4f%% / %.4f%%, plane %.4f / "
                  "%.4f deg, %.4f / %.4f mm, hand-eye %.4f / %.4f deg, %.3f / %.3f mm\n",
                  static_cast<int>(seed), n - 1, n - 1, 100 * e.fx_rel, 100 * ref.fx_rel,
                  e.plane_deg, ref.plane_deg, e.plane_mm, ref.plane_mm, e.he_deg, ref.he_deg,
                  e.he_mm, ref.he_mm);
      // The bounds of CalibratesAllThreeAgainstTruth, met by both boards.
      for (const Errors& x : {e, ref}) {
        EXPECT_LT(x.fx_rel, 1e-3);
        EXPECT_LT(x.plane_deg, 0.1);
        EXPECT_LT(x.plane_mm, 0.2);
        EXPECT_LT(x.he_deg, 0.1);
        EXPECT_LT(x.he_mm, 0.6);
      }
    }
  }
}

// Single-image colour stripes on the twin (one colour photo per laser view, laser on and board
// lit; red and green lines): board found, stripe from the colour difference, all three stages
// within the bounds of CalibratesAllThreeAgainstTruth.
TEST(CalibrationStageColour, SingleImageColourStripesMatchTruth) {
  for (calib::LaserColour colour : {calib::LaserColour::kRed, calib::LaserColour::kGreen}) {
    const fs::path dir = test::freshTempPath("colour");
    sim::GenerateOptions g;
    g.directory = dir;
    g.seed = 5;
    g.single_image_colour = colour;
    ASSERT_TRUE(sim::generateCalibrationDataset(sim::defaultScenario(), g).valid);
    const calib::CalibrationDataset dataset = calib::readCalibrationDataset(dir);
    EXPECT_EQ(dataset.laser_colour, colour);
    int single = 0;
    for (const calib::Capture& c : dataset.captures) single += c.singleImage();
    EXPECT_EQ(single, 6);
    const calib::SensorModel truth = calib::readSensorModel(dir / "truth.yaml").model;
    const CalibrationImages images = loadCalibrationImages(dataset, GrayConversion::kRed);
    const CalibrationStageResult r = runCalibrationStage(dataset, images);
    ASSERT_TRUE(r.complete()) << r.camera_status.reason << r.plane_status.reason
                              << r.hand_eye_status.reason;
    EXPECT_EQ(r.camera.views.size(), 10u);
    EXPECT_LT(std::abs(r.model.camera.fx / truth.camera.fx - 1.0), 1e-3);
    const double plane_deg = radToDeg(calib::angleBetweenRad(r.model.laser_plane, truth.laser_plane));
    const double plane_mm = std::abs(r.model.laser_plane.distance_mm - truth.laser_plane.distance_mm);
    const PoseDifference he = poseDifference(r.model.T_end_cam, truth.T_end_cam);
    std::printf("[ measured ] %s line, one photo per view: plane %.4f deg, %.4f mm; hand-eye %.4f "
                "deg, %.3f mm\n",
                colour == calib::LaserColour::kRed ? "red" : "green", plane_deg, plane_mm,
                radToDeg(he.rotation_rad), he.translation_mm);
    EXPECT_LT(plane_deg, 0.1);
    EXPECT_LT(plane_mm, 0.2);
    EXPECT_LT(radToDeg(he.rotation_rad), 0.1);
    EXPECT_LT(he.translation_mm, 0.6);
    ASSERT_EQ(r.laser_views.size(), 6u);
    for (const LaserViewReport& lv : r.laser_views) {
      EXPECT_GT(lv.on_board, 100) << "view " << lv.view;
      // Masked to the board: every stripe point found lies on it.
      EXPECT_GE(lv.on_board + 2, lv.stripe_points) << "view " << lv.view;
    }
    fs::remove_all(dir);
  }
}

/// A ChArUco board larger than the twin camera's field of view (16 x 12 squares of 12 mm: 192 x
/// 144 mm, the image spans about 163 x 131 mm at pose I and 181 x 145 mm in step 2): every view
/// is cut by the image edge. One dataset for the tests below.
class CalibrationStageCharuco : public ::testing::Test {
 protected:
  static sim::Scenario scenario() {
    sim::Scenario s = sim::defaultScenario();
    s.board.charuco = true;
    s.board.square_cols = 16;
    s.board.square_rows = 12;
    s.board.square_mm = 12.0;
    s.board.marker_mm = 9.0;
    s.board.dictionary = "DICT_5X5_100";
    return s;
  }
  static void SetUpTestSuite() {
    dir_ = new fs::path(test::freshTempPath("charuco"));
    sim::GenerateOptions g;
    g.directory = *dir_;
    g.seed = 11;
    const sim::GenerateSummary summary = sim::generateCalibrationDataset(scenario(), g);
    ASSERT_TRUE(summary.valid) << summary.reason;
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_);
    delete dir_;
  }
  static fs::path* dir_;
};
fs::path* CalibrationStageCharuco::dir_ = nullptr;

// ChArUco with every view cut by the image edge: each view's identified corners (numbered by
// their ids) join Zhang's method, the hand-eye and the laser-plane fit (the stripe masked to the
// seen part of the board); all three agree with the twin's truth within the bounds of
// CalibratesAllThreeAgainstTruth.
TEST_F(CalibrationStageCharuco, ViewsCutByTheImageEdgeCalibrateAgainstTruth) {
  const calib::CalibrationDataset dataset = calib::readCalibrationDataset(*dir_);
  ASSERT_EQ(dataset.board.type, calib::BoardType::kCharuco);
  EXPECT_EQ(dataset.board.cols, 15);
  EXPECT_EQ(dataset.board.rows, 11);
  const calib::SensorModel truth = calib::readSensorModel(*dir_ / "truth.yaml").model;
  const CalibrationImages images = loadCalibrationImages(dataset, GrayConversion::kRed);
  const CalibrationStageResult r = runCalibrationStage(dataset, images);
  ASSERT_TRUE(r.complete()) << r.camera_status.reason << r.hand_eye_status.reason
                            << r.plane_status.reason;
  ASSERT_EQ(r.camera.views.size(), 10u) << calib::listSkippedViews(r.camera.skipped);
  const std::size_t whole = 15 * 11;
  int partial = 0;
  for (const calib::CalibratedView& v : r.camera.views) {
    ASSERT_EQ(v.feature_ids.size(), v.features_px.size());
    partial += v.feature_ids.size() < whole;
    std::printf("[ measured ] view %d: %zu of %zu corners, %.3f px rms\n", v.view,
                v.feature_ids.size(), whole, v.rms_px);
    EXPECT_LT(v.rms_px, 0.2) << "view " << v.view;
  }
  EXPECT_EQ(partial, 10);  // every view is cut
  ASSERT_TRUE(r.refined && r.refined->converged) << (r.refined ? r.refined->reason : "");
  const PoseDifference he = poseDifference(r.model.T_end_cam, truth.T_end_cam);
  const double plane_deg = radToDeg(calib::angleBetweenRad(r.model.laser_plane, truth.laser_plane));
  const double plane_mm = std::abs(r.model.laser_plane.distance_mm - truth.laser_plane.distance_mm);
  std::printf("[ measured ] ChArUco, views cut by the image edge: fx %.4f%%, fy %.4f%%, cx %.2f px, "
              "cy %.2f px; plane %.4f deg, %.4f mm; hand-eye %.4f deg, %.3f mm\n",
              100 * std::abs(r.model.camera.fx / truth.camera.fx - 1.0),
              100 * std::abs(r.model.camera.fy / truth.camera.fy - 1.0),
              r.model.camera.cx - truth.camera.cx, r.model.camera.cy - truth.camera.cy, plane_deg,
              plane_mm, radToDeg(he.rotation_rad), he.translation_mm);
  EXPECT_LT(std::abs(r.model.camera.fx / truth.camera.fx - 1.0), 1e-3);
  EXPECT_LT(std::abs(r.model.camera.fy / truth.camera.fy - 1.0), 1e-3);
  EXPECT_LT(plane_deg, 0.1);
  EXPECT_LT(plane_mm, 0.2);
  EXPECT_LT(radToDeg(he.rotation_rad), 0.1);
  EXPECT_LT(he.translation_mm, 0.6);
  ASSERT_EQ(r.laser_views.size(), 6u);
  for (const LaserViewReport& lv : r.laser_views) {
    EXPECT_GT(lv.on_board, 100) << "view " << lv.view;
    EXPECT_LT(lv.rms_mm, 0.1) << "view " << lv.view;
  }
}

// A second ChArUco scenario: another dictionary (DICT_4X4_100), the twin's 12 x 9 squares at
// 13 mm (156 x 117 mm with its margin about the image's width at pose I: 8 of the 10 views are
// cut by the image edge, seed 23), another seed: the same bounds against truth.
TEST(CalibrationStageCharucoScenarios, AnotherDictionaryAndBoardSizeCalibrateAgainstTruth) {
  sim::Scenario s = sim::defaultScenario();
  s.board.charuco = true;
  s.board.square_mm = 13.0;
  s.board.marker_mm = 9.5;
  s.board.dictionary = "DICT_4X4_100";
  s.board.min_corners = 10;
  const fs::path dir = test::freshTempPath("charuco4x4");
  sim::GenerateOptions g;
  g.directory = dir;
  g.seed = 23;
  ASSERT_TRUE(sim::generateCalibrationDataset(s, g).valid);
  const calib::CalibrationDataset dataset = calib::readCalibrationDataset(dir);
  EXPECT_EQ(dataset.board.min_corners, 10);
  const calib::SensorModel truth = calib::readSensorModel(dir / "truth.yaml").model;
  const CalibrationImages images = loadCalibrationImages(dataset, GrayConversion::kRed);
  const CalibrationStageResult r = runCalibrationStage(dataset, images);
  fs::remove_all(dir);
  ASSERT_TRUE(r.complete()) << r.camera_status.reason << r.hand_eye_status.reason
                            << r.plane_status.reason;
  EXPECT_EQ(r.camera.views.size(), 10u) << calib::listSkippedViews(r.camera.skipped);
  int partial = 0;
  for (const calib::CalibratedView& v : r.camera.views) partial += v.feature_ids.size() < 11u * 8u;
  const PoseDifference he = poseDifference(r.model.T_end_cam, truth.T_end_cam);
  const double plane_deg = radToDeg(calib::angleBetweenRad(r.model.laser_plane, truth.laser_plane));
  const double plane_mm = std::abs(r.model.laser_plane.distance_mm - truth.laser_plane.distance_mm);
  std::printf("[ measured ] ChArUco DICT_4X4_100, 13 mm squares: %d of 10 views partial; fx %.4f%%; "
              "plane %.4f deg, %.4f mm; hand-eye %.4f deg, %.3f mm\n",
              partial, 100 * std::abs(r.model.camera.fx / truth.camera.fx - 1.0), plane_deg,
              plane_mm, radToDeg(he.rotation_rad), he.translation_mm);
  EXPECT_GE(partial, 4);
  EXPECT_LT(std::abs(r.model.camera.fx / truth.camera.fx - 1.0), 1e-3);
  EXPECT_LT(plane_deg, 0.1);
  EXPECT_LT(plane_mm, 0.2);
  EXPECT_LT(radToDeg(he.rotation_rad), 0.1);
  EXPECT_LT(he.translation_mm, 0.6);
}

// A view with fewer identified corners than min_corners is skipped with its reason (not an
// error); the others calibrate.
TEST_F(CalibrationStageCharuco, ViewsWithTooFewCornersAreSkippedWithTheirReason) {
  calib::CalibrationDataset dataset = calib::readCalibrationDataset(*dir_);
  const CalibrationImages images = loadCalibrationImages(dataset, GrayConversion::kRed);
  // The corner counts of the views, then a threshold between the smallest and the largest.
  std::vector<std::size_t> counts;
  for (const GrayImage& im : images.board) {
    counts.push_back(calib::detectBoard(im.view(), dataset.board).feature_ids.size());
  }
  const auto [lo, hi] = std::minmax_element(counts.begin(), counts.end());
  ASSERT_LT(*lo, *hi);
  dataset.board.min_corners = static_cast<int>(*lo) + 1;
  const CalibrationStageResult r = runCalibrationStage(dataset, images);
  EXPECT_TRUE(r.camera_status.ok) << r.camera_status.reason;
  std::size_t expected_skipped = 0;
  for (std::size_t c : counts) expected_skipped += c < static_cast<std::size_t>(*lo) + 1;
  ASSERT_EQ(r.camera.skipped.size(), expected_skipped);
  for (const calib::SkippedView& s : r.camera.skipped) {
    EXPECT_EQ(s.problem, calib::ViewProblem::kWrongCount);
    EXPECT_NE(s.reason.find("ChArUco corners identified"), std::string::npos) << s.reason;
    EXPECT_NE(s.reason.find("min_corners is " + std::to_string(*lo + 1)), std::string::npos)
        << s.reason;
  }
  // A view without any marker (a blank image) is "not found".
  GrayImage blank(dataset.image_width, dataset.image_height);
  std::fill(blank.pixels.begin(), blank.pixels.end(), std::uint8_t{128});
  const calib::BoardDetection d = calib::detectBoard(blank.view(), dataset.board);
  EXPECT_FALSE(d.found);
  EXPECT_EQ(d.problem, calib::ViewProblem::kNotFound);
  EXPECT_NE(d.reason.find("no marker of DICT_5X5_100"), std::string::npos) << d.reason;
}

// laser_in_board_image with gray images: an error naming the captures.csv line and the image.
TEST_F(CalibrationStageTest, LaserInBoardImageWithGrayImagesIsAnError) {
  const fs::path copy = test::freshTempPath("graysingle");
  fs::copy(*dir_, copy, fs::copy_options::recursive);
  calib::CalibrationDataset dataset = calib::readCalibrationDataset(copy);
  {
    std::ofstream yaml(copy / "dataset.yaml", std::ios::app);
    yaml << "laser_in_board_image: true\n";
  }
  // The laser_image column must then be empty or the board image.
  std::string csv;
  {
    std::ifstream in(copy / "captures.csv");
    std::string line;
    while (std::getline(in, line)) {
      std::vector<std::string> f;
      std::size_t start = 0;
      for (std::size_t end; (end = line.find(',', start)) != std::string::npos; start = end + 1) {
        f.push_back(line.substr(start, end - start));
      }
      f.push_back(line.substr(start));
      if (f.size() > 2 && f[0] != "view") f[2].clear();
      for (std::size_t k = 0; k < f.size(); ++k) csv += (k ? "," : "") + f[k];
      csv += "\n";
    }
  }
  std::ofstream(copy / "captures.csv") << csv;
  dataset = calib::readCalibrationDataset(copy);
  try {
    loadCalibrationImages(dataset, GrayConversion::kRed);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("captures.csv"), std::string::npos) << e.what();
    EXPECT_EQ(e.field(), "board_image") << e.what();
    EXPECT_GT(e.line(), 1) << e.what();
    EXPECT_NE(std::string(e.what()).find("has no colour"), std::string::npos) << e.what();
  }
  fs::remove_all(copy);
}

TEST_F(CalibrationStageTest, NaNInTheDatasetFileNamesFileLineAndField) {
  const fs::path copy = test::freshTempPath("nanyaml");
  fs::copy(*dir_, copy, fs::copy_options::recursive);
  std::ifstream in(copy / "dataset.yaml");
  std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  in.close();
  const std::size_t at = text.find("square_mm:");
  ASSERT_NE(at, std::string::npos) << text;
  const std::size_t end = text.find('\n', at);
  text.replace(at, end - at, "square_mm: .nan");
  std::ofstream(copy / "dataset.yaml") << text;
  try {
    calib::readCalibrationDataset(copy);
    FAIL() << "expected InputError";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("dataset.yaml"), std::string::npos) << e.what();
    EXPECT_GT(e.line(), 0) << e.what();
    EXPECT_NE(std::string(e.what()).find("square_mm"), std::string::npos) << e.what();
  }
  fs::remove_all(copy);
}

}  // namespace
}  // namespace lscan::pipeline

namespace lscan::pipeline {
namespace {

// The robot's pose accuracy, estimated by the joint refinement from twin datasets whose robot
// reports its poses with 0.02 and 0.10 mm per axis (rotation scaled alike: 0.002 / 0.010 deg):
// from the default starting value (0.05 mm) the estimate comes within a factor 1.5 of the truth on
// every dataset, and the hand-eye errors stay within 4 of the stated sigmas.
TEST(CalibrationStageRobotAccuracy, TheRobotPoseNoiseIsEstimatedFromTheData) {
  for (const double robot_mm : {0.02, 0.10}) {
    for (std::uint64_t seed : {1u, 2u}) {
      sim::Scenario s = sim::defaultScenario();
      s.robot.pose_sigma_rad *= robot_mm / s.robot.pose_sigma_mm;
      s.robot.pose_sigma_mm = robot_mm;
      const fs::path dir = test::freshTempPath("robot" + std::to_string(seed));
      sim::GenerateOptions g;
      g.directory = dir;
      g.seed = seed;
      ASSERT_TRUE(sim::generateCalibrationDataset(s, g).valid);
      const calib::CalibrationDataset dataset = calib::readCalibrationDataset(dir);
      const calib::SensorModel truth = calib::readSensorModel(dir / "truth.yaml").model;
      const CalibrationImages images = loadCalibrationImages(dataset, GrayConversion::kRed);
      const CalibrationStageResult r = runCalibrationStage(dataset, images);
      fs::remove_all(dir);
      ASSERT_TRUE(r.refined && r.refined->converged && r.refined->has_covariance)
          << (r.refined ? r.refined->reason : "not run");
      const calib::JointRefinementResult& j = *r.refined;
      EXPECT_TRUE(j.robot_translation_estimated);
      const double ratio = j.robot_translation_sigma_mm / robot_mm;
      EXPECT_LT(std::max(ratio, 1.0 / ratio), 1.5) << robot_mm << " mm, seed " << seed;
      // One factor for both: the rotation keeps the starting ratio (0.005 deg per 0.05 mm).
      EXPECT_NEAR(j.robot_rotation_sigma_rad / s.robot.pose_sigma_rad, ratio, 1e-4 * ratio);
      const Eigen::Vector3d dt = r.model.T_end_cam.translation() - truth.T_end_cam.translation();
      for (int a = 0; a < 3; ++a) {
        EXPECT_LT(std::abs(dt[a]), 4.0 * j.sigmas.T_end_cam_translation_mm[a]) << a;
      }
      std::printf("[ measured ] robot %.2f mm, seed %d: estimated %.4f mm (redundancy %.1f + "
                  "%.1f); hand-eye error (%.3f, %.3f, %.3f) mm, 1 sigma (%.3f, %.3f, %.3f) mm\n",
                  robot_mm, static_cast<int>(seed), j.robot_translation_sigma_mm,
                  j.robot_translation_redundancy, j.robot_rotation_redundancy, dt.x(), dt.y(),
                  dt.z(), j.sigmas.T_end_cam_translation_mm.x(),
                  j.sigmas.T_end_cam_translation_mm.y(), j.sigmas.T_end_cam_translation_mm.z());
    }
  }
}

}  // namespace
}  // namespace lscan::pipeline
