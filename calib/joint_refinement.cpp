#include "calib/joint_refinement.hpp"

#include <ceres/ceres.h>
#include <ceres/rotation.h>

#include <algorithm>
#include <cmath>
#include <map>
#include <memory>

#include <Eigen/Eigenvalues>

#include "calib/dense_solvers.hpp"
#include "calib/detail/joint_residuals.hpp"
#include "calib/pose.hpp"
#include "calib/triangulation.hpp"

namespace lscan::calib::detail {

ceres::CostFunction* autoDiffCost(const FeaturePosed& f) {
  return new ceres::AutoDiffCostFunction<FeaturePosed, 2, kIntrinsics, kDistortion, kPose, kPose,
                                         kPose>(new FeaturePosed(f));
}
ceres::CostFunction* autoDiffCost(const FeatureFree& f) {
  return new ceres::AutoDiffCostFunction<FeatureFree, 2, kIntrinsics, kDistortion, kPose>(
      new FeatureFree(f));
}
ceres::CostFunction* autoDiffCost(const StripePosed& f) {
  return new ceres::AutoDiffCostFunction<StripePosed, 1, kIntrinsics, kDistortion, kPose, kPose,
                                         kPose, 3, 1>(new StripePosed(f));
}
ceres::CostFunction* autoDiffCost(const StripeFree& f) {
  return new ceres::AutoDiffCostFunction<StripeFree, 1, kIntrinsics, kDistortion, kPose, 3, 1>(
      new StripeFree(f));
}
ceres::CostFunction* autoDiffCost(const PosePrior& f) {
  return new ceres::AutoDiffCostFunction<PosePrior, 6, kPose>(new PosePrior(f));
}

}  // namespace lscan::calib::detail

