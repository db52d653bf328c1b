// The covariance of a measured pose (registration/pose_covariance.hpp) on synthetic sweeps with
// known truth: a laser sheet swept over a part, one stripe per frame, one point per image line.
// Symmetric positive definite; a plane-only scan names its weak directions with large sigmas;
// sigma shrinks with more points and less noise; correlated residuals along a stripe are counted;
// the calibration and robot parts against re-registration by ICP; coverage over noisy scans; the
// covariance in pose.yaml.

#include "registration/pose_covariance.hpp"

#include <gtest/gtest.h>

#include <Eigen/Eigenvalues>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <limits>
#include <random>
#include <vector>

#include "apps/pose_file.hpp"
#include "calib/input_error.hpp"
#include "registration/icp.hpp"
#include "registration/model_sampling.hpp"
#include "registration/registration_model.hpp"
#include "registration/test_shapes.hpp"
#include "support/temp_dir.hpp"

namespace lscan::registration {
namespace {

constexpr double kDeg = 3.14159265358979323846 / 180.0;

/// A synthetic sweep: frame f's laser source at (0, y_f, 330) in the object frame, its sheet
/// tilted by 15 deg about x (normal (0, 1, tan 15deg)), rays fanned over +-9 deg across x (one
/// per line); the camera 80 mm behind the source (frame axes = object axes), T_end_cam fixed.
struct Sweep {
  std::vector<Eigen::Vector3d> points_base_mm;
  std::vector<std::uint32_t> frame;
  std::vector<std::uint16_t> line;
  std::vector<Eigen::Isometry3d> T_base_end;
  std::vector<std::int64_t> frame_t_ns;
  std::vector<Eigen::Isometry3d> T_base_cam;
  Eigen::Isometry3d T_end_cam = Eigen::Isometry3d::Identity();
  Eigen::Vector3d plane_normal_cam = Eigen::Vector3d::UnitY();
  double plane_distance_mm = 0.0;
};

Eigen::Isometry3d truePose() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(25 * kDeg, Eigen::Vector3d::UnitZ()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(50, -200, 240);
  return T;
}

/// Nearest hit of the ray o + s d (s > 0) on the mesh, NaN if none.
Eigen::Vector3d castRay(const TriangleMesh& mesh, const Eigen::Vector3d& o, const Eigen::Vector3d& d) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& f : mesh.faces) {
    const Eigen::Vector3d& a = mesh.vertices_mm[static_cast<std::size_t>(f[0])];
    const Eigen::Vector3d e1 = mesh.vertices_mm[static_cast<std::size_t>(f[1])] - a;
    const Eigen::Vector3d e2 = mesh.vertices_mm[static_cast<std::size_t>(f[2])] - a;
    const Eigen::Vector3d pv = d.cross(e2);
    const double det = e1.dot(pv);
    if (std::abs(det) < 1e-12) continue;
    const Eigen::Vector3d tv = o - a;
    const double u = tv.dot(pv) / det;
    if (u < 0 || u > 1) continue;
    const Eigen::Vector3d qv = tv.cross(e1);
    const double v = d.dot(qv) / det;
    if (v < 0 || u + v > 1) continue;
    const double s = e2.dot(qv) / det;
    if (s > 1e-9 && s < best) best = s;
  }
  return std::isfinite(best) ? Eigen::Vector3d(o + best * d)
                             : Eigen::Vector3d::Constant(std::numeric_limits<double>::quiet_NaN());
}

