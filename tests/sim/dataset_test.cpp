// The written datasets: read back with lscan's own readers, truth.yaml read with cv::FileStorage,
// poses composing, reported poses deviating as configured, and output fixed by the seed.
#include <gtest/gtest.h>
#include <unistd.h>

#include <Eigen/Core>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <sstream>

#include "calib/calibration_dataset.hpp"
#include "calib/pose.hpp"
#include "sim/dataset_generator.hpp"
#include "sim/procedure.hpp"
#include "sim/ur5_kinematics.hpp"
#include "support/temp_dir.hpp"

namespace lscan::sim {
namespace {

namespace fs = std::filesystem;

std::string fileBytes(const fs::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::ostringstream s;
  s << in.rdbuf();
  return s.str();
}

Eigen::Matrix4d readMatrix(const cv::FileNode& n) {
  cv::Mat m;
  n >> m;
  EXPECT_EQ(m.rows, 4);
  EXPECT_EQ(m.cols, 4);
  Eigen::Matrix4d M;
  cv::cv2eigen(m, M);
  return M;
}

class Datasets : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_a_ = new fs::path(lscan::test::freshTempPath("a"));
    dir_b_ = new fs::path(lscan::test::freshTempPath("b"));
    GenerateOptions o;
    o.seed = 9;
    o.directory = *dir_a_;
    long calls = 0;
    o.progress = [&](long done, long total) {
      ++calls;
      EXPECT_LE(done, total);
    };
    summary_ = generateCalibrationDataset(defaultScenario(), o);
    progress_calls_ = calls;
    o.directory = *dir_b_;
    o.progress = nullptr;
    generateCalibrationDataset(defaultScenario(), o);
  }
  static void TearDownTestSuite() {
    fs::remove_all(*dir_a_);
    fs::remove_all(*dir_b_);
    delete dir_a_;
    delete dir_b_;
  }
  static fs::path* dir_a_;
  static fs::path* dir_b_;
  static GenerateSummary summary_;
  static long progress_calls_;
};
fs::path* Datasets::dir_a_ = nullptr;
fs::path* Datasets::dir_b_ = nullptr;
GenerateSummary Datasets::summary_;
long Datasets::progress_calls_ = 0;

TEST_F(Datasets, CalibrationReadsBackAsThePapersSixteenImages) {
  ASSERT_TRUE(summary_.valid) << summary_.reason;
  EXPECT_EQ(summary_.views, 10);
  EXPECT_EQ(summary_.images, 16);
  EXPECT_EQ(progress_calls_, 16);
  const calib::CalibrationDataset d = calib::readCalibrationDataset(*dir_a_);
  ASSERT_EQ(d.captures.size(), 10u);
  EXPECT_EQ(d.board.cols, 11);
  EXPECT_EQ(d.board.rows, 8);
  EXPECT_DOUBLE_EQ(d.board.spacing_mm, 10.0);
  EXPECT_EQ(d.image_width, 1280);
  int laser = 0;
  for (const calib::Capture& c : d.captures) {
    EXPECT_TRUE(fs::exists(*dir_a_ / c.board_image));
    laser += c.laser_image.empty() ? 0 : 1;
    ASSERT_TRUE(c.T_base_end);
    EXPECT_EQ(c.target, c.view < 4 ? c.view : 4);
  }
  EXPECT_EQ(laser, 6);
}

