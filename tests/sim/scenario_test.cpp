// The scenario: the paper's numbers as defaults, the YAML reader, and its errors.
#include "sim/scenario.hpp"

#include <gtest/gtest.h>

#include <filesystem>

#include "calib/input_error.hpp"
#include "calib/laser_plane.hpp"

namespace lscan::sim {
namespace {

TEST(Scenario, DefaultsAreThePapersRig) {
  const Scenario s = defaultScenario();
  EXPECT_EQ(s.camera.model.width, 1280);
  EXPECT_EQ(s.camera.model.height, 1024);
  EXPECT_DOUBLE_EQ(s.camera.model.fx, 2545.694);  // eq. (18)
  EXPECT_DOUBLE_EQ(s.camera.model.fy, 2545.396);
  EXPECT_DOUBLE_EQ(s.camera.model.skew, 0.005);
  EXPECT_DOUBLE_EQ(s.camera.model.distortion[0], -0.08);
  const auto paper = calib::paperFormFromPlane(s.laser.plane);  // eq. (19)
  ASSERT_TRUE(paper);
  EXPECT_NEAR(paper->l1, 0.020, 1e-12);
  EXPECT_NEAR(paper->l2, 5.269, 1e-12);
  EXPECT_NEAR(paper->l3_mm, 167.335, 1e-9);
  // eq. (20) re-orthonormalised: a rotation within 1e-3 of the printed matrix.
  const Eigen::Matrix3d R = s.T_end_cam.linear();
  EXPECT_NEAR((R.transpose() * R - Eigen::Matrix3d::Identity()).norm(), 0.0, 1e-12);
  EXPECT_NEAR(R.determinant(), 1.0, 1e-12);
  EXPECT_NEAR(R(0, 0), -0.7009, 1e-3);
  EXPECT_NEAR(R(2, 2), 0.9998, 1e-3);
  EXPECT_DOUBLE_EQ(s.T_end_cam.translation().x(), 141.8965);
  // The emitter lies on the laser plane.
  EXPECT_NEAR(s.laser.plane.normal_cam.dot(s.laser.origin_cam_mm) - s.laser.plane.distance_mm, 0.0,
              1e-12);
}

TEST(Scenario, PaperFileEqualsDefaults) {
  const Scenario f =
      readScenario(std::filesystem::path(LSCAN_SOURCE_DIR) / "config" / "scenario-paper.yaml");
  const Scenario d = defaultScenario();
  EXPECT_DOUBLE_EQ(f.camera.model.fx, d.camera.model.fx);
  EXPECT_DOUBLE_EQ(f.camera.model.cy, d.camera.model.cy);
  for (int i = 0; i < 5; ++i)
    EXPECT_DOUBLE_EQ(f.camera.model.distortion[i], d.camera.model.distortion[i]);
  EXPECT_NEAR((f.laser.plane.normal_cam - d.laser.plane.normal_cam).norm(), 0.0, 1e-15);
  EXPECT_NEAR((f.T_end_cam.matrix() - d.T_end_cam.matrix()).norm(), 0.0, 1e-12);
  EXPECT_NEAR((f.laser.origin_cam_mm - d.laser.origin_cam_mm).norm(), 0.0, 1e-9);
  EXPECT_NEAR(f.robot.pose_sigma_rad, d.robot.pose_sigma_rad, 1e-15);
  EXPECT_EQ(f.imaging.supersampling, d.imaging.supersampling);
  EXPECT_EQ(f.imaging.noise_free, d.imaging.noise_free);
  EXPECT_DOUBLE_EQ(f.procedure.step2_rotation_deg, d.procedure.step2_rotation_deg);
}

TEST(Scenario, OverridesOnlyTheGivenKeys) {
  const Scenario s = parseScenario(
      "camera:\n  fx: 2000\nimaging:\n  noise_free: true\nrobot:\n  pose_sigma_deg: 0.01\n"
      "laser:\n  plane_paper: [0, 4, 150]\n");
  EXPECT_DOUBLE_EQ(s.camera.model.fx, 2000.0);
  EXPECT_DOUBLE_EQ(s.camera.model.fy, 2545.396);
  EXPECT_TRUE(s.imaging.noise_free);
  EXPECT_NEAR(s.robot.pose_sigma_rad, 0.01 * 3.14159265358979 / 180.0, 1e-12);
  const auto paper = calib::paperFormFromPlane(s.laser.plane);
  ASSERT_TRUE(paper);
  EXPECT_NEAR(paper->l2, 4.0, 1e-12);
  // The default emitter was moved onto the new plane.
  EXPECT_NEAR(s.laser.plane.normal_cam.dot(s.laser.origin_cam_mm) - s.laser.plane.distance_mm, 0.0,
              1e-12);
}

TEST(Scenario, UnknownKeyIsAnErrorNamingIt) {
  try {
    parseScenario("camera:\n  fx: 2000\n  fxx: 1\n", "s.yaml");
    FAIL() << "no error";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "camera.fxx");
    EXPECT_EQ(e.line(), 3);
    EXPECT_EQ(e.file(), "s.yaml");
  }
  EXPECT_THROW(parseScenario("cameras: {}\n"), InputError);
}

TEST(Scenario, BadValuesAreErrors) {
  EXPECT_THROW(parseScenario("camera:\n  fx: abc\n"), InputError);
  EXPECT_THROW(parseScenario("camera:\n  distortion: [1, 2]\n"), InputError);
  EXPECT_THROW(parseScenario("camera:\n  fx: -1\n"), InputError);
  EXPECT_THROW(parseScenario("imaging:\n  supersampling: 0\n"), InputError);
  EXPECT_THROW(parseScenario("camera: [1, 2]\n"), InputError);
  EXPECT_THROW(parseScenario("camera:\n  fx: [1\n"), InputError);  // YAML syntax
  EXPECT_THROW(readScenario("/nonexistent/scenario.yaml"), InputError);
}

}  // namespace
}  // namespace lscan::sim