/// `frames` x `lines` rays over the mesh (sources at y from -115 to -15 mm); depth noise (along the camera ray)
/// white with `sigma_mm`, or AR(1) along each stripe with coefficient `phi`.
Sweep sweepOver(const TriangleMesh& mesh, int frames, int lines, double sigma_mm, double phi,
                std::uint64_t seed) {
  Sweep s;
  const Eigen::Isometry3d T = truePose();
  const double tb = std::tan(15 * kDeg);
  const Eigen::Vector3d n_obj = Eigen::Vector3d(0, 1, tb).normalized();
  s.plane_normal_cam = n_obj;                       // camera axes = object axes
  s.plane_distance_mm = n_obj.dot(Eigen::Vector3d(0, 80, 0));  // source - camera
  s.T_end_cam.translation() = Eigen::Vector3d(10, -20, 60);
  s.T_end_cam.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> gauss(0.0, 1.0);
  for (int f = 0; f < frames; ++f) {
    const double y = -115.0 + 100.0 * f / std::max(1, frames - 1);
    const Eigen::Vector3d source(40, y, 330), camera(40, y - 80, 330);
    Eigen::Isometry3d T_object_cam = Eigen::Isometry3d::Identity();
    T_object_cam.translation() = camera;
    const Eigen::Isometry3d T_base_cam = T * T_object_cam;
    s.T_base_cam.push_back(T_base_cam);
    s.T_base_end.push_back(T_base_cam * s.T_end_cam.inverse());
    s.frame_t_ns.push_back(static_cast<std::int64_t>(f) * 10'000'000);
    double ar = 0.0;
    for (int l = 0; l < lines; ++l) {
      const double a = (-9.0 + 18.0 * l / std::max(1, lines - 1)) * kDeg;
      const Eigen::Vector3d d = Eigen::Vector3d(std::tan(a), tb, -1.0).normalized();
      Eigen::Vector3d hit = castRay(mesh, source, d);
      if (!hit.allFinite() || hit.z() < 0.5) continue;  // the support is cropped
      ar = phi * ar + std::sqrt(1.0 - phi * phi) * gauss(rng);
      const double e = sigma_mm * (phi > 0.0 ? ar : gauss(rng));
      hit += e * (hit - camera).normalized();
      s.points_base_mm.push_back(T * hit);
      s.frame.push_back(static_cast<std::uint32_t>(f));
      s.line.push_back(static_cast<std::uint16_t>(l));
    }
  }
  return s;
}

ScanObservations observationsOf(const Sweep& s) {
  ScanObservations o;
  o.points_base_mm = s.points_base_mm;
  o.frame = s.frame;
  o.line = s.line;
  o.T_base_end = s.T_base_end;
  o.frame_t_ns = s.frame_t_ns;
  return o;
}

CalibrationUncertainty exactCalibration(const Sweep& s) {
  CalibrationUncertainty c;
  c.T_end_cam = s.T_end_cam;
  c.plane_normal_cam = s.plane_normal_cam;
  c.plane_distance_mm = s.plane_distance_mm;
  return c;
}

const RegistrationModel& modelOf(const TriangleMesh& mesh, int which) {
  static std::unique_ptr<RegistrationModel> models[3];
  auto& m = models[which];
  if (!m) m = std::make_unique<RegistrationModel>(sampleSurface(mesh, {.point_count = 50000}));
  return *m;
}
const TriangleMesh& prism() {
  static const TriangleMesh kMesh = test::makeNotchedPrism();
  return kMesh;
}
const RegistrationModel& prismModel() { return modelOf(prism(), 0); }

TEST(PoseCovariance, IsSymmetricPositiveDefiniteOnAConstrainedPart) {
  const Sweep s = sweepOver(prism(), 60, 120, 0.05, 0.0, 1);
  ASSERT_GT(s.points_base_mm.size(), 3000u);
  const PoseCovariance c = poseCovariance(prismModel(), truePose(), observationsOf(s), {},
                                          exactCalibration(s), {});
  ASSERT_TRUE(c.valid) << c.reason;
  EXPECT_LT((c.covariance - c.covariance.transpose()).cwiseAbs().maxCoeff(),
            1e-12 * c.covariance.cwiseAbs().maxCoeff());
  const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(c.covariance);
  EXPECT_GT(eig.eigenvalues().minCoeff(), 0.0);
  EXPECT_TRUE(c.warnings.empty()) << c.warnings.front();
  // White noise: the residual sigma is the noise's (along the normal, a little less) and the
  // correlation times are about 1.
  EXPECT_NEAR(c.residual_sigma_mm, 0.05, 0.015);
  EXPECT_LT(c.tau_line, 1.5);
  EXPECT_LT(c.tau_frame, 1.5);
  for (int a = 0; a < 3; ++a) EXPECT_LT(c.sigma(a), 0.05);
  EXPECT_EQ(c.robot.norm(), 0.0);
  EXPECT_EQ(c.calibration.norm(), 0.0);
}

TEST(PoseCovariance, APlaneOnlyScanNamesItsWeakDirectionsWithLargeSigmas) {
  // A thin plate: its cropped scan is the top face only, which fixes z, rx and ry alone.
  const TriangleMesh plate = test::makeBox(120, 120, 2);
  const Sweep s = sweepOver(plate, 40, 80, 0.05, 0.0, 2);
  ASSERT_GT(s.points_base_mm.size(), 1000u);
  const PoseCovariance c = poseCovariance(modelOf(plate, 1), truePose(), observationsOf(s), {},
                                          exactCalibration(s), {});
  ASSERT_TRUE(c.valid) << c.reason;
  ASSERT_GE(c.warnings.size(), 3u);
  int translations = 0, rotations = 0;
  for (const std::string& w : c.warnings) {
    EXPECT_NE(w.find("weak direction: "), std::string::npos) << w;
    translations += w.find("translation along") != std::string::npos;
    rotations += w.find("rotation about") != std::string::npos;
  }
  EXPECT_EQ(translations, 2);
  EXPECT_EQ(rotations, 1);
  // Along the plane and about its normal: as large as the part; across it: small.
  EXPECT_GT(c.sigma(0), 10.0);
  EXPECT_GT(c.sigma(1), 10.0);
  EXPECT_GT(c.sigma(5), 10 * kDeg);
  EXPECT_LT(c.sigma(2), 0.05);
  EXPECT_LT(c.sigma(3), 0.01 * kDeg * 10);
  EXPECT_LT(c.sigma(4), 0.01 * kDeg * 10);
}