namespace lscan::calib {
namespace {

using namespace detail;  // the residual functors

/// A Gaussian prior on one entry of a parameter block: (x[index] - mean) / sigma.
struct ScalarPrior {
  int index;
  double mean;
  double inv_sigma;
  template <typename T>
  bool operator()(const T* x, T* residual) const {
    residual[0] = (x[index] - T(mean)) * T(inv_sigma);
    return true;
  }
};

std::array<double, kPose> poseToVector(const Eigen::Isometry3d& T) {
  const Eigen::Vector3d w = rotationVector(T.linear());
  const Eigen::Vector3d t = T.translation();
  return {w.x(), w.y(), w.z(), t.x(), t.y(), t.z()};
}

Eigen::Isometry3d vectorToPose(const double* v) {
  return isometryFromAxisAngle({v[3], v[4], v[5]}, {v[0], v[1], v[2]});
}

/// Left Jacobian of SO(3): R(w + dw) ~ exp(J_l(w) dw) R(w).
Eigen::Matrix3d leftJacobian(const Eigen::Vector3d& w) {
  const double theta = w.norm();
  Eigen::Matrix3d W;
  W << 0, -w.z(), w.y(), w.z(), 0, -w.x(), -w.y(), w.x(), 0;
  if (theta < 1e-8) return Eigen::Matrix3d::Identity() + 0.5 * W;
  return Eigen::Matrix3d::Identity() + (1 - std::cos(theta)) / (theta * theta) * W +
         (theta - std::sin(theta)) / (theta * theta * theta) * W * W;
}

struct Blocks {
  std::array<double, kIntrinsics> intr{};
  std::array<double, kDistortion> dist{};
  std::array<double, kPose> ec{};
  std::array<double, 3> n{};
  std::array<double, 1> d{};
  std::map<int, std::array<double, kPose>> bt;   // per placement
  std::vector<std::array<double, kPose>> ct;     // per view (used for free views)
  std::vector<std::array<double, kPose>> dpose;  // per view (used for posed views)
};

struct Residuals {
  std::vector<double> feature_sq;  // per feature: squared pixel distance (both axes)
  std::vector<double> stripe;      // per stripe point, mm (unwhitened)
};

}  // namespace

JointRefinementResult refineJointly(const JointRefinementInput& input,
                                    const JointRefinementOptions& options) {
  JointRefinementResult result;
  result.model = input.initial;
  const CameraModel& cam0 = input.initial.camera;
  const double skew = cam0.skew;
  // Eye-to-hand: the hand-eye block is T_base_cam and the per-placement block T_end_board.
  const bool fixed = input.initial.mount == Mount::kEyeToHand;
  const Eigen::Isometry3d& X0 = fixed ? input.initial.T_base_cam : input.initial.T_end_cam;

  // Which views are posed (placement seen from >= 2 robot poses)?
  std::map<int, int> posed_count;
  for (const auto& v : input.views) {
    if (v.T_base_end) ++posed_count[v.target];
  }
  std::vector<bool> posed(input.views.size(), false);
  for (std::size_t i = 0; i < input.views.size(); ++i) {
    const auto& v = input.views[i];
    posed[i] = v.T_base_end.has_value() && posed_count[v.target] >= 2;
  }
  if (std::none_of(posed.begin(), posed.end(), [](bool b) { return b; })) {
    result.reason = fixed ? "the board is seen from fewer than two robot poses: T_base_cam is "
                            "unobservable"
                          : "no placement is seen from two or more robot poses: T_end_cam is "
                            "unobservable";
    return result;
  }
  int stripe_total = 0;
  for (const auto& v : input.views) stripe_total += static_cast<int>(v.stripe_px.size());
  if (stripe_total < 3) {
    result.reason = "fewer than 3 stripe points on the board: the laser plane is unobservable";
    return result;
  }

  Blocks b;
  b.intr = {cam0.fx, cam0.fy, cam0.cx, cam0.cy};
  for (int i = 0; i < kDistortion; ++i) b.dist[i] = cam0.distortion[i];
  b.ec = poseToVector(X0);
  const Eigen::Vector3d n0 = input.initial.laser_plane.normal_cam.normalized();
  b.n = {n0.x(), n0.y(), n0.z()};
  b.d = {input.initial.laser_plane.distance_mm};
  for (const auto& [target, T] : input.T_base_target) b.bt[target] = poseToVector(T);
  b.ct.resize(input.views.size());
  b.dpose.assign(input.views.size(), {0, 0, 0, 0, 0, 0});
  for (std::size_t i = 0; i < input.views.size(); ++i) {
    const auto& v = input.views[i];
    b.ct[i] = poseToVector(v.T_cam_target);
    if (posed[i] && !b.bt.count(v.target)) {
      b.bt[v.target] = poseToVector(fixed ? v.T_base_end->inverse() * X0 * v.T_cam_target
                                          : *v.T_base_end * X0 * v.T_cam_target);
    }
  }

  double feature_sigma = options.feature_sigma_px > 0 ? options.feature_sigma_px : 0.2;
  double stripe_sigma = options.stripe_sigma_mm > 0 ? options.stripe_sigma_mm : 0.05;
  const bool estimate_feature = options.feature_sigma_px <= 0;
  const bool estimate_stripe = options.stripe_sigma_mm <= 0;
  const bool use_robot_prior =
      options.robot_translation_sigma_mm > 0 && options.robot_rotation_sigma_rad > 0;
  double robot_t_sigma = use_robot_prior ? options.robot_translation_sigma_mm : 0.0;
  double robot_r_sigma = use_robot_prior ? options.robot_rotation_sigma_rad : 0.0;
  const bool estimate_robot = use_robot_prior && options.estimate_robot_sigma;

  std::vector<int> distortion_constant;
  for (int i = cam0.distortionCount(); i < kDistortion; ++i) distortion_constant.push_back(i);
  if (options.zero_tangential) {
    distortion_constant.push_back(2);
    distortion_constant.push_back(3);
  }
  for (int i = 0; i < cam0.distortionCount(); ++i) {
    if (options.fix_distortion[static_cast<std::size_t>(i)]) distortion_constant.push_back(i);
  }
  if (options.fix_k3 && cam0.distortionCount() == 5) distortion_constant.push_back(4);
  if (options.fix_k3 && cam0.distortionCount() == 8) {
    for (int i : {4, 5, 6, 7}) {
      if (std::find(distortion_constant.begin(), distortion_constant.end(), i) ==
          distortion_constant.end()) {
        distortion_constant.push_back(i);
      }
    }
  }
  std::sort(distortion_constant.begin(), distortion_constant.end());
  distortion_constant.erase(std::unique(distortion_constant.begin(), distortion_constant.end()),
                            distortion_constant.end());

  std::unique_ptr<ceres::Problem> problem;
  std::vector<ceres::ResidualBlockId> prior_blocks, other_blocks;  // robot priors / the rest
  auto build = [&]() {
    prior_blocks.clear();
    other_blocks.clear();
    ceres::Problem::Options po;
    po.manifold_ownership = ceres::TAKE_OWNERSHIP;
    po.loss_function_ownership = ceres::TAKE_OWNERSHIP;
    po.cost_function_ownership = ceres::TAKE_OWNERSHIP;
    problem = std::make_unique<ceres::Problem>(po);
    const double huber = options.huber_threshold_sigmas;
    for (std::size_t i = 0; i < input.views.size(); ++i) {
      const JointView& v = input.views[i];
      const std::size_t nf = std::min(v.features_px.size(), input.board_points_target_mm.size());
      for (std::size_t f = 0; f < nf; ++f) {
        const std::size_t point = v.feature_ids.empty() ? f : static_cast<std::size_t>(v.feature_ids[f]);
        if (point >= input.board_points_target_mm.size()) continue;
        const Eigen::Vector3d& P = input.board_points_target_mm[point];
        if (posed[i]) {
          auto* cost = autoDiffCost(
              FeaturePosed{P, v.features_px[f], *v.T_base_end, skew, 1.0 / feature_sigma, fixed});
          other_blocks.push_back(problem->AddResidualBlock(
              cost, new ceres::HuberLoss(huber), b.intr.data(), b.dist.data(), b.ec.data(),
              b.bt[v.target].data(), b.dpose[i].data()));
        } else {
          auto* cost = autoDiffCost(FeatureFree{P, v.features_px[f], skew, 1.0 / feature_sigma});
          other_blocks.push_back(problem->AddResidualBlock(
              cost, new ceres::HuberLoss(huber), b.intr.data(), b.dist.data(), b.ct[i].data()));
        }
      }
      for (const Eigen::Vector2d& uv : v.stripe_px) {
        if (posed[i]) {
          auto* cost =
              autoDiffCost(StripePosed{uv, *v.T_base_end, skew, 1.0 / stripe_sigma, fixed});
          other_blocks.push_back(problem->AddResidualBlock(
              cost, new ceres::HuberLoss(huber), b.intr.data(), b.dist.data(), b.ec.data(),
              b.bt[v.target].data(), b.dpose[i].data(), b.n.data(), b.d.data()));
        } else {
          auto* cost = autoDiffCost(StripeFree{uv, skew, 1.0 / stripe_sigma});
          other_blocks.push_back(problem->AddResidualBlock(cost, new ceres::HuberLoss(huber),
                                                           b.intr.data(), b.dist.data(),
                                                           b.ct[i].data(), b.n.data(), b.d.data()));
        }
      }
      if (posed[i]) {
        if (use_robot_prior) {
          prior_blocks.push_back(problem->AddResidualBlock(
              autoDiffCost(PosePrior{1.0 / robot_r_sigma, 1.0 / robot_t_sigma}), nullptr,
              b.dpose[i].data()));
        } else {
          problem->AddParameterBlock(b.dpose[i].data(), kPose);
          problem->SetParameterBlockConstant(b.dpose[i].data());
        }
      }
    }
    if (options.prior && options.refine_intrinsics) {
      const CameraPrior& p = *options.prior;
      const std::array<double, 4> mean{p.camera.fx, p.camera.fy, p.camera.cx, p.camera.cy};
      const std::array<double, 4> sigma{p.fx_sigma_px, p.fy_sigma_px, p.cx_sigma_px,
                                        p.cy_sigma_px};
      for (int i = 0; i < kIntrinsics; ++i) {
        if (sigma[i] > 0) {
          other_blocks.push_back(problem->AddResidualBlock(
              new ceres::AutoDiffCostFunction<ScalarPrior, 1, kIntrinsics>(
                  new ScalarPrior{i, mean[i], 1.0 / sigma[i]}),
              nullptr, b.intr.data()));
        }
      }
    }
    if (options.prior && options.refine_distortion) {
      const CameraPrior& p = *options.prior;
      for (int i = 0; i < kDistortion; ++i) {
        if (p.distortion_sigma[i] > 0 &&
            std::find(distortion_constant.begin(), distortion_constant.end(), i) ==
                distortion_constant.end()) {
          other_blocks.push_back(problem->AddResidualBlock(
              new ceres::AutoDiffCostFunction<ScalarPrior, 1, kDistortion>(
                  new ScalarPrior{i, p.camera.distortion[i], 1.0 / p.distortion_sigma[i]}),
              nullptr, b.dist.data()));
        }
      }
    }
    if (problem->HasParameterBlock(b.n.data())) {
      problem->SetManifold(b.n.data(), new ceres::SphereManifold<3>());
    }
    if (!options.refine_intrinsics) problem->SetParameterBlockConstant(b.intr.data());
    if (!options.refine_distortion || distortion_constant.size() == kDistortion) {
      problem->SetParameterBlockConstant(b.dist.data());
    } else if (!distortion_constant.empty()) {
      problem->SetManifold(b.dist.data(),
                           new ceres::SubsetManifold(kDistortion, distortion_constant));
    }
  };

  // Unwhitened residuals at the current parameters, for the noise estimates and the report.
  auto evaluate = [&]() {
    Residuals r;
    for (std::size_t i = 0; i < input.views.size(); ++i) {
      const JointView& v = input.views[i];
      const std::size_t nf = std::min(v.features_px.size(), input.board_points_target_mm.size());
      for (std::size_t f = 0; f < nf; ++f) {
        const std::size_t point = v.feature_ids.empty() ? f : static_cast<std::size_t>(v.feature_ids[f]);
        if (point >= input.board_points_target_mm.size()) continue;
        const Eigen::Vector3d& P = input.board_points_target_mm[point];
        double res[2];
        bool ok;
        if (posed[i]) {
          ok = FeaturePosed{P, v.features_px[f], *v.T_base_end, skew, 1.0, fixed}(
              b.intr.data(), b.dist.data(), b.ec.data(), b.bt[v.target].data(), b.dpose[i].data(),
              res);
        } else {
          ok = FeatureFree{P, v.features_px[f], skew, 1.0}(b.intr.data(), b.dist.data(),
                                                           b.ct[i].data(), res);
        }
        if (ok) r.feature_sq.push_back(res[0] * res[0] + res[1] * res[1]);
      }
      for (const Eigen::Vector2d& uv : v.stripe_px) {
        double res;
        bool ok;
        if (posed[i]) {
          ok = StripePosed{uv, *v.T_base_end, skew, 1.0, fixed}(
              b.intr.data(), b.dist.data(), b.ec.data(), b.bt[v.target].data(), b.dpose[i].data(),
              b.n.data(), b.d.data(), &res);
        } else {
          ok = StripeFree{uv, skew, 1.0}(b.intr.data(), b.dist.data(), b.ct[i].data(), b.n.data(),
                                         b.d.data(), &res);
        }
        if (ok) r.stripe.push_back(res);
      }
    }
    return r;
  };
  // Robust noise level: 1.4826 * median absolute residual (per axis for features).
  auto robustSigma = [](std::vector<double> values) {
    if (values.empty()) return 0.0;
    for (double& x : values) x = std::abs(x);
    std::nth_element(values.begin(), values.begin() + values.size() / 2, values.end());
    return 1.4826 * values[values.size() / 2];
  };
  auto estimateNoise = [&]() {
    const Residuals r = evaluate();
    if (estimate_feature && !r.feature_sq.empty()) {
      // Per-axis sigma from the 2-D distances: for Gaussian noise median(|e|^2) = 2 ln 2 sigma^2.
      std::vector<double> sq = r.feature_sq;
      std::nth_element(sq.begin(), sq.begin() + sq.size() / 2, sq.end());
      feature_sigma = std::max(1e-4, std::sqrt(sq[sq.size() / 2] / (2.0 * std::log(2.0))));
    }
    if (estimate_stripe && !r.stripe.empty()) {
      stripe_sigma = std::max(1e-5, robustSigma(r.stripe));
    }
  };

  // The variance component of the robot priors (Foerstner): per group g (translation, rotation)
  // the redundancy r_g = n_g - tr(N^-1 N_g), N = J^T J of the whitened (loss-weighted) problem at
  // the current solution; then both sigmas scale by one factor, f^2 = (sum over both groups of
  // the whitened squared corrections) / (r_t + r_r). Returns |f - 1|; 0 when nothing could be
  // estimated.
  struct RobotGroup {
    double redundancy = 0;
    bool estimated = false;
  } robot_t_group, robot_r_group;
  auto estimateRobotSigma = [&]() -> double {
    if (!estimate_robot || prior_blocks.empty()) return 0.0;
    ceres::Problem::EvaluateOptions eo;
    eo.residual_blocks = prior_blocks;
    eo.residual_blocks.insert(eo.residual_blocks.end(), other_blocks.begin(), other_blocks.end());
    eo.apply_loss_function = true;
    eo.num_threads = std::max(1, options.threads);
    std::vector<double> residuals;
    ceres::CRSMatrix crs;
    if (!problem->Evaluate(eo, nullptr, &residuals, nullptr, &crs)) return 0.0;
    Eigen::MatrixXd J = Eigen::MatrixXd::Zero(crs.num_rows, crs.num_cols);
    for (int row = 0; row < crs.num_rows; ++row) {
      for (int k = crs.rows[row]; k < crs.rows[row + 1]; ++k) J(row, crs.cols[k]) = crs.values[k];
    }
    const Eigen::MatrixXd N = J.transpose() * J;
    const Eigen::SelfAdjointEigenSolver<Eigen::MatrixXd> eig(N);
    if (eig.info() != Eigen::Success) return 0.0;
    const Eigen::VectorXd& lambda = eig.eigenvalues();
    const double tol = 1e-12 * std::max(1.0, lambda.maxCoeff());
    Eigen::VectorXd inv = Eigen::VectorXd::Zero(lambda.size());
    for (int i = 0; i < lambda.size(); ++i) {
      if (lambda[i] > tol) inv[i] = 1.0 / lambda[i];
    }
    // Rows of the prior blocks: 6 per block, rotation (3) then translation (3).
    const int prior_rows = 6 * static_cast<int>(prior_blocks.size());
    const Eigen::MatrixXd Jp = J.topRows(prior_rows) * eig.eigenvectors();  // in N's eigenbasis
    double absorbed_r = 0, absorbed_t = 0, sum_r = 0, sum_t = 0;
    for (int row = 0; row < prior_rows; ++row) {
      const double h = (Jp.row(row).array().square() * inv.transpose().array()).sum();
      const bool rotation = row % 6 < 3;
      const double sigma = rotation ? robot_r_sigma : robot_t_sigma;
      const double correction = residuals[static_cast<std::size_t>(row)] * sigma;
      (rotation ? absorbed_r : absorbed_t) += h;
      (rotation ? sum_r : sum_t) += correction * correction;
    }
    const double n_g = 3.0 * static_cast<double>(prior_blocks.size());
    robot_r_group.redundancy = n_g - absorbed_r;
    robot_t_group.redundancy = n_g - absorbed_t;
    // One variance factor for both groups (the ratio of the starting sigmas kept): the rotation
    // group alone is often checked by only a few observations, and a variance component with
    // little redundancy collapses towards zero in this iteration.
    const double redundancy = robot_r_group.redundancy + robot_t_group.redundancy;
    const double whitened = sum_r / (robot_r_sigma * robot_r_sigma) +
                            sum_t / (robot_t_sigma * robot_t_sigma);
    if (redundancy < kMinRobotRedundancy || !(whitened > 0)) return 0.0;
    const double factor = std::sqrt(whitened / redundancy);
    if (!std::isfinite(factor)) return 0.0;
    robot_t_sigma *= factor;
    robot_r_sigma *= factor;
    robot_t_group.estimated = robot_r_group.estimated = true;
    const double change = std::abs(factor - 1.0);
    return change;
  };

  estimateNoise();
  ceres::Solver::Summary summary;
  ceres::Solver::Options so;
  so.linear_solver_type = ceres::DENSE_QR;
  so.max_num_iterations = options.max_iterations;
  so.num_threads = std::max(1, options.threads);
  so.function_tolerance = 1e-12;
  so.gradient_tolerance = 1e-12;
  so.parameter_tolerance = 1e-12;
  so.logging_type = ceres::SILENT;
  int iterations = 0;
  const int rounds = std::max(std::max(1, options.reweighting_rounds),
                              estimate_robot ? options.robot_sigma_rounds : 0);
  for (int round = 0; round < rounds; ++round) {
    build();
    ceres::Solve(so, problem.get(), &summary);
    iterations += static_cast<int>(summary.iterations.size());
    if (summary.termination_type == ceres::FAILURE) break;
    const double robot_change = estimateRobotSigma();
    if (round < options.reweighting_rounds) estimateNoise();
    if (round + 1 >= options.reweighting_rounds && robot_change < 0.01) break;
  }
  // Final solve with the final noise levels, so the covariance matches them.
  build();
  ceres::Solve(so, problem.get(), &summary);
  iterations += static_cast<int>(summary.iterations.size());
  result.iterations = iterations;
  result.converged = summary.termination_type == ceres::CONVERGENCE ||
                     summary.termination_type == ceres::NO_CONVERGENCE;
  if (summary.termination_type == ceres::FAILURE) {
    result.reason = "the solver failed: " + summary.message;
    return result;
  }
  if (summary.termination_type == ceres::NO_CONVERGENCE) {
    result.reason = "iteration limit reached (" + std::to_string(options.max_iterations) + ")";
  }
  result.residual_count = summary.num_residuals;
  result.parameter_count = summary.num_effective_parameters;
  result.feature_sigma_px = feature_sigma;
  result.stripe_sigma_mm = stripe_sigma;
  result.robot_translation_sigma_mm = robot_t_sigma;
  result.robot_rotation_sigma_rad = robot_r_sigma;
  result.robot_translation_estimated = robot_t_group.estimated;
  result.robot_rotation_estimated = robot_r_group.estimated;
  result.robot_translation_redundancy = robot_t_group.redundancy;
  result.robot_rotation_redundancy = robot_r_group.redundancy;

  // The refined model.
  CameraModel cam = cam0;
  cam.fx = b.intr[0];
  cam.fy = b.intr[1];
  cam.cx = b.intr[2];
  cam.cy = b.intr[3];
  for (int i = 0; i < kDistortion; ++i) cam.distortion[i] = b.dist[i];
  result.model.camera = cam;
  (fixed ? result.model.T_base_cam : result.model.T_end_cam) = vectorToPose(b.ec.data());
  if (auto plane = makeLaserPlane({b.n[0], b.n[1], b.n[2]}, b.d[0])) {
    result.model.laser_plane = *plane;
  }
  for (const auto& [target, v] : b.bt)
    result.T_base_target.emplace_back(target, vectorToPose(v.data()));
  for (std::size_t i = 0; i < input.views.size(); ++i) {
    const JointView& v = input.views[i];
    if (posed[i]) {
      const Eigen::Isometry3d dT = vectorToPose(b.dpose[i].data());
      const Eigen::Isometry3d bt = vectorToPose(b.bt[v.target].data());
      result.T_cam_target.push_back(
          fixed ? result.model.T_base_cam.inverse() * *v.T_base_end * dT * bt
                : (*v.T_base_end * dT * result.model.T_end_cam).inverse() * bt);
    } else {
      result.T_cam_target.push_back(vectorToPose(b.ct[i].data()));
    }
  }
  const Residuals r = evaluate();
  double fsum = 0, ssum = 0;
  for (double x : r.feature_sq) fsum += x;
  for (double x : r.stripe) ssum += x * x;
  result.feature_rms_px = r.feature_sq.empty() ? 0 : std::sqrt(fsum / r.feature_sq.size());
  result.stripe_rms_mm = r.stripe.empty() ? 0 : std::sqrt(ssum / r.stripe.size());

  // Covariance of the parameters that make the sensor model.
  ceres::Covariance::Options co;
  co.algorithm_type = ceres::DENSE_SVD;
  co.null_space_rank = -1;
  co.num_threads = std::max(1, options.threads);
  ceres::Covariance covariance(co);
  std::vector<std::pair<const double*, const double*>> pairs;
  std::vector<const double*> model_blocks = {b.intr.data(), b.dist.data(), b.ec.data(), b.n.data(),
                                             b.d.data()};
  for (const double* x : model_blocks) {
    for (const double* y : model_blocks) {
      if (x <= y) pairs.emplace_back(x, y);
    }
  }
  if (!covariance.Compute(pairs, problem.get())) {
    result.reason =
        result.reason.empty() ? "covariance could not be computed (rank deficient)" : result.reason;
    return result;
  }
  // Tangent sizes: intr 4, dist 8 - constant, ec 6, n 2, d 1.
  auto tangentSize = [&](const double* x) { return problem->ParameterBlockTangentSize(x); };
  std::vector<int> offset;
  int total = 0;
  for (const double* x : model_blocks) {
    offset.push_back(total);
    total += problem->IsParameterBlockConstant(x) ? 0 : tangentSize(x);
  }
  Eigen::MatrixXd C = Eigen::MatrixXd::Zero(total, total);
  for (std::size_t i = 0; i < model_blocks.size(); ++i) {
    for (std::size_t j = i; j < model_blocks.size(); ++j) {
      const double* x = model_blocks[i];
      const double* y = model_blocks[j];
      if (problem->IsParameterBlockConstant(x) || problem->IsParameterBlockConstant(y)) continue;
      const int nx = tangentSize(x), ny = tangentSize(y);
      Eigen::Matrix<double, Eigen::Dynamic, Eigen::Dynamic, Eigen::RowMajor> block(nx, ny);
      covariance.GetCovarianceBlockInTangentSpace(x, y, block.data());
      C.block(offset[i], offset[j], nx, ny) = block;
      if (i != j) C.block(offset[j], offset[i], ny, nx) = block.transpose();
    }
  }
  result.has_covariance = true;
  JointSigmas& s = result.sigmas;
  const bool intr_free = !problem->IsParameterBlockConstant(b.intr.data());
  if (intr_free) {
    s.fx_px = std::sqrt(C(offset[0] + 0, offset[0] + 0));
    s.fy_px = std::sqrt(C(offset[0] + 1, offset[0] + 1));
    s.cx_px = std::sqrt(C(offset[0] + 2, offset[0] + 2));
    s.cy_px = std::sqrt(C(offset[0] + 3, offset[0] + 3));
  }
  // Distortion: the tangent of a SubsetManifold lists the free coefficients in order.
  if (!problem->IsParameterBlockConstant(b.dist.data())) {
    int t = 0;
    for (int i = 0; i < kDistortion; ++i) {
      if (std::find(distortion_constant.begin(), distortion_constant.end(), i) !=
          distortion_constant.end()) {
        continue;
      }
      s.distortion[i] = std::sqrt(C(offset[1] + t, offset[1] + t));
      ++t;
    }
  }
  const Eigen::Matrix3d Jl = leftJacobian({b.ec[0], b.ec[1], b.ec[2]});
  const Eigen::Matrix3d C_rot = Jl * C.block<3, 3>(offset[2], offset[2]) * Jl.transpose();
  s.T_end_cam_rotation_rad = C_rot.diagonal().cwiseSqrt();
  s.T_end_cam_translation_mm = C.block<3, 3>(offset[2] + 3, offset[2] + 3).diagonal().cwiseSqrt();
  const Eigen::Matrix2d C_n = C.block<2, 2>(offset[3], offset[3]);
  {
    Eigen::Matrix<double, 3, 2, Eigen::RowMajor> J_plus;
    ceres::SphereManifold<3>().PlusJacobian(b.n.data(), J_plus.data());
    s.plane_normal_covariance_cam = J_plus * C_n * J_plus.transpose();
  }
  s.plane_normal_rad = std::sqrt(symmetricEigen(C_n).values.maxCoeff());
  s.plane_distance_mm = std::sqrt(C(offset[4], offset[4]));

  // Predicted uncertainty of a measured point at the working distance, image centre column:
  // first-order propagation through triangulation, by central differences over the tangent
  // parameters (intrinsics, distortion, plane, and for the end frame T_end_cam).
  const LaserPlane& plane = result.model.laser_plane;
  const Eigen::Vector3d& n = plane.normal_cam;
  if (std::abs(n.y()) > 1e-9) {
    const double z = options.working_distance_mm;
    const Eigen::Vector3d p_work(0.0, (plane.distance_mm - n.z() * z) / n.y(), z);
    if (const auto uv = project(cam, p_work)) {
      auto pointOf = [&](const Eigen::VectorXd& delta) -> std::optional<Eigen::Vector3d> {
        CameraModel c2 = cam;
        std::array<double, kDistortion> dist = b.dist;
        int k = 0;
        if (intr_free) {
          c2.fx += delta[k++];
          c2.fy += delta[k++];
          c2.cx += delta[k++];
          c2.cy += delta[k++];
        }
        if (!problem->IsParameterBlockConstant(b.dist.data())) {
          for (int i = 0; i < kDistortion; ++i) {
            if (std::find(distortion_constant.begin(), distortion_constant.end(), i) !=
                distortion_constant.end()) {
              continue;
            }
            dist[i] += delta[k++];
          }
        }
        for (int i = 0; i < kDistortion; ++i) c2.distortion[i] = dist[i];
        k += kPose;  // T_end_cam does not move a camera-frame point
        double n2[3];
        const double dn[2] = {delta[k], delta[k + 1]};
        k += 2;
        ceres::SphereManifold<3>().Plus(b.n.data(), dn, n2);
        const double d2 = b.d[0] + delta[k++];
        const auto pl = makeLaserPlane({n2[0], n2[1], n2[2]}, d2);
        if (!pl) return std::nullopt;
        const Triangulated tr = triangulatePixel(c2, *pl, *uv);
        if (tr.status != TriangulationStatus::kOk) return std::nullopt;
        return tr.p_cam_mm;
      };
      // End-frame point: T_end_cam applied with the perturbed ec (the last part of pointOf).
      auto endPointOf = [&](const Eigen::VectorXd& delta) -> std::optional<Eigen::Vector3d> {
        const auto p = pointOf(delta);
        if (!p) return std::nullopt;
        std::array<double, kPose> ec = b.ec;
        const int ec_offset = offset[2];
        for (int i = 0; i < kPose; ++i) ec[i] += delta[ec_offset + i];
        return vectorToPose(ec.data()) * *p;
      };
      Eigen::MatrixXd J_cam(3, total), J_end(3, total);
      bool ok = true;
      for (int i = 0; i < total && ok; ++i) {
        const double h = std::max(1e-7, 1e-6 * std::sqrt(C(i, i)) * 1e3);
        Eigen::VectorXd dp = Eigen::VectorXd::Zero(total), dm = dp;
        dp[i] = h;
        dm[i] = -h;
        const auto pp = pointOf(dp), pm = pointOf(dm);
        const auto ep = endPointOf(dp), em = endPointOf(dm);
        if (!pp || !pm || !ep || !em) {
          ok = false;
          break;
        }
        J_cam.col(i) = (*pp - *pm) / (2 * h);
        J_end.col(i) = (*ep - *em) / (2 * h);
      }
      if (ok) {
        s.point_cam_mm = (J_cam * C * J_cam.transpose()).diagonal().cwiseSqrt();
        s.point_end_mm = (J_end * C * J_end.transpose()).diagonal().cwiseSqrt();
      }
    }
  }
  return result;
}

}  // namespace lscan::calib
