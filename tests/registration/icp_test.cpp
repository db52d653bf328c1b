// Point-to-plane ICP: convergence to the truth from perturbed starts, robustness, failure reports.

#include "registration/icp.hpp"

#include <gtest/gtest.h>
#include <time.h>

#include <algorithm>
#include <chrono>
#include <cstdio>
#include <ctime>
#include <random>

#include "icp_fixture.hpp"

namespace lscan::registration {
namespace {

using test::maxDisplacementMm;
using test::perturbed;
using test::prismModel;
using test::transformed;

constexpr double kDeg = 3.14159265358979323846 / 180.0;

double threadCpuMs() {
  timespec t{};
  clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return 1e3 * static_cast<double>(t.tv_sec) + 1e-6 * static_cast<double>(t.tv_nsec);
}

/// A scan made of every other model point: at the truth every scan point is a model point.
std::vector<Eigen::Vector3d> exactScan(const Eigen::Isometry3d& T_model_scan) {
  const auto& points = prismModel().cloud.points_mm;
  std::vector<Eigen::Vector3d> scan;
  const Eigen::Isometry3d T_scan_model = T_model_scan.inverse();
  for (size_t i = 0; i < points.size(); i += 2) scan.push_back(T_scan_model * points[i]);
  return scan;
}

Eigen::Isometry3d someTruth() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.7, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T.translation() = Eigen::Vector3d(-350.0, 120.0, 410.0);
  return T;
}

/// Tolerances far below the 1e-6 mm the noise-free tests check.
IcpOptions tight() {
  IcpOptions options;
  options.translation_tolerance_mm = 1e-8;
  options.rotation_tolerance_rad = 1e-10;
  return options;
}

class IcpConvergence : public ::testing::TestWithParam<bool> {};

TEST_P(IcpConvergence, ReachesTheTruthFromPerturbedStarts) {
  const bool inverse = GetParam();
  const auto& prism = prismModel();
  const Eigen::Isometry3d truth = inverse ? someTruth().inverse() : someTruth();
  const std::vector<Eigen::Vector3d> scan = exactScan(truth);
  std::mt19937_64 rng(inverse ? 21 : 20);
  const Eigen::Vector3d centre = prism.model.centroid_mm();
  for (int trial = 0; trial < 6; ++trial) {
    const double angle = (trial % 3 + 1) * 5.0 / 3.0 * kDeg;  // up to 5 deg
    const double shift = 5.0 * (trial / 3 + 1) / 2.0;         // up to 5 mm
    const Eigen::Isometry3d guess = perturbed(truth, rng, angle, shift, centre);
    ASSERT_GT(maxDisplacementMm(guess, truth, prism.mesh), 2.0);
    const IcpResult r = alignScanToModel(prism.model, scan, guess, tight());
    EXPECT_TRUE(r.registered) << r.reason;
    EXPECT_TRUE(r.converged);
    EXPECT_LT(maxDisplacementMm(r.T_model_scan, truth, prism.mesh), 1e-6)
        << "trial " << trial << " after " << r.iterations << " iterations";
    EXPECT_EQ(r.inlier_count, static_cast<int>(scan.size()));
    EXPECT_DOUBLE_EQ(r.fitness, 1.0);
    EXPECT_LT(r.inlier_rmse_mm, 1e-5);  // measured before the last step, which is < tolerance
    EXPECT_GT(r.condition_ratio, 1e-2);
  }
}
INSTANTIATE_TEST_SUITE_P(ForwardAndInverse, IcpConvergence, ::testing::Values(false, true));

TEST(Icp, InformationIsTheSumOfPointToPlaneJacobiansAboutTheModelOrigin) {
  const auto& prism = prismModel();
  const Eigen::Isometry3d truth = someTruth();
  const std::vector<Eigen::Vector3d> scan = exactScan(truth);
  std::mt19937_64 rng(3);
  const IcpResult r = alignScanToModel(
      prism.model, scan, perturbed(truth, rng, 2 * kDeg, 2.0, prism.model.centroid_mm()), tight());
  ASSERT_TRUE(r.registered) << r.reason;
  // At the truth each scan point sits on its own model point (weight 1, residual 0).
  Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
  const auto& model_points = prism.cloud.points_mm;
  for (size_t i = 0, k = 0; i < model_points.size(); i += 2, ++k) {
    Eigen::Matrix<double, 6, 1> J;
    J << model_points[i].cross(prism.cloud.normals[i]), prism.cloud.normals[i];
    H += J * J.transpose();
    (void)k;
  }
  EXPECT_LT((r.information - H).norm(), 1e-6 * H.norm());
}

TEST(Icp, SerialAndParallelAgree) {
  const auto& prism = prismModel();
  const Eigen::Isometry3d truth = someTruth();
  const std::vector<Eigen::Vector3d> scan = exactScan(truth);
  std::mt19937_64 rng(4);
  const Eigen::Isometry3d guess = perturbed(truth, rng, 4 * kDeg, 4.0, prism.model.centroid_mm());
  IcpOptions serial;
  serial.execution = Execution::kSerial;
  const IcpResult a = alignScanToModel(prism.model, scan, guess, serial);
  const IcpResult b = alignScanToModel(prism.model, scan, guess);
  std::printf("[ condition ] whole-part scan: eigenvalue ratio %.3g\n", b.condition_ratio);
  ASSERT_TRUE(a.registered && b.registered);
  EXPECT_EQ(a.inlier_count, b.inlier_count);
  EXPECT_LT(maxDisplacementMm(a.T_model_scan, b.T_model_scan, prism.mesh), 1e-9);
}

TEST(Icp, RobustKernelRejectsTwentyPercentOutliers) {
  const auto& prism = prismModel();
  const Eigen::Isometry3d truth = someTruth();
  const Eigen::Isometry3d T_scan_model = truth.inverse();
  std::mt19937_64 rng(5);
  std::normal_distribution<double> noise(0.0, 0.02);
  std::uniform_real_distribution<double> offset(0.4, 3.0), unit(0.0, 1.0);
  const auto& points = prism.cloud.points_mm;
  const auto& normals = prism.cloud.normals;
  std::vector<Eigen::Vector3d> scan;
  for (size_t i = 1; i < points.size(); i += 2)
    scan.push_back(T_scan_model *
                   (points[i] + Eigen::Vector3d(noise(rng), noise(rng), noise(rng))));
  const size_t inliers = scan.size();
  const size_t outliers = inliers / 4;  // 20 % of the final scan
  for (size_t k = 0; k < outliers; ++k) {
    const size_t i = static_cast<size_t>(unit(rng) * static_cast<double>(points.size() - 1));
    Eigen::Vector3d p;
    if (k % 2 == 0) {  // one-sided shell off the surface (reflections): biases plain least squares
      p = points[i] + offset(rng) * normals[i];
    } else {  // clutter anywhere around the part
      p = Eigen::Vector3d(-20 + 120 * unit(rng), -20 + 90 * unit(rng), -20 + 70 * unit(rng));
    }
    scan.push_back(T_scan_model * p);
  }
  const Eigen::Isometry3d guess = perturbed(truth, rng, 5 * kDeg, 5.0, prism.model.centroid_mm());
  IcpOptions robust;
  robust.kernel = RobustKernel::kTukey;
  robust.kernel_scale_mm = 0.2;
  const IcpResult r = alignScanToModel(prism.model, scan, guess, robust);
  ASSERT_TRUE(r.registered) << r.reason;
  const double robust_error = maxDisplacementMm(r.T_model_scan, truth, prism.mesh);
  EXPECT_LT(robust_error, 0.01);
  EXPECT_LT(r.inlier_rmse_mm, 0.5);
  EXPECT_GT(r.fitness, 0.79);

  IcpOptions plain = robust;
  plain.kernel = RobustKernel::kNone;
  const IcpResult p = alignScanToModel(prism.model, scan, guess, plain);
  const double plain_error = maxDisplacementMm(p.T_model_scan, truth, prism.mesh);
  std::printf("[ outliers ] 20 %% outliers: Tukey error %.2e mm, least squares %.2e mm\n",
              robust_error, plain_error);
  EXPECT_GT(plain_error, 3.0 * robust_error);
}

TEST(Icp, ScanOfAnotherShapeIsNotRegistered) {
  const auto& prism = prismModel();
  // A sphere of radius 22 mm centred in the part.
  std::mt19937_64 rng(6);
  std::normal_distribution<double> normal(0.0, 1.0);
  std::vector<Eigen::Vector3d> sphere;
  for (int i = 0; i < 5000; ++i)
    sphere.push_back(prism.model.centroid_mm() +
                     22.0 * Eigen::Vector3d(normal(rng), normal(rng), normal(rng)).normalized());
  const IcpResult r = alignScanToModel(prism.model, sphere, Eigen::Isometry3d::Identity());
  EXPECT_FALSE(r.registered);
  EXPECT_FALSE(r.reason.empty());
  std::printf("[ sphere ] fitness %.3f, reason: %s\n", r.fitness, r.reason.c_str());
}

TEST(Icp, ScanFarFromTheModelReportsMissingCorrespondences) {
  const auto& prism = prismModel();
  Eigen::Isometry3d far = someTruth();
  const std::vector<Eigen::Vector3d> scan = exactScan(far);
  const IcpResult r = alignScanToModel(prism.model, scan, Eigen::Isometry3d::Identity());
  EXPECT_FALSE(r.registered);
  EXPECT_NE(r.reason.find("within"), std::string::npos) << r.reason;
}

TEST(Icp, PlanarPatchIsReportedIllConditioned) {
  const auto& prism = prismModel();
  const Eigen::Isometry3d truth = someTruth();
  // A patch inside the top face, away from its edges: nothing fixes x, y and the yaw.
  std::vector<Eigen::Vector3d> top;
  for (size_t i = 0; i < prism.cloud.size(); ++i) {
    const Eigen::Vector3d& p = prism.cloud.points_mm[i];
    if (prism.cloud.normals[i].z() > 0.99 && p.x() > 30 && p.x() < 60 && p.y() > 5 && p.y() < 30)
      top.push_back(truth.inverse() * p);
  }
  ASSERT_GT(top.size(), 300u);
  std::mt19937_64 rng(7);
  const IcpResult r = alignScanToModel(
      prism.model, top, perturbed(truth, rng, 1 * kDeg, 1.0, prism.model.centroid_mm()));
  EXPECT_FALSE(r.registered);
  EXPECT_GT(r.fitness, 0.99);
  EXPECT_LT(r.condition_ratio, 1e-6);
  EXPECT_NE(r.reason.find("ill-conditioned"), std::string::npos) << r.reason;
}

TEST(Icp, TooFewPoints) {
  const std::vector<Eigen::Vector3d> three = {{0, 0, 0}, {1, 0, 0}, {0, 1, 0}};
  const IcpResult r = alignScanToModel(prismModel().model, three, Eigen::Isometry3d::Identity());
  EXPECT_FALSE(r.registered);
  EXPECT_FALSE(r.reason.empty());
}

// Speed on the sizes: a 100k-point scan of the visible side against a 50k-point model.
// Prints the time; asserts only the accuracy (never wall-clock time).
TEST(IcpTiming, HundredThousandPointScanAgainstFiftyThousandPointModel) {
  const TriangleMesh mesh = test::makeNotchedPrism(1.5);  // 120 x 75 x 45 mm
  const auto t0 = std::chrono::steady_clock::now();
  const OrientedCloud model_cloud = sampleSurface(mesh, {.point_count = 50000, .seed = 1});
  const RegistrationModel model(model_cloud);
  const auto t1 = std::chrono::steady_clock::now();
  const OrientedCloud visible = cropToVisibleSide(
      sampleSurface(mesh, {.point_count = 220000, .seed = 99}), Eigen::Vector3d(-1, -0.7, -2));
  ASSERT_GE(visible.size(), 100000u);
  const Eigen::Isometry3d truth = someTruth();
  std::mt19937_64 rng(8);
  std::normal_distribution<double> noise(0.0, 0.02);
  std::vector<Eigen::Vector3d> scan;
  for (size_t i = 0; i < 100000; ++i)
    scan.push_back(truth.inverse() *
                   (visible.points_mm[i] + Eigen::Vector3d(noise(rng), noise(rng), noise(rng))));
  // Parallel wall time, and the serial run's thread CPU time (the compute cost, which a loaded
  // machine inflates less than wall time).
  std::vector<double> wall_ms, serial_cpu_ms;
  double worst_error = 0.0;
  int iterations = 0;
  IcpOptions serial;
  serial.execution = Execution::kSerial;
  for (int run = 0; run < 5; ++run) {
    const Eigen::Isometry3d guess = perturbed(truth, rng, 5 * kDeg, 5.0, model.centroid_mm());
    const auto a = std::chrono::steady_clock::now();
    const IcpResult r = alignScanToModel(model, scan, guess);
    const auto b = std::chrono::steady_clock::now();
    wall_ms.push_back(std::chrono::duration<double, std::milli>(b - a).count());
    ASSERT_TRUE(r.registered) << r.reason;
    worst_error = std::max(worst_error, maxDisplacementMm(r.T_model_scan, truth, mesh));
    iterations = std::max(iterations, r.iterations);
    const double c0 = threadCpuMs();
    const IcpResult rs = alignScanToModel(model, scan, guess, serial);
    serial_cpu_ms.push_back(threadCpuMs() - c0);
    ASSERT_TRUE(rs.registered) << rs.reason;
  }
  std::sort(wall_ms.begin(), wall_ms.end());
  std::sort(serial_cpu_ms.begin(), serial_cpu_ms.end());
  std::printf(
      "[ timing ] model build %.1f ms wall (50k points, voxel %.2f mm); ICP of the 100k scan "
      "from 5 deg / 5 mm (<= %d iterations): parallel wall median %.1f ms (min %.1f); serial "
      "thread CPU median %.1f ms (min %.1f); worst error %.2e mm\n",
      std::chrono::duration<double, std::milli>(t1 - t0).count(), model.voxel_mm(), iterations,
      wall_ms[2], wall_ms[0], serial_cpu_ms[2], serial_cpu_ms[0], worst_error);
  EXPECT_LT(worst_error, 0.01);
}

}  // namespace
}  // namespace lscan::registration