TEST(PoseCovariance, DirectionsHeldOnlyByTheOutlinesOfFacesAreNamed) {
  // A box's top face seen to its edges and no wall (a sensor looking straight down): z, rx, ry
  // are held by the face; tx, ty and rz only by the nearest model samples' planes within a
  // sample spacing of the edges, which belong to the walls.
  const TriangleMesh box = test::makeBox(40, 30, 20);
  const Eigen::Isometry3d T = truePose();
  std::vector<Eigen::Vector3d> points, inner_points;
  std::vector<std::uint32_t> frame, inner_frame;
  std::vector<std::uint16_t> line, inner_line;
  for (int row = 0; row < 120; ++row) {
    for (int col = 0; col < 160; ++col) {
      const Eigen::Vector3d p(-19.9 + 39.8 * col / 159.0, -14.9 + 29.8 * row / 119.0, 20.0);
      points.push_back(T * p);
      frame.push_back(static_cast<std::uint32_t>(row));
      line.push_back(static_cast<std::uint16_t>(col));
      if (std::abs(p.x()) > 15.0 || std::abs(p.y()) > 10.0) continue;
      inner_points.push_back(T * p);
      inner_frame.push_back(static_cast<std::uint32_t>(row));
      inner_line.push_back(static_cast<std::uint16_t>(col));
    }
  }
  ScanObservations o;
  o.points_base_mm = points;
  o.frame = frame;
  o.line = line;
  const PoseCovariance c = poseCovariance(modelOf(box, 2), T, o, {}, {}, {});
  ASSERT_TRUE(c.valid) << c.reason;
  EXPECT_EQ(c.outline_directions, 3);
  int translations = 0, rotations = 0;
  for (const std::string& w : c.warnings) {
    if (w.find("held only by the outlines of faces") == std::string::npos) continue;
    translations += w.find("translation along") != std::string::npos;
    rotations += w.find("rotation about") != std::string::npos;
  }
  EXPECT_EQ(translations, 2);
  EXPECT_EQ(rotations, 1);
  // The top face alone away from its edges: weak directions in the ICP's words, no outline.
  ScanObservations inner;
  inner.points_base_mm = inner_points;
  inner.frame = inner_frame;
  inner.line = inner_line;
  const PoseCovariance ci = poseCovariance(modelOf(box, 2), T, inner, {}, {}, {});
  ASSERT_TRUE(ci.valid) << ci.reason;
  EXPECT_EQ(ci.outline_directions, 0);
  EXPECT_GE(ci.warnings.size(), 3u);
}

TEST(PoseCovariance, SigmaShrinksWithMorePointsAndLessNoise) {
  auto sigmaOf = [](int frames, int lines, double noise) {
    const Sweep s = sweepOver(prism(), frames, lines, noise, 0.0, 3);
    const PoseCovariance c = poseCovariance(prismModel(), truePose(), observationsOf(s), {},
                                            exactCalibration(s), {});
    EXPECT_TRUE(c.valid) << c.reason;
    return c.sigma;
  };
  const Vector6d base = sigmaOf(40, 80, 0.1);
  const Vector6d more = sigmaOf(80, 160, 0.1);  // 4 x the points
  // A quarter of the noise; the residuals keep the model's sampling (~0.01 mm) on top of it.
  const Vector6d quieter = sigmaOf(40, 80, 0.025);
  for (int a = 0; a < 6; ++a) {
    EXPECT_NEAR(more(a) / base(a), 0.5, 0.1) << "axis " << a;
    EXPECT_NEAR(quieter(a) / base(a), 0.25, 0.05) << "axis " << a;
  }
}

