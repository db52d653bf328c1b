// pose.yaml round trip, its bad inputs, and T_base_object from a twin truth.yaml.

#include "apps/pose_file.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <random>

#include "calib/input_error.hpp"

namespace lscan::apps {
namespace {

namespace fs = std::filesystem;

class PoseFileTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = fs::temp_directory_path() /
           ("lscan_pose_file_" + std::to_string(std::random_device{}()));
    fs::create_directories(dir_);
  }
  void TearDown() override { fs::remove_all(dir_); }
  fs::path write(const std::string& name, const std::string& text) {
    const fs::path p = dir_ / name;
    std::ofstream(p) << text;
    return p;
  }
  fs::path dir_;
};

Eigen::Isometry3d somePose() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(0.2, -0.4, 1).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(50.123456789, -200.5, 240.25);
  return T;
}

TEST_F(PoseFileTest, RoundTrip) {
  PoseRecord r;
  r.input = "scan/cloud.pcd";
  r.model = "models/prism.stl";
  r.T_base_object = somePose();
  r.fitness = 0.987;
  r.inlier_rmse_mm = 0.031;
  r.inlier_count = 12345;
  r.points = 20000;
  r.iterations = 17;
  r.condition_ratio = 0.05;
  r.information(0, 0) = 3.5;
  r.truth_T_base_object = somePose().inverse();
  r.truth_file = "scan/truth.yaml";
  const fs::path p = dir_ / "pose.yaml";
  writePoseFile(p, r);
  const PoseRecord back = readPoseFile(p);
  EXPECT_LT((back.T_base_object.matrix() - r.T_base_object.matrix()).norm(), 1e-12);
  ASSERT_TRUE(back.truth_T_base_object);
  EXPECT_LT((back.truth_T_base_object->matrix() - r.truth_T_base_object->matrix()).norm(), 1e-12);
  EXPECT_EQ(back.input, r.input);
  EXPECT_EQ(back.model, r.model);
  EXPECT_EQ(back.truth_file, r.truth_file);
  EXPECT_DOUBLE_EQ(back.fitness, r.fitness);
  EXPECT_EQ(back.inlier_count, r.inlier_count);
  EXPECT_EQ(back.points, r.points);
  EXPECT_EQ(back.iterations, r.iterations);
  // Nothing but the file itself is left in the directory (atomic write).
  EXPECT_EQ(std::distance(fs::directory_iterator(dir_), fs::directory_iterator()), 1);
}

TEST_F(PoseFileTest, WithoutTruth) {
  PoseRecord r;
  r.T_base_object = somePose();
  const fs::path p = dir_ / "pose.yaml";
  writePoseFile(p, r);
  EXPECT_FALSE(readPoseFile(p).truth_T_base_object);
}

TEST_F(PoseFileTest, BadFilesNameFileAndKey) {
  EXPECT_THROW(readPoseFile(dir_ / "missing.yaml"), InputError);
  const fs::path wrong = write("wrong.yaml", "%YAML:1.0\n---\nformat: lscan-sensor-model\n");
  try {
    readPoseFile(wrong);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "format");
    EXPECT_EQ(e.file(), wrong.string());
  }
  const fs::path no_pose = write("nopose.yaml", "%YAML:1.0\n---\nformat: lscan-pose\n");
  try {
    readPoseFile(no_pose);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "T_base_object");
  }
  const fs::path not_rigid = write("skew.yaml",
                                   "%YAML:1.0\n---\nformat: lscan-pose\nT_base_object: !!opencv-matrix\n"
                                   "   rows: 4\n   cols: 4\n   dt: d\n"
                                   "   data: [ 2., 0., 0., 1., 0., 1., 0., 2., 0., 0., 1., 3., 0., 0., 0., 1. ]\n");
  try {
    readPoseFile(not_rigid);
    FAIL();
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "T_base_object");
  }
  const fs::path garbage = write("garbage.yaml", "{{{ not yaml");
  EXPECT_THROW(readPoseFile(garbage), InputError);
}

TEST_F(PoseFileTest, TruthObjectPose) {
  const fs::path truth = write("truth.yaml",
                               "%YAML:1.0\n---\nformat: lscan-sim-truth\ndataset: scan\n"
                               "T_base_object: !!opencv-matrix\n   rows: 4\n   cols: 4\n   dt: d\n"
                               "   data: [ 0., -1., 0., 50., 1., 0., 0., -200., 0., 0., 1., 240., "
                               "0., 0., 0., 1. ]\n");
  const Eigen::Isometry3d T = readTruthObjectPose(truth);
  EXPECT_NEAR(T.translation().y(), -200.0, 1e-12);
  EXPECT_NEAR(T(1, 0), 1.0, 1e-12);
  const fs::path none = write("none.yaml", "%YAML:1.0\n---\ndataset: scan\n");
  EXPECT_THROW(readTruthObjectPose(none), InputError);
}

}  // namespace
}  // namespace lscan::apps
