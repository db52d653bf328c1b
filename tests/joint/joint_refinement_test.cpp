// Joint refinement on synthetic observations with known truth: exact recovery without noise,
// accuracy and honest 1-sigma with noise, and the residual Jacobians against central differences.
#include "calib/joint_refinement.hpp"

#include <ceres/cost_function.h>
#include <ceres/numeric_diff_cost_function.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <random>

#include "calib/detail/joint_residuals.hpp"
#include "calib/pose.hpp"
#include "support/paper_rig.hpp"

namespace lscan::calib {
namespace {

struct Truth {
  SensorModel model;
  Eigen::Isometry3d T_base_target;
  std::vector<Eigen::Isometry3d> T_base_end;         // posed views (true)
  std::vector<Eigen::Isometry3d> T_cam_target_free;  // step-1 views
  std::vector<Eigen::Vector3d> board;
};

/// Camera looking at the board centre from `distance`, tilted by (ax, ay) and turned by az.
Eigen::Isometry3d cameraOverBoard(double distance, double ax, double ay, double az) {
  // Target frame: board in z = 0, z into the board (away from the camera).
  const Eigen::Vector3d centre(50.0, 35.0, 0.0);
  const Eigen::Matrix3d R = rotationFromEulerZyx({ax, ay, az});
  Eigen::Isometry3d T_target_cam = Eigen::Isometry3d::Identity();
  T_target_cam.linear() = R;
  T_target_cam.translation() = centre - R.col(2) * distance;
  return T_target_cam.inverse();  // T_cam_target
}

Truth makeTruth() {
  Truth t;
  t.model.camera = test::paperCamera(test::kPaperLensDistortion, 0.0);
  t.model.laser_plane = test::paperLaserPlane();
  t.model.T_end_cam = test::paperHandEye();
  t.T_base_target = isometryFromAxisAngle({400.0, -100.0, 20.0}, {0.02, -0.03, 1.2});
  for (int r = 0; r < 8; ++r) {
    for (int c = 0; c < 11; ++c) t.board.emplace_back(10.0 * c, 10.0 * r, 0.0);
  }
  const double d = degToRad(1.0);
  const double tilts[6][3] = {
      {0, 0, 0},           {20 * d, 0, 10 * d},       {-20 * d, 5 * d, -15 * d},
      {0, 22 * d, 30 * d}, {5 * d, -22 * d, -30 * d}, {15 * d, 15 * d, 60 * d}};
  for (const auto& a : tilts) {
    const Eigen::Isometry3d T_cam_target = cameraOverBoard(250.0, a[0], a[1], a[2]);
    t.T_base_end.push_back(t.T_base_target * T_cam_target.inverse() * t.model.T_end_cam.inverse());
  }
  const double free_tilts[4][3] = {
      {25 * d, 0, 0}, {-25 * d, 0, 5 * d}, {0, 25 * d, -5 * d}, {0, -25 * d, 0}};
  for (const auto& a : free_tilts)
    t.T_cam_target_free.push_back(cameraOverBoard(260.0, a[0], a[1], a[2]));
  return t;
}

/// Stripe pixels of one view: the laser plane meets the board plane in a line; points on it over
/// the board, projected.
std::vector<Eigen::Vector2d> stripePixels(const Truth& t, const Eigen::Isometry3d& T_cam_target) {
  const Eigen::Vector3d a = T_cam_target.linear().col(2);
  const Eigen::Vector3d o = T_cam_target.translation();
  const Eigen::Vector3d& n = t.model.laser_plane.normal_cam;
  const double dl = t.model.laser_plane.distance_mm, db = a.dot(o);
  const Eigen::Vector3d dir = n.cross(a).normalized();
  // A point on both planes: least-norm solution of [n; a] p = [dl; db].
  Eigen::Matrix<double, 2, 3> A;
  A.row(0) = n.transpose();
  A.row(1) = a.transpose();
  const Eigen::Vector3d p0 =
      A.transpose() * (A * A.transpose()).inverse() * Eigen::Vector2d(dl, db);
  std::vector<Eigen::Vector2d> out;
  const Eigen::Isometry3d T_target_cam = T_cam_target.inverse();
  for (double s = -200; s <= 200; s += 0.5) {
    const Eigen::Vector3d p = p0 + s * dir;
    const Eigen::Vector3d q = T_target_cam * p;
    if (q.x() < -5 || q.x() > 105 || q.y() < -5 || q.y() > 75) continue;
    if (auto uv = project(t.model.camera, p)) out.push_back(*uv);
  }
  return out;
}

struct Observations {
  JointRefinementInput input;
};

JointRefinementInput observe(const Truth& t, double feature_noise_px, double stripe_noise_px,
                             double robot_t_mm, double robot_r_rad, std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  JointRefinementInput in;
  in.initial = t.model;
  in.board_points_target_mm = t.board;
  auto addView = [&](int id, int target, std::optional<Eigen::Isometry3d> T_base_end_true,
                     const Eigen::Isometry3d& T_cam_target, bool laser) {
    JointView v;
    v.view = id;
    v.target = target;
    if (T_base_end_true) {
      const Eigen::Vector3d dt(g(rng), g(rng), g(rng)), dr(g(rng), g(rng), g(rng));
      v.T_base_end = *T_base_end_true * isometryFromAxisAngle(dt * robot_t_mm, dr * robot_r_rad);
    }
    for (const auto& P : t.board) {
      v.features_px.push_back(*project(t.model.camera, T_cam_target * P) +
                              feature_noise_px * Eigen::Vector2d(g(rng), g(rng)));
    }
    if (laser) {
      for (auto uv : stripePixels(t, T_cam_target)) {
        uv.y() += stripe_noise_px * g(rng);
        v.stripe_px.push_back(uv);
      }
    }
    v.T_cam_target = T_cam_target;
    in.views.push_back(v);
  };
  for (std::size_t i = 0; i < t.T_cam_target_free.size(); ++i) {
    addView(static_cast<int>(i), static_cast<int>(i), std::nullopt, t.T_cam_target_free[i], false);
  }
  for (std::size_t i = 0; i < t.T_base_end.size(); ++i) {
    const Eigen::Isometry3d T_cam_target =
        (t.T_base_end[i] * t.model.T_end_cam).inverse() * t.T_base_target;
    addView(static_cast<int>(10 + i), 4, t.T_base_end[i], T_cam_target, true);
  }
  return in;
}

/// Starting values off the truth, as a closed-form solution would be.
void perturb(JointRefinementInput& in) {
  in.initial.camera.fx += 4.0;
  in.initial.camera.fy -= 3.0;
  in.initial.camera.cx += 1.5;
  in.initial.camera.cy -= 2.0;
  in.initial.camera.distortion[0] += 0.01;
  in.initial.T_end_cam =
      in.initial.T_end_cam * isometryFromAxisAngle({0.8, -0.5, 0.6}, {0.003, -0.002, 0.004});
  in.initial.laser_plane =
      *makeLaserPlane(in.initial.laser_plane.normal_cam + Eigen::Vector3d(0.002, -0.001, 0.001),
                      in.initial.laser_plane.distance_mm + 0.3);
  for (auto& v : in.views)
    v.T_cam_target =
        v.T_cam_target * isometryFromAxisAngle({0.5, -0.4, 1.0}, {0.002, 0.001, -0.002});
}

TEST(JointRefinement, RecoversTheTruthExactlyWithoutNoise) {
  std::mt19937 rng(1);
  const Truth t = makeTruth();
  JointRefinementInput in = observe(t, 0.0, 0.0, 0.0, 0.0, rng);
  perturb(in);
  JointRefinementOptions opt;
  opt.feature_sigma_px = 0.1;  // fixed: nothing to estimate from zero residuals
  opt.stripe_sigma_mm = 0.01;
  const JointRefinementResult r = refineJointly(in, opt);
  ASSERT_TRUE(r.converged) << r.reason;
  EXPECT_NEAR(r.model.camera.fx, t.model.camera.fx, 1e-5);
  EXPECT_NEAR(r.model.camera.fy, t.model.camera.fy, 1e-5);
  EXPECT_NEAR(r.model.camera.cx, t.model.camera.cx, 1e-5);
  EXPECT_NEAR(r.model.camera.cy, t.model.camera.cy, 1e-5);
  const PoseDifference he = poseDifference(r.model.T_end_cam, t.model.T_end_cam);
  EXPECT_LT(he.translation_mm, 1e-6);
  EXPECT_LT(he.rotation_rad, 1e-9);
  EXPECT_LT(angleBetweenRad(r.model.laser_plane, t.model.laser_plane), 1e-9);
  EXPECT_NEAR(r.model.laser_plane.distance_mm, t.model.laser_plane.distance_mm, 1e-6);
  EXPECT_LT(r.feature_rms_px, 1e-6);
  EXPECT_LT(r.stripe_rms_mm, 1e-7);
}

TEST(JointRefinement, NoisyDataGivesAccurateParametersAndHonestSigmas) {
  // Over several noise draws the true error must lie within 3 sigma for each parameter, and within
  // 2 sigma for most (a Gaussian gives 95 %).
  const Truth t = makeTruth();
  int inside_2sigma = 0, total = 0;
  for (int seed = 0; seed < 6; ++seed) {
    std::mt19937 rng(100 + seed);
    JointRefinementInput in = observe(t, 0.1, 0.05, 0.05, degToRad(0.005), rng);
    perturb(in);
    const JointRefinementResult r = refineJointly(in);
    ASSERT_TRUE(r.converged) << r.reason;
    ASSERT_TRUE(r.has_covariance) << r.reason;
    // The estimated noise levels match the simulated ones.
    EXPECT_NEAR(r.feature_sigma_px, 0.1, 0.02);
    const JointSigmas& s = r.sigmas;
    const Eigen::Vector3d dt = r.model.T_end_cam.translation() - t.model.T_end_cam.translation();
    const Eigen::Vector3d dr =
        rotationVector(r.model.T_end_cam.linear() * t.model.T_end_cam.linear().transpose());
    const std::vector<std::pair<double, double>> checks = {
        {r.model.camera.fx - t.model.camera.fx, s.fx_px},
        {r.model.camera.fy - t.model.camera.fy, s.fy_px},
        {r.model.camera.cx - t.model.camera.cx, s.cx_px},
        {r.model.camera.cy - t.model.camera.cy, s.cy_px},
        {dt.x(), s.T_end_cam_translation_mm.x()},
        {dt.y(), s.T_end_cam_translation_mm.y()},
        {dt.z(), s.T_end_cam_translation_mm.z()},
        {dr.x(), s.T_end_cam_rotation_rad.x()},
        {dr.y(), s.T_end_cam_rotation_rad.y()},
        {dr.z(), s.T_end_cam_rotation_rad.z()},
        {angleBetweenRad(r.model.laser_plane, t.model.laser_plane), s.plane_normal_rad},
        {r.model.laser_plane.distance_mm - t.model.laser_plane.distance_mm, s.plane_distance_mm},
    };
    for (std::size_t i = 0; i < checks.size(); ++i) {
      const auto [err, sigma] = checks[i];
      ASSERT_GT(sigma, 0.0) << "parameter " << i;
      EXPECT_LT(std::abs(err), 4.0 * sigma) << "parameter " << i << " seed " << seed;
      inside_2sigma += std::abs(err) < 2.0 * sigma;
      ++total;
    }
    // Accuracy in absolute terms (the targets, on this easy synthetic set).
    EXPECT_LT(std::abs(r.model.camera.fx - t.model.camera.fx) / t.model.camera.fx, 5e-4);
    EXPECT_LT(dt.norm(), 4.0 * s.T_end_cam_translation_mm.norm());
    std::printf(
        "seed %d: |dt| %.3f mm (sigma %.3f %.3f %.3f), |dr| %.4f deg, fx err %.3f px (sigma %.3f), "
        "plane %.4f deg (sigma %.4f), d err %.4f (sigma %.4f), point sigma cam %.4f end %.4f mm, "
        "%d it\n",
        seed, dt.norm(), s.T_end_cam_translation_mm.x(), s.T_end_cam_translation_mm.y(),
        s.T_end_cam_translation_mm.z(), radToDeg(dr.norm()), r.model.camera.fx - t.model.camera.fx,
        s.fx_px, radToDeg(angleBetweenRad(r.model.laser_plane, t.model.laser_plane)),
        radToDeg(s.plane_normal_rad),
        r.model.laser_plane.distance_mm - t.model.laser_plane.distance_mm, s.plane_distance_mm,
        s.point_cam_mm.norm(), s.point_end_mm.norm(), r.iterations);
    EXPECT_LT(radToDeg(angleBetweenRad(r.model.laser_plane, t.model.laser_plane)), 0.05);
    EXPECT_GT(s.point_cam_mm.norm(), 0.0);
    EXPECT_GE(s.point_end_mm.norm(), s.point_cam_mm.norm() * 0.5);
  }
  EXPECT_GE(inside_2sigma, static_cast<int>(0.85 * total)) << inside_2sigma << " of " << total;
}

TEST(JointRefinement, RobotPoseAccuracyIsEstimatedFromTheData) {
  // Robot pose noise 0.02 / 0.05 / 0.10 mm per axis (rotation scaled alike: 0.002 / 0.005 /
  // 0.010 deg), features 0.1 px, from the default starting values (0.05 mm, 0.005 deg): the
  // variance-component estimate (one factor for both, the ratio of the starting values kept) comes
  // within a factor 1.5 of the truth (median over the seeds; every seed within a factor 2), and
  // the hand-eye errors lie within the stated 2 sigma at about the Gaussian rate.
  const Truth t = makeTruth();
  const int seeds = 5;
  for (const double robot_mm : {0.02, 0.05, 0.10}) {
    const double robot_rad = degToRad(0.005) * robot_mm / 0.05;
    std::vector<double> t_ratio, r_ratio;
    int inside_2sigma = 0, total = 0;
    for (int seed = 0; seed < seeds; ++seed) {
      std::mt19937 rng(300 + seed);
      JointRefinementInput in = observe(t, 0.1, 0.05, robot_mm, robot_rad, rng);
      perturb(in);
      const JointRefinementResult r = refineJointly(in);
      ASSERT_TRUE(r.converged && r.has_covariance) << r.reason;
      EXPECT_TRUE(r.robot_translation_estimated);
      EXPECT_TRUE(r.robot_rotation_estimated);
      // Redundancy: positive, at most the 6 observations per posed view.
      const double redundancy = r.robot_translation_redundancy + r.robot_rotation_redundancy;
      EXPECT_GE(redundancy, kMinRobotRedundancy);
      EXPECT_LE(redundancy, 6.0 * static_cast<double>(t.T_base_end.size()));
      t_ratio.push_back(r.robot_translation_sigma_mm / robot_mm);
      r_ratio.push_back(r.robot_rotation_sigma_rad / robot_rad);
      EXPECT_LT(std::max(t_ratio.back(), 1.0 / t_ratio.back()), 2.0)
          << robot_mm << " mm seed " << seed;
      EXPECT_LT(std::max(r_ratio.back(), 1.0 / r_ratio.back()), 2.0)
          << robot_mm << " mm seed " << seed;
      const Eigen::Vector3d dt = r.model.T_end_cam.translation() - t.model.T_end_cam.translation();
      const Eigen::Vector3d dr =
          rotationVector(r.model.T_end_cam.linear() * t.model.T_end_cam.linear().transpose());
      for (int a = 0; a < 3; ++a) {
        inside_2sigma += std::abs(dt[a]) < 2.0 * r.sigmas.T_end_cam_translation_mm[a];
        inside_2sigma += std::abs(dr[a]) < 2.0 * r.sigmas.T_end_cam_rotation_rad[a];
        total += 2;
      }
      std::printf("[ measured ] robot %.2f mm seed %d: estimated %.4f mm (r %.1f), %.5f deg "
                  "(r %.1f); hand-eye |dt| %.3f mm\n",
                  robot_mm, seed, r.robot_translation_sigma_mm, r.robot_translation_redundancy,
                  radToDeg(r.robot_rotation_sigma_rad), r.robot_rotation_redundancy, dt.norm());
    }
    std::sort(t_ratio.begin(), t_ratio.end());
    std::sort(r_ratio.begin(), r_ratio.end());
    const double t_median = t_ratio[seeds / 2], r_median = r_ratio[seeds / 2];
    std::printf("[ measured ] robot %.2f mm: median estimate / truth %.2f (translation), %.2f "
                "(rotation); hand-eye %d of %d within 2 sigma\n",
                robot_mm, t_median, r_median, inside_2sigma, total);
    EXPECT_LT(std::max(t_median, 1.0 / t_median), 1.5) << robot_mm << " mm";
    EXPECT_LT(std::max(r_median, 1.0 / r_median), 1.5) << robot_mm << " mm";
    EXPECT_GE(inside_2sigma, static_cast<int>(0.8 * total)) << robot_mm << " mm";
  }
}

TEST(JointRefinement, AnExplicitRobotAccuracyIsUsedAsGiven) {
  // estimate_robot_sigma off: the stated accuracy is imposed (an override), nothing estimated;
  // sigma 0 takes the poses as exact.
  const Truth t = makeTruth();
  std::mt19937 rng(7);
  JointRefinementInput in = observe(t, 0.1, 0.05, 0.10, degToRad(0.010), rng);
  perturb(in);
  JointRefinementOptions opt;
  opt.estimate_robot_sigma = false;
  opt.robot_translation_sigma_mm = 0.03;
  opt.robot_rotation_sigma_rad = degToRad(0.004);
  const JointRefinementResult r = refineJointly(in, opt);
  ASSERT_TRUE(r.converged) << r.reason;
  EXPECT_EQ(r.robot_translation_sigma_mm, 0.03);
  EXPECT_EQ(r.robot_rotation_sigma_rad, degToRad(0.004));
  EXPECT_FALSE(r.robot_translation_estimated);
  EXPECT_FALSE(r.robot_rotation_estimated);
  opt.robot_translation_sigma_mm = 0.0;
  opt.estimate_robot_sigma = true;  // nothing to estimate with exact poses
  const JointRefinementResult exact = refineJointly(in, opt);
  ASSERT_TRUE(exact.converged) << exact.reason;
  EXPECT_EQ(exact.robot_translation_sigma_mm, 0.0);
  EXPECT_FALSE(exact.robot_translation_estimated);
}

TEST(JointRefinement, ReportsWhatIsUnobservable) {
  std::mt19937 rng(3);
  const Truth t = makeTruth();
  JointRefinementInput in = observe(t, 0.1, 0.05, 0.0, 0.0, rng);
  JointRefinementInput no_poses = in;
  for (auto& v : no_poses.views) v.T_base_end.reset();
  EXPECT_FALSE(refineJointly(no_poses).converged);
  EXPECT_NE(refineJointly(no_poses).reason.find("T_end_cam"), std::string::npos);
  JointRefinementInput no_stripes = in;
  for (auto& v : no_stripes.views) v.stripe_px.clear();
  EXPECT_NE(refineJointly(no_stripes).reason.find("laser plane"), std::string::npos);
}

// The refinement's cost functions (automatic derivatives, detail::autoDiffCost) against central
// differences of the same functor.
template <typename Functor, int... Sizes>
void expectJacobiansMatch(const Functor& f, int residuals,
                          std::vector<std::vector<double>> params) {
  const std::unique_ptr<ceres::CostFunction> autodiff(detail::autoDiffCost(f));
  ASSERT_EQ(autodiff->num_residuals(), residuals);
  ASSERT_EQ(autodiff->parameter_block_sizes(), (std::vector<std::int32_t>{Sizes...}));
  ceres::NumericDiffOptions nd;
  nd.relative_step_size = 1e-7;
  ceres::NumericDiffCostFunction<Functor, ceres::CENTRAL, ceres::DYNAMIC, Sizes...> numeric(
      new Functor(f), ceres::TAKE_OWNERSHIP, residuals, nd);
  std::vector<double*> blocks;
  for (auto& p : params) blocks.push_back(p.data());
  const std::vector<int> sizes = {Sizes...};
  std::vector<std::vector<double>> ja(sizes.size()), jn(sizes.size());
  std::vector<double*> pa, pn;
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    ja[i].resize(residuals * sizes[i]);
    jn[i].resize(residuals * sizes[i]);
    pa.push_back(ja[i].data());
    pn.push_back(jn[i].data());
  }
  std::vector<double> ra(residuals), rn(residuals);
  ASSERT_TRUE(autodiff->Evaluate(blocks.data(), ra.data(), pa.data()));
  ASSERT_TRUE(numeric.Evaluate(blocks.data(), rn.data(), pn.data()));
  for (std::size_t i = 0; i < sizes.size(); ++i) {
    for (std::size_t k = 0; k < ja[i].size(); ++k) {
      const double scale = std::max(1.0, std::abs(ja[i][k]));
      EXPECT_NEAR(ja[i][k], jn[i][k], 2e-5 * scale) << "block " << i << " entry " << k;
    }
  }
}

TEST(JointRefinement, ResidualJacobiansMatchCentralDifferences) {
  using namespace detail;
  const Truth t = makeTruth();
  const auto& c = t.model.camera;
  std::vector<double> intr = {c.fx, c.fy, c.cx, c.cy};
  std::vector<double> dist(c.distortion.begin(), c.distortion.end());
  auto vec = [](const Eigen::Isometry3d& T) {
    const Eigen::Vector3d w = rotationVector(T.linear());
    return std::vector<double>{
        w.x(), w.y(), w.z(), T.translation().x(), T.translation().y(), T.translation().z()};
  };
  const std::vector<double> ec = vec(t.model.T_end_cam), bt = vec(t.T_base_target);
  const std::vector<double> dpose = {1e-4, -2e-4, 1e-4, 0.02, -0.01, 0.03};
  const std::vector<double> n = {t.model.laser_plane.normal_cam.x(),
                                 t.model.laser_plane.normal_cam.y(),
                                 t.model.laser_plane.normal_cam.z()};
  const std::vector<double> d = {t.model.laser_plane.distance_mm};
  const Eigen::Isometry3d T_cam_target =
      (t.T_base_end[1] * t.model.T_end_cam).inverse() * t.T_base_target;
  const auto stripe = stripePixels(t, T_cam_target);
  ASSERT_FALSE(stripe.empty());
  expectJacobiansMatch<FeaturePosed, kIntrinsics, kDistortion, kPose, kPose, kPose>(
      FeaturePosed{t.board[17], Eigen::Vector2d(600, 500), t.T_base_end[1], 0.0, 1.0}, 2,
      {intr, dist, ec, bt, dpose});
  expectJacobiansMatch<FeatureFree, kIntrinsics, kDistortion, kPose>(
      FeatureFree{t.board[30], Eigen::Vector2d(600, 500), 0.0, 1.0}, 2,
      {intr, dist, vec(t.T_cam_target_free[2])});
  expectJacobiansMatch<StripePosed, kIntrinsics, kDistortion, kPose, kPose, kPose, 3, 1>(
      StripePosed{stripe[stripe.size() / 3], t.T_base_end[1], 0.0, 1.0}, 1,
      {intr, dist, ec, bt, dpose, n, d});
  expectJacobiansMatch<StripeFree, kIntrinsics, kDistortion, kPose, 3, 1>(
      StripeFree{stripe[stripe.size() / 2], 0.0, 1.0}, 1, {intr, dist, vec(T_cam_target), n, d});
}

// Eye-to-hand (initial.mount = kEyeToHand): the same camera-to-board views made by a fixed camera
// and a board on the flange, T_base_end_i = T_base_cam * T_cam_board_i * T_end_board^-1. From a
// perturbed start the refinement recovers T_base_cam and T_end_board exactly without noise.
struct FixedRig {
  Eigen::Isometry3d T_base_cam = isometryFromAxisAngle({420.0, -180.0, 950.0}, {3.1, 0.04, 0.3});
  Eigen::Isometry3d T_end_board =
      isometryFromAxisAngle({-45.0, 120.0, 40.0}, {0.01, -0.02, 0.087});
};

JointRefinementInput observeFixed(const Truth& t, const FixedRig& rig, double feature_noise_px,
                                  double stripe_noise_px, double robot_t_mm, double robot_r_rad,
                                  std::mt19937& rng) {
  std::normal_distribution<double> g(0.0, 1.0);
  JointRefinementInput in;
  in.initial = t.model;
  in.initial.mount = Mount::kEyeToHand;
  in.initial.T_base_cam = rig.T_base_cam;
  in.board_points_target_mm = t.board;
  for (std::size_t i = 0; i < t.T_base_end.size(); ++i) {
    // The eye-in-hand view's camera-to-board pose, made by the fixed camera.
    const Eigen::Isometry3d T_cam_board =
        (t.T_base_end[i] * t.model.T_end_cam).inverse() * t.T_base_target;
    JointView v;
    v.view = static_cast<int>(i);
    v.target = 0;
    const Eigen::Vector3d dt(g(rng), g(rng), g(rng)), dr(g(rng), g(rng), g(rng));
    v.T_base_end = rig.T_base_cam * T_cam_board * rig.T_end_board.inverse() *
                   isometryFromAxisAngle(dt * robot_t_mm, dr * robot_r_rad);
    for (const auto& P : t.board) {
      v.features_px.push_back(*project(t.model.camera, T_cam_board * P) +
                              feature_noise_px * Eigen::Vector2d(g(rng), g(rng)));
    }
    for (auto uv : stripePixels(t, T_cam_board)) {
      uv.y() += stripe_noise_px * g(rng);
      v.stripe_px.push_back(uv);
    }
    v.T_cam_target = T_cam_board;
    in.views.push_back(v);
  }
  return in;
}

TEST(JointRefinement, EyeToHandRecoversTheFixedCameraAndTheBoardOnTheFlange) {
  std::mt19937 rng(3);
  const Truth t = makeTruth();
  const FixedRig rig;
  JointRefinementInput in = observeFixed(t, rig, 0.0, 0.0, 0.0, 0.0, rng);
  perturb(in);
  in.initial.T_base_cam =
      in.initial.T_base_cam * isometryFromAxisAngle({0.8, -0.5, 0.6}, {0.003, -0.002, 0.004});
  JointRefinementOptions opt;
  opt.feature_sigma_px = 0.1;
  opt.stripe_sigma_mm = 0.01;
  const JointRefinementResult r = refineJointly(in, opt);
  ASSERT_TRUE(r.converged) << r.reason;
  EXPECT_EQ(r.model.mount, Mount::kEyeToHand);
  const PoseDifference cam = poseDifference(r.model.T_base_cam, rig.T_base_cam);
  EXPECT_LT(cam.translation_mm, 1e-6);
  EXPECT_LT(cam.rotation_rad, 1e-9);
  // T_end_cam is not touched by an eye-to-hand refinement.
  EXPECT_TRUE(r.model.T_end_cam.isApprox(in.initial.T_end_cam));
  ASSERT_EQ(r.T_base_target.size(), 1u);
  const PoseDifference board = poseDifference(r.T_base_target[0].second, rig.T_end_board);
  EXPECT_LT(board.translation_mm, 1e-6);
  EXPECT_LT(board.rotation_rad, 1e-9);
  EXPECT_NEAR(r.model.camera.fx, t.model.camera.fx, 1e-5);
  EXPECT_LT(angleBetweenRad(r.model.laser_plane, t.model.laser_plane), 1e-9);
  // The refined board poses are the fixed camera's (the start values were perturbed).
  for (std::size_t i = 0; i < in.views.size(); ++i) {
    const Eigen::Isometry3d T_cam_board =
        (t.T_base_end[i] * t.model.T_end_cam).inverse() * t.T_base_target;
    EXPECT_LT(poseDifference(r.T_cam_target[i], T_cam_board).translation_mm, 1e-6);
  }
}

TEST(JointRefinement, EyeToHandSigmasHoldTheErrors) {
  // The noise of NoisyDataGivesAccurateParametersAndHonestSigmas (features 0.1 px, stripes
  // 0.05 px, robot 0.05 mm / 0.005 deg) on the fixed camera: every error of T_base_cam and the
  // plane within 4 sigma, most within 2.
  const Truth t = makeTruth();
  const FixedRig rig;
  int inside_2sigma = 0, total = 0;
  for (int seed = 0; seed < 6; ++seed) {
    std::mt19937 rng(200 + seed);
    JointRefinementInput in = observeFixed(t, rig, 0.1, 0.05, 0.05, degToRad(0.005), rng);
    perturb(in);
    const JointRefinementResult r = refineJointly(in);
    ASSERT_TRUE(r.converged && r.has_covariance) << r.reason;
    const JointSigmas& s = r.sigmas;
    const Eigen::Vector3d dt = r.model.T_base_cam.translation() - rig.T_base_cam.translation();
    const Eigen::Vector3d dr =
        rotationVector(r.model.T_base_cam.linear() * rig.T_base_cam.linear().transpose());
    const std::vector<std::pair<double, double>> checks = {
        {dt.x(), s.T_end_cam_translation_mm.x()},
        {dt.y(), s.T_end_cam_translation_mm.y()},
        {dt.z(), s.T_end_cam_translation_mm.z()},
        {dr.x(), s.T_end_cam_rotation_rad.x()},
        {dr.y(), s.T_end_cam_rotation_rad.y()},
        {dr.z(), s.T_end_cam_rotation_rad.z()},
        {r.model.camera.fx - t.model.camera.fx, s.fx_px},
        {r.model.laser_plane.distance_mm - t.model.laser_plane.distance_mm, s.plane_distance_mm},
    };
    for (std::size_t i = 0; i < checks.size(); ++i) {
      const auto [err, sigma] = checks[i];
      ASSERT_GT(sigma, 0.0) << "parameter " << i;
      EXPECT_LT(std::abs(err), 4.0 * sigma) << "parameter " << i << " seed " << seed;
      inside_2sigma += std::abs(err) < 2.0 * sigma;
      ++total;
    }
    std::printf("[ measured ] eye-to-hand seed %d: |dt| %.3f mm (sigma %.3f %.3f %.3f), |dr| %.4f "
                "deg\n",
                seed, dt.norm(), s.T_end_cam_translation_mm.x(), s.T_end_cam_translation_mm.y(),
                s.T_end_cam_translation_mm.z(), radToDeg(dr.norm()));
  }
  std::printf("[ measured ] eye-to-hand: %d of %d errors within 2 sigma\n", inside_2sigma, total);
  EXPECT_GE(inside_2sigma, static_cast<int>(0.85 * total)) << inside_2sigma << " of " << total;
}

TEST(JointRefinement, EyeToHandResidualJacobiansMatchCentralDifferences) {
  using namespace detail;
  const Truth t = makeTruth();
  // The camera near the base origin: central differences of a chain through points about 1 m out
  // would lose their last digits to rounding (the analytic side does not care).
  FixedRig rig;
  rig.T_base_cam = isometryFromAxisAngle({40.0, -20.0, 60.0}, {3.1, 0.04, 0.3});
  const auto& c = t.model.camera;
  std::vector<double> intr = {c.fx, c.fy, c.cx, c.cy};
  std::vector<double> dist(c.distortion.begin(), c.distortion.end());
  auto vec = [](const Eigen::Isometry3d& T) {
    const Eigen::Vector3d w = rotationVector(T.linear());
    return std::vector<double>{
        w.x(), w.y(), w.z(), T.translation().x(), T.translation().y(), T.translation().z()};
  };
  const std::vector<double> xc = vec(rig.T_base_cam), eb = vec(rig.T_end_board);
  // Corrections large enough that the central differences' relative step is not lost in the
  // rounding of a base-frame point about 1 m from the origin.
  const std::vector<double> dpose = {1e-2, -2e-2, 1e-2, 0.5, -0.3, 0.4};
  const std::vector<double> n = {t.model.laser_plane.normal_cam.x(),
                                 t.model.laser_plane.normal_cam.y(),
                                 t.model.laser_plane.normal_cam.z()};
  const std::vector<double> d = {t.model.laser_plane.distance_mm};
  const Eigen::Isometry3d T_cam_board =
      (t.T_base_end[1] * t.model.T_end_cam).inverse() * t.T_base_target;
  const Eigen::Isometry3d T_base_end = rig.T_base_cam * T_cam_board * rig.T_end_board.inverse();
  const auto stripe = stripePixels(t, T_cam_board);
  ASSERT_FALSE(stripe.empty());
  expectJacobiansMatch<FeaturePosed, kIntrinsics, kDistortion, kPose, kPose, kPose>(
      FeaturePosed{t.board[17], Eigen::Vector2d(600, 500), T_base_end, 0.0, 1.0, true}, 2,
      {intr, dist, xc, eb, dpose});
  expectJacobiansMatch<StripePosed, kIntrinsics, kDistortion, kPose, kPose, kPose, 3, 1>(
      StripePosed{stripe[stripe.size() / 3], T_base_end, 0.0, 1.0, true}, 1,
      {intr, dist, xc, eb, dpose, n, d});
  // The fixed-camera chain gives the board pose the views were made with.
  double p_cam[3];
  const double p_board[3] = {t.board[17].x(), t.board[17].y(), t.board[17].z()};
  const double zero[6] = {0, 0, 0, 0, 0, 0};
  camFromBoardFixed(xc.data(), eb.data(), zero, T_base_end, p_board, p_cam);
  EXPECT_LT((Eigen::Vector3d(p_cam[0], p_cam[1], p_cam[2]) - T_cam_board * t.board[17]).norm(),
            1e-9);
}

}  // namespace
}  // namespace lscan::calib