TEST(IntegratedCorrelationTime, MatchesAnAr1Sequence) {
  for (const double phi : {0.0, 0.5, 0.8}) {
    std::vector<double> rho;
    std::vector<long> pairs;
    for (int k = 1; k <= 400; ++k) {
      rho.push_back(std::pow(phi, k));
      pairs.push_back(1000);
    }
    EXPECT_NEAR(integratedCorrelationTime(rho, pairs), (1 + phi) / (1 - phi), 1e-6) << phi;
  }
  // A sequence that turns negative stops there; too few pairs stop it too.
  const std::vector<double> rho = {0.6, 0.3, -0.4, -0.2, 0.5, 0.5};
  const std::vector<long> pairs = {100, 100, 100, 100, 100, 100};
  // Gamma_0 = 1 + 0.6, Gamma_1 = 0.3 - 0.4 < 0: tau = -1 + 2 x 1.6.
  EXPECT_NEAR(integratedCorrelationTime(rho, pairs), 2.2, 1e-9);
  const std::vector<long> few = {10, 100, 100, 100, 100, 100};
  EXPECT_EQ(integratedCorrelationTime(rho, few), 1.0);
}

TEST(PoseCovariance, CorrelatedResidualsAlongAStripeAreCounted) {
  const double phi = 0.8;  // AR(1) along each stripe: tau = (1 + phi) / (1 - phi) = 9
  const Sweep white = sweepOver(prism(), 60, 160, 0.05, 0.0, 4);
  const Sweep correlated = sweepOver(prism(), 60, 160, 0.05, phi, 4);
  const PoseCovariance cw = poseCovariance(prismModel(), truePose(), observationsOf(white), {},
                                           exactCalibration(white), {});
  const PoseCovariance cc = poseCovariance(prismModel(), truePose(), observationsOf(correlated),
                                           {}, exactCalibration(correlated), {});
  ASSERT_TRUE(cw.valid && cc.valid);
  // The stripes break at the part's edges and the residual is the depth noise along the normal:
  // a little below 9.
  EXPECT_GT(cc.tau_line, 5.0);
  EXPECT_LT(cc.tau_line, 10.0);
  EXPECT_LT(cc.tau_frame, 1.5);
  EXPECT_NEAR(cc.effective_points, static_cast<double>(cc.points) / (cc.tau_line * cc.tau_frame),
              1e-6);
  EXPECT_GT(cc.sigma(2) / cw.sigma(2), 2.0);
}

/// The pose ICP finds for `points` from the truth.
Eigen::Isometry3d registered(const std::vector<Eigen::Vector3d>& points) {
  IcpOptions o;
  o.max_iterations = 200;
  const IcpResult r = alignScanToModel(prismModel(), points, truePose().inverse(), o);
  EXPECT_TRUE(r.converged) << r.reason;
  return r.T_model_scan.inverse();
}

TEST(PoseCovariance, CalibrationPartMatchesReRegistrationOfAMovedPlane) {
  const Sweep s = sweepOver(prism(), 60, 120, 0.0, 0.0, 5);
  CalibrationUncertainty cal = exactCalibration(s);
  cal.plane_distance_sigma_mm = 0.5;
  const PoseCovariance c = poseCovariance(prismModel(), truePose(), observationsOf(s), {}, cal, {});
  ASSERT_TRUE(c.valid && c.calibration_included);
  // The plane moved by its sigma: every point slides along its camera ray (x (d + s) / d).
  std::vector<Eigen::Vector3d> moved = s.points_base_mm;
  for (std::size_t i = 0; i < moved.size(); ++i) {
    const Eigen::Isometry3d& T_base_cam = s.T_base_cam[s.frame[i]];
    const Eigen::Vector3d x = T_base_cam.inverse() * moved[i];
    moved[i] = T_base_cam * (x * (s.plane_distance_mm + 0.5) / s.plane_distance_mm);
  }
  const Vector6d shift = poseErrorVector(registered(s.points_base_mm), registered(moved));
  // C_b = xi xi^T for the one parameter: |xi| per axis against ICP's shift.
  for (int a = 0; a < 6; ++a) {
    const double predicted = std::sqrt(c.calibration(a, a));
    EXPECT_NEAR(std::abs(shift(a)), predicted, 0.1 * predicted + (a < 3 ? 2e-3 : 5e-5))
        << "axis " << a;
  }
  EXPECT_GT(shift.head<3>().norm(), 0.1);  // the test moves the pose
}

