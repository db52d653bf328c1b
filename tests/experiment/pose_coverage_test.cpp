// The covariance in the pose experiment: the coverage table's counting against hand-made cases,
// and a short twin run whose every registered pose carries a valid covariance in its outputs.

#include <gtest/gtest.h>

#include <sstream>

#include "apps/experiment/pose_experiment.hpp"
#include "apps/experiment/pose_report.hpp"
#include "calib/pose.hpp"
#include "registration/mesh_io.hpp"
#include "sim/scenario.hpp"

namespace lscan::experiment {
namespace {

PositionMeasurement caseWithError(const registration::Vector6d& error, double sigma) {
  PositionMeasurement p;
  p.registered = true;
  p.T_base_object_true.translation() = Eigen::Vector3d(10, 20, 30);
  p.T_base_object = p.T_base_object_true;
  // T = T_true shifted back by the error: t = t_true - e_t, R = Exp(-e_r) R_true.
  p.T_base_object.translation() -= error.head<3>();
  const Eigen::Vector3d r = error.tail<3>();
  p.T_base_object.linear() =
      Eigen::AngleAxisd(-r.norm(), r.norm() > 0 ? Eigen::Vector3d(r.normalized())
                                                : Eigen::Vector3d::UnitZ())
          .toRotationMatrix() *
      p.T_base_object_true.linear();
  p.covariance.valid = true;
  p.covariance.sigma = registration::Vector6d::Constant(sigma);
  return p;
}

TEST(CoverageTable, CountsTheCasesWithinTwoSigmaPerAxis) {
  std::vector<PositionMeasurement> cases;
  registration::Vector6d e = registration::Vector6d::Zero();
  cases.push_back(caseWithError(e, 0.1));  // inside everywhere
  e(0) = 0.3;                              // tx at 3 sigma
  cases.push_back(caseWithError(e, 0.1));
  e.setZero();
  e(5) = -0.25;  // rz at 2.5 sigma
  cases.push_back(caseWithError(e, 0.1));
  PositionMeasurement not_registered = caseWithError(registration::Vector6d::Zero(), 0.1);
  not_registered.registered = false;
  cases.push_back(not_registered);  // not counted
  const CoverageTable t = coverageOf(cases);
  EXPECT_EQ(t.cases, 3);
  EXPECT_EQ(t.inside[0], 2);
  EXPECT_EQ(t.inside[1], 3);
  EXPECT_EQ(t.inside[5], 2);
  EXPECT_EQ(t.inside_all, 1);
  EXPECT_NEAR(t.share[0], 2.0 / 3.0, 1e-12);
  EXPECT_NEAR(t.rms_z[0], std::sqrt(9.0 / 3.0), 1e-6);
  EXPECT_NEAR(t.rms_z[5], std::sqrt(6.25 / 3.0), 1e-6);
  EXPECT_NEAR(t.median_sigma[2], 0.1, 1e-12);
  std::ostringstream text;
  printCoverageTable(t, text);
  EXPECT_NE(text.str().find("tx        2    66.7 %"), std::string::npos) << text.str();
  EXPECT_NE(coverageTableJson(t).find("\"axis\": \"rz\", \"inside\": 2"), std::string::npos);
}

TEST(CoverageTable, TwinRobotNoiseFollowsTheScenario) {
  sim::Scenario s = sim::defaultScenario();
  const registration::RobotPoseNoise n = twinRobotPoseNoise(s);
  EXPECT_NEAR(n.drift_translation_sigma_mm, s.scan.robot_drift_mm / std::sqrt(2.0), 1e-12);
  EXPECT_NEAR(n.drift_rotation_sigma_rad, degToRad(s.scan.robot_drift_deg) / std::sqrt(2.0),
              1e-15);
  EXPECT_EQ(n.drift_period_s, s.scan.robot_drift_period_s);
  s.imaging.noise_free = true;
  EXPECT_EQ(twinRobotPoseNoise(s).drift_translation_sigma_mm, 0.0);
}

TEST(PoseExperimentCovariance, EveryRegisteredPositionCarriesAValidCovariance) {
  const registration::TriangleMesh mesh =
      registration::loadMesh(std::string(LSCAN_SOURCE_DIR) + "/models/prism.stl");
  const sim::Scenario scenario = sim::defaultScenario();
  calib::SensorModel sensor;
  sensor.camera = scenario.camera.model;
  sensor.laser_plane = scenario.laser.plane;
  sensor.T_end_cam = scenario.T_end_cam;
  PoseExperimentOptions options;
  options.trials = 1;
  options.sweep_speed_mm_s = 150.0;
  // A stated calibration uncertainty: the calibration part is then included.
  options.calibration_sigmas = {{"T_end_cam_tx_mm", 0.05}, {"plane_distance_mm", 0.02}};
  const PoseExperimentResult r = runPoseExperiment(scenario, sensor, mesh, options);
  ASSERT_TRUE(r.complete) << r.reason;
  for (const PositionMeasurement& p : r.positions) {
    const registration::PoseCovariance& c = p.covariance;
    ASSERT_TRUE(c.valid) << c.reason;
    EXPECT_TRUE(c.calibration_included);
    for (int a = 0; a < 6; ++a) {
      EXPECT_TRUE(std::isfinite(c.sigma(a)) && c.sigma(a) > 0.0) << a;
      EXPECT_GT(c.registration(a, a), 0.0);
      EXPECT_GT(c.robot(a, a), 0.0);
    }
    EXPECT_GT(c.calibration.trace(), 0.0);
    // Stripe points are correlated along the stripe on the twin (speckle, blur).
    EXPECT_GT(c.tau_line, 1.0);
    EXPECT_LT(c.effective_points, static_cast<double>(c.points));
    // The robot's drift is the twin's: sigma(tz) at least its translation part's scale.
    EXPECT_GT(c.sigma(2), 0.5 * twinRobotPoseNoise(scenario).drift_translation_sigma_mm);
  }
  EXPECT_EQ(r.coverage.cases, 2);
  const std::string json = poseExperimentJson(r);
  EXPECT_NE(json.find("\"coverage_2sigma\": {\"cases\": 2"), std::string::npos);
  EXPECT_NE(json.find("\"covariance\": ["), std::string::npos);
  EXPECT_NE(json.find("\"rz_deg\""), std::string::npos);
  std::ostringstream text;
  printPoseExperiment(r, text);
  EXPECT_NE(text.str().find("coverage of the stated 2-sigma over 2"), std::string::npos);
  EXPECT_NE(text.str().find("1-sigma"), std::string::npos);
}

}  // namespace
}  // namespace lscan::experiment