TEST_F(Datasets, TruthComposesAndMatchesTheCsvPoses) {
  cv::FileStorage fs((*dir_a_ / "truth.yaml").string(), cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  EXPECT_EQ(static_cast<std::string>(fs["dataset"]), "calibration");
  cv::Mat K, T_end_cam_cv;
  fs["camera_matrix"] >> K;
  EXPECT_DOUBLE_EQ(K.at<double>(0, 0), 2545.694);
  fs["T_end_cam"] >> T_end_cam_cv;
  Eigen::Matrix4d M;
  cv::cv2eigen(T_end_cam_cv, M);
  Eigen::Isometry3d T_end_cam;
  T_end_cam.matrix() = M;
  const calib::CalibrationDataset d = calib::readCalibrationDataset(*dir_a_);
  const cv::FileNode views = fs["views"];
  ASSERT_EQ(views.size(), 10u);
  Eigen::Matrix4d step2_board = Eigen::Matrix4d::Zero();
  int k = 0;
  for (const cv::FileNode& v : views) {
    Eigen::Isometry3d T_base_end, T_cam_target, T_base_target, T_reported;
    T_base_end.matrix() = readMatrix(v["T_base_end"]);
    T_cam_target.matrix() = readMatrix(v["T_cam_target"]);
    T_base_target.matrix() = readMatrix(v["T_base_target"]);
    T_reported.matrix() = readMatrix(v["T_base_end_reported"]);
    // Eq. (2) exactly for true poses.
    EXPECT_LT(((T_base_end * T_end_cam * T_cam_target).matrix() - T_base_target.matrix()).norm(),
              1e-9);
    if (static_cast<int>(v["target"]) == 4) {
      if (step2_board.isZero()) step2_board = T_base_target.matrix();
      EXPECT_LT((T_base_target.matrix() - step2_board).norm(), 1e-9);
    }
    // The CSV carries the reported pose (to text precision) and it is off by the robot's error.
    const PoseDifference csv = poseDifference(*d.captures[k].T_base_end, T_reported);
    EXPECT_LT(csv.translation_mm, 1e-9);
    EXPECT_LT(csv.rotation_rad, 1e-12);
    const PoseDifference err = poseDifference(T_base_end, T_reported);
    EXPECT_GT(err.translation_mm, 1e-4);
    EXPECT_LT(err.translation_mm, 0.5);  // 0.05 mm per axis: ~10 sigma
    EXPECT_LT(err.rotation_rad, degToRad(0.05));
    // The true pose is the forward kinematics of the recorded joints.
    std::vector<double> q;
    v["joints_rad"] >> q;
    ASSERT_EQ(q.size(), 6u);
    const Eigen::Isometry3d fk = ur5Forward(Ur5Dh{}, {q[0], q[1], q[2], q[3], q[4], q[5]});
    EXPECT_LT((fk.matrix() - T_base_end.matrix()).norm(), 1e-9);
    ++k;
  }
}

TEST_F(Datasets, ReportedPosesPutTheFixedBoardInOnePlaceUpToTheRobotNoise) {
  // Step 2: the board stays put while the robot moves. T_base_end (as captures.csv reports it) *
  // T_end_cam * T_cam_target (truth) gives the board pose of each view: the same pose, scattered
  // only by the reported pose's error (0.05 mm per axis, plus 0.005 deg per axis acting on the
  // ~400 mm lever from the flange to the board).
  cv::FileStorage fs((*dir_a_ / "truth.yaml").string(), cv::FileStorage::READ);
  ASSERT_TRUE(fs.isOpened());
  Eigen::Isometry3d T_end_cam;
  T_end_cam.matrix() = readMatrix(fs["T_end_cam"]);
  const calib::CalibrationDataset d = calib::readCalibrationDataset(*dir_a_);
  const Scenario s = defaultScenario();
  std::vector<Eigen::Isometry3d> boards;
  Eigen::Isometry3d T_base_target_true;
  int k = 0;
  double max_lever_mm = 0.0;
  for (const cv::FileNode& v : fs["views"]) {
    Eigen::Isometry3d T_cam_target;
    T_cam_target.matrix() = readMatrix(v["T_cam_target"]);
    if (static_cast<int>(v["target"]) == 4) {
      T_base_target_true.matrix() = readMatrix(v["T_base_target"]);
      boards.push_back(*d.captures[k].T_base_end * T_end_cam * T_cam_target);
      max_lever_mm = std::max(max_lever_mm, (T_end_cam * T_cam_target).translation().norm());
    }
    ++k;
  }
  ASSERT_EQ(boards.size(), 6u);
  // Per axis sigma of the board origin: translation noise plus rotation noise times the lever.
  const double sigma_axis_mm =
      std::hypot(s.robot.pose_sigma_mm, s.robot.pose_sigma_rad * max_lever_mm);
  double sum2 = 0.0;
  for (const Eigen::Isometry3d& T : boards) {
    const PoseDifference e = poseDifference(T_base_target_true, T);
    EXPECT_LT(e.translation_mm, 5.0 * std::sqrt(3.0) * sigma_axis_mm);
    EXPECT_LT(e.rotation_rad, 5.0 * std::sqrt(3.0) * s.robot.pose_sigma_rad);
    sum2 += e.translation_mm * e.translation_mm;
  }
  // The scatter is the stated noise, not zero and not more: rms of 3-D errors ~ sqrt(3) sigma.
  const double rms = std::sqrt(sum2 / boards.size());
  EXPECT_GT(rms, 0.3 * std::sqrt(3.0) * s.robot.pose_sigma_mm);
  EXPECT_LT(rms, 2.5 * std::sqrt(3.0) * sigma_axis_mm);
}

TEST_F(Datasets, SameSeedSameBytes) {
  for (const auto& entry : fs::recursive_directory_iterator(*dir_a_)) {
    if (!entry.is_regular_file()) continue;
    const fs::path rel = fs::relative(entry.path(), *dir_a_);
    EXPECT_EQ(fileBytes(entry.path()), fileBytes(*dir_b_ / rel)) << rel;
  }
}

TEST(DatasetsVerification, FourViewsReadBack) {
  const fs::path dir = lscan::test::freshTempPath("verification");
  GenerateOptions o;
  o.seed = 3;
  o.directory = dir;
  Scenario s = defaultScenario();
  s.imaging.noise_free = true;
  const GenerateSummary sum = generateVerificationDataset(s, o);
  ASSERT_TRUE(sum.valid) << sum.reason;
  EXPECT_EQ(sum.images, 8);
  const calib::CalibrationDataset d = calib::readCalibrationDataset(dir);
  ASSERT_EQ(d.captures.size(), 4u);
  const ProcedurePlan plan = planVerification(s);
  for (std::size_t k = 0; k < 4; ++k) {
    EXPECT_FALSE(d.captures[k].laser_image.empty());
    // Noise-free: the reported pose is the true one.
    const PoseDifference e = poseDifference(*d.captures[k].T_base_end, plan.views[k].T_base_end);
    EXPECT_LT(e.translation_mm, 1e-9);
  }
  fs::remove_all(dir);
}

TEST(ReportedPoses, DeviateByTheConfiguredSigma) {
  const Scenario s = defaultScenario();
  const Eigen::Isometry3d T = isometryFromAxisAngle({100, 200, 300}, {0.1, 2.0, -0.3});
  Eigen::Vector3d sum2_t = Eigen::Vector3d::Zero(), sum2_r = Eigen::Vector3d::Zero();
  constexpr int kN = 4000;
  for (int i = 0; i < kN; ++i) {
    const Eigen::Isometry3d R = reportedStaticPose(s, T, 1, i);
    const Eigen::Vector3d dt = R.translation() - T.translation();
    const Eigen::Vector3d dw = rotationVector(R.linear() * T.linear().transpose());
    sum2_t += dt.cwiseProduct(dt);
    sum2_r += dw.cwiseProduct(dw);
  }
  for (int a = 0; a < 3; ++a) {
    EXPECT_NEAR(std::sqrt(sum2_t[a] / kN), s.robot.pose_sigma_mm, 0.05 * s.robot.pose_sigma_mm);
    EXPECT_NEAR(std::sqrt(sum2_r[a] / kN), s.robot.pose_sigma_rad, 0.05 * s.robot.pose_sigma_rad);
  }
  // Same seed and pose id: the same error.
  EXPECT_EQ(reportedStaticPose(s, T, 1, 5).matrix(), reportedStaticPose(s, T, 1, 5).matrix());
}

}  // namespace
}  // namespace lscan::sim