TEST(PoseCovariance, RobotErrorCommonToTheSweepMovesThePoseByItsSigma) {
  const Sweep s = sweepOver(prism(), 40, 80, 0.05, 0.0, 6);
  RobotPoseNoise robot;
  robot.drift_translation_sigma_mm = 0.05;  // period 0: common to the sweep
  const PoseCovariance c = poseCovariance(prismModel(), truePose(), observationsOf(s), {},
                                          exactCalibration(s), robot);
  ASSERT_TRUE(c.valid);
  // A rigid shift of the cloud is the same shift of the pose, nothing else.
  const Eigen::Matrix3d rt = c.robot.topLeftCorner<3, 3>(), rr = c.robot.bottomRightCorner<3, 3>();
  EXPECT_LT((rt - 0.0025 * Eigen::Matrix3d::Identity()).norm(), 1e-6);
  EXPECT_LT(rr.norm(), 1e-12);
  // A rotation about the flange that drifts within the sweep tilts the cloud: a rotation error.
  RobotPoseNoise drift;
  drift.drift_rotation_sigma_rad = 0.003 * kDeg;
  drift.drift_period_s = 1.0;  // the sweep spans 0.4 s of it
  const PoseCovariance d = poseCovariance(prismModel(), truePose(), observationsOf(s), {},
                                          exactCalibration(s), drift);
  const Eigen::Matrix3d dr = d.robot.bottomRightCorner<3, 3>();
  EXPECT_GT(dr.trace(), 0.0);
}

TEST(PoseCovariance, TheTruePoseIsWithinTwoSigmaAsOftenAsStated) {
  // White noise, ICP from the truth, 40 scans: 95 % expected per axis; a loose band.
  std::array<int, 6> inside{};
  const int scans = 40;
  for (int k = 0; k < scans; ++k) {
    const Sweep s = sweepOver(prism(), 30, 60, 0.05, 0.0, 100 + k);
    const Eigen::Isometry3d T = registered(s.points_base_mm);
    const PoseCovariance c =
        poseCovariance(prismModel(), T, observationsOf(s), {}, exactCalibration(s), {});
    ASSERT_TRUE(c.valid);
    const Vector6d e = poseErrorVector(T, truePose());
    for (int a = 0; a < 6; ++a) inside[static_cast<std::size_t>(a)] += std::abs(e(a)) <= 2 * c.sigma(a);
  }
  for (int a = 0; a < 6; ++a) {
    EXPECT_GE(inside[static_cast<std::size_t>(a)], 32) << "axis " << a;  // >= 80 %
  }
}

TEST(PoseCovariance, CalibrationSigmasAreReadByName) {
  const CalibrationUncertainty c = calibrationSigmasFromNames(
      {{"T_end_cam_rx_rad", 1e-4}, {"T_end_cam_tz_mm", 0.2}, {"plane_normal_rad", 2e-4},
       {"plane_distance_mm", 0.03}, {"fx_px", 1.5}});
  EXPECT_EQ(c.T_end_cam_rotation_sigma_rad, Eigen::Vector3d(1e-4, 0, 0));
  EXPECT_EQ(c.T_end_cam_translation_sigma_mm, Eigen::Vector3d(0, 0, 0.2));
  EXPECT_EQ(c.plane_normal_sigma_rad, 2e-4);
  EXPECT_EQ(c.plane_distance_sigma_mm, 0.03);
  EXPECT_TRUE(c.any());
  EXPECT_FALSE(calibrationSigmasFromNames({}).any());
}

TEST(PoseFileCovariance, RoundTripsAndRejectsABadMatrix) {
  const std::filesystem::path dir = lscan::test::freshTempDir("pose_covariance");
  apps::PoseRecord record;
  record.input = "scan";
  record.model = "m.stl";
  Matrix6d C = Matrix6d::Identity() * 1e-4;
  C(0, 1) = C(1, 0) = 2e-5;
  record.covariance = C;
  record.covariance_warnings = {"weak direction: rotation about (0, 0, 1) [base frame]"};
  const auto path = dir / "pose.yaml";
  apps::writePoseFile(path, record);
  const apps::PoseRecord back = apps::readPoseFile(path);
  ASSERT_TRUE(back.covariance.has_value());
  EXPECT_LT((*back.covariance - C).cwiseAbs().maxCoeff(), 1e-15);
  EXPECT_EQ(back.covariance_warnings, record.covariance_warnings);
  std::ifstream in(path);
  const std::string text((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  EXPECT_NE(text.find("sigma:"), std::string::npos);
  EXPECT_NE(text.find("rz_deg"), std::string::npos);

  // An asymmetric covariance is refused, naming the key.
  apps::PoseRecord bad = record;
  (*bad.covariance)(0, 1) = 5e-5;
  apps::writePoseFile(dir / "bad.yaml", bad);
  try {
    apps::readPoseFile(dir / "bad.yaml");
    FAIL() << "accepted a bad covariance";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("covariance"), std::string::npos) << e.what();
  }
  std::filesystem::remove_all(dir);
}

}  // namespace
}  // namespace lscan::registration
