// The pose experiment (paper IV-D): relative errors against truth with known perturbations, the
// platform removal, a short run on the twin, and a failure (a scan of another object).

#include "apps/experiment/pose_experiment.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <random>

#include "calib/pose.hpp"
#include "registration/mesh_io.hpp"
#include "registration/test_shapes.hpp"
#include "sim/scenario.hpp"
#include "support/temp_dir.hpp"

namespace lscan::experiment {
namespace {

namespace fs = std::filesystem;

Eigen::Isometry3d platformPose(double angle_deg) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.translation() = Eigen::Vector3d(50.0, -200.0, 240.0);
  T.linear() = Eigen::AngleAxisd(degToRad(angle_deg), Eigen::Vector3d::UnitZ()).matrix();
  return T;
}

std::vector<PositionMeasurement> exactPositions(int count) {
  std::vector<PositionMeasurement> positions(count);
  for (int k = 0; k < count; ++k) {
    positions[k].position = k;
    positions[k].T_base_object_true = platformPose(30.0 + 10.0 * k);
    positions[k].T_base_object = positions[k].T_base_object_true;
    positions[k].registered = true;
  }
  return positions;
}

TEST(RelativeTrials, ExactMeasurementsGiveZeroErrorAndTheTrueTurn) {
  const std::vector<PositionMeasurement> positions = exactPositions(4);
  const std::vector<RelativeTrial> trials = compareConsecutivePositions(positions);
  ASSERT_EQ(trials.size(), 3u);
  for (const RelativeTrial& t : trials) {
    EXPECT_EQ(t.position_b, t.position_a + 1);
    // A platform turn about the object's own vertical axis is Rz(10 deg) in the object frame.
    const Eigen::Matrix3d Rz10 =
        Eigen::AngleAxisd(degToRad(10.0), Eigen::Vector3d::UnitZ()).matrix();
    EXPECT_LT((t.T_a_b_true.linear() - Rz10).norm(), 1e-12);
    EXPECT_LT(t.T_a_b_true.translation().norm(), 1e-9);
    EXPECT_LT(t.error.translation_norm_mm, 1e-9);
    EXPECT_LT(t.error.rotation_angle_rad, 1e-12);
  }
}

TEST(RelativeTrials, KnownPerturbationOfOnePoseIsRecovered) {
  std::vector<PositionMeasurement> positions = exactPositions(2);
  // Position 1 measured off by a known object-frame error: 0.2 deg about x, (0.1, -0.2, 0.3) mm.
  Eigen::Isometry3d delta = Eigen::Isometry3d::Identity();
  delta.linear() = Eigen::AngleAxisd(degToRad(0.2), Eigen::Vector3d::UnitX()).matrix();
  delta.translation() = Eigen::Vector3d(0.1, -0.2, 0.3);
  positions[1].T_base_object = positions[1].T_base_object_true * delta;
  const std::vector<RelativeTrial> trials = compareConsecutivePositions(positions);
  ASSERT_EQ(trials.size(), 1u);
  // T_a_b measured = T_a_b true * delta: the translation error is R_a_b t_delta (frame a), the
  // rotation error R_true^T R_measured = R_delta, i.e. Rot-X = 0.2 deg, Rot-Y = Rot-Z = 0.
  const Eigen::Vector3d expected_t =
      Eigen::AngleAxisd(degToRad(10.0), Eigen::Vector3d::UnitZ()) * delta.translation();
  EXPECT_LT((trials[0].error.translation_mm - expected_t).norm(), 1e-9);
  EXPECT_NEAR(trials[0].error.translation_norm_mm, delta.translation().norm(), 1e-9);
  EXPECT_NEAR(radToDeg(trials[0].error.rotation_zyx_rad.x()), 0.2, 1e-9);
  EXPECT_NEAR(trials[0].error.rotation_zyx_rad.y(), 0.0, 1e-12);
  EXPECT_NEAR(trials[0].error.rotation_zyx_rad.z(), 0.0, 1e-12);
}

TEST(RelativeTrials, ACommonBaseFrameErrorCancels) {
  // The same rigid error on every measurement (e.g. a hand-eye offset moving the whole cloud)
  // leaves the relative transforms exact: T_a^-1 E^-1 E T_b = T_a^-1 T_b.
  std::vector<PositionMeasurement> positions = exactPositions(3);
  const Eigen::Isometry3d E =
      isometryFromAxisAngle(Eigen::Vector3d(1.0, -2.0, 0.5), Eigen::Vector3d(0.01, 0.02, -0.03));
  for (auto& p : positions) p.T_base_object = E * p.T_base_object_true;
  for (const RelativeTrial& t : compareConsecutivePositions(positions)) {
    EXPECT_LT(t.error.translation_norm_mm, 1e-9);
    EXPECT_LT(t.error.rotation_angle_rad, 1e-9);
  }
}

TEST(RelativeTrials, UnregisteredPositionsDropTheirTrials) {
  std::vector<PositionMeasurement> positions = exactPositions(4);
  positions[2].registered = false;
  const std::vector<RelativeTrial> trials = compareConsecutivePositions(positions);
  ASSERT_EQ(trials.size(), 1u);
  EXPECT_EQ(trials[0].position_a, 0);
  EXPECT_EQ(trials[0].position_b, 1);
}

calib::SensorModel trueSensor(const sim::Scenario& s) {
  calib::SensorModel m;
  m.camera = s.camera.model;
  m.laser_plane = s.laser.plane;
  m.T_end_cam = s.T_end_cam;
  return m;
}

TEST(PoseExperiment, ShortRunOnTheTwinMeasuresTheTurns) {
  const sim::Scenario scenario = sim::defaultScenario();
  const registration::TriangleMesh mesh =
      registration::loadMesh(fs::path(LSCAN_SOURCE_DIR) / "models/prism.stl");
  PoseExperimentOptions options;
  options.trials = 2;
  options.sweep_speed_mm_s = 200.0;  // ~60 frames a position
  options.seed = 3;
  const fs::path dir = test::freshTempDir("pose");
  options.clouds_directory = dir;
  int calls = 0;
  const PoseExperimentResult r =
      runPoseExperiment(scenario, trueSensor(scenario), mesh, options, [&](int done, int total) {
        ++calls;
        EXPECT_EQ(total, 3);
        EXPECT_EQ(done, calls);
      });
  EXPECT_EQ(calls, 3);
  ASSERT_TRUE(r.complete) << r.reason;
  ASSERT_EQ(r.positions.size(), 3u);
  ASSERT_EQ(r.trials.size(), 2u);
  for (const PositionMeasurement& p : r.positions) {
    EXPECT_TRUE(p.registered) << p.reason;
    EXPECT_TRUE(p.measurement.support.found) << p.measurement.support.note;
    EXPECT_GT(p.measurement.points_used, 1000u);
    EXPECT_LT(p.measurement.points_used, static_cast<std::size_t>(p.cloud_points));
    EXPECT_NEAR(radToDeg(p.platform_angle_rad), 30.0 + 10.0 * p.position, 1e-9);
    EXPECT_TRUE(fs::is_regular_file(p.cloud_file)) << p.cloud_file;
    const PoseDifference d = poseDifference(p.T_base_object, p.T_base_object_true);
    EXPECT_LT(d.translation_mm, 0.5);
    EXPECT_LT(radToDeg(d.rotation_rad), 0.1);
  }
  // The bounds on the relative errors (mean Trans-E <= 0.5 mm, each Rot <= 0.1 deg).
  EXPECT_EQ(r.summary.trials, 2);
  EXPECT_LT(r.summary.mean_translation_norm_mm, 0.5);
  EXPECT_LT(radToDeg(r.summary.mean_abs_rotation_zyx_rad.maxCoeff()), 0.1);
  // Errors are against the true 10 deg turn, not against the measured one.
  for (const RelativeTrial& t : r.trials) {
    EXPECT_NEAR(radToDeg(rotationAngle(t.T_a_b_true.linear())), 10.0, 1e-9);
    const registration::RelativePoseError e =
        registration::relativePoseError(t.T_a_b_measured, t.T_a_b_true);
    EXPECT_EQ(e.translation_norm_mm, t.error.translation_norm_mm);
  }
  fs::remove_all(dir);
}

TEST(PoseExperiment, AScanOfAnotherObjectIsReportedNotRegistered) {
  const sim::Scenario scenario = sim::defaultScenario();
  PoseExperimentOptions options;
  options.trials = 1;
  options.sweep_speed_mm_s = 200.0;
  const PoseExperimentResult r = runPoseExperiment(scenario, trueSensor(scenario),
                                                   registration::test::makeNotchedPrism(), options);
  EXPECT_FALSE(r.complete);
  EXPECT_TRUE(r.trials.empty());
  for (const PositionMeasurement& p : r.positions) {
    EXPECT_FALSE(p.registered);
    EXPECT_EQ(p.reason.rfind("registration: ", 0), 0u) << p.reason;
  }
  EXPECT_EQ(r.reason.rfind("position 0: registration: ", 0), 0u) << r.reason;
}

}  // namespace
}  // namespace lscan::experiment
