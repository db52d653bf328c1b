#pragma once
// The residuals of the joint refinement (calib/joint_refinement.hpp) as templated Ceres functors.
// A detail header: included only by joint_refinement.cpp and its tests (it includes Ceres).

#include <ceres/jet.h>
#include <ceres/rotation.h>

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <Eigen/LU>
#include <cmath>

namespace ceres {
class CostFunction;
}

namespace lscan::calib::detail {

// Parameter block layouts.
constexpr int kIntrinsics = 4;  // fx fy cx cy
constexpr int kDistortion = 8;  // k1 k2 p1 p2 k3 k4 k5 k6
constexpr int kPose = 6;        // rotation vector (rad), translation (mm)

inline double scalarOf(double x) { return x; }
template <typename T, int N>
double scalarOf(const ceres::Jet<T, N>& x) {
  return x.a;
}

/// OpenCV's distortion (rational form; k4..k6 = 0 gives the 5-term model).
template <typename T>
void distort(const T* k, const T& x, const T& y, T& xd, T& yd) {
  const T r2 = x * x + y * y;
  const T r4 = r2 * r2;
  const T r6 = r4 * r2;
  const T radial =
      (T(1) + k[0] * r2 + k[1] * r4 + k[4] * r6) / (T(1) + k[5] * r2 + k[6] * r4 + k[7] * r6);
  xd = x * radial + T(2) * k[2] * x * y + k[3] * (r2 + T(2) * x * x);
  yd = y * radial + k[2] * (r2 + T(2) * y * y) + T(2) * k[3] * x * y;
}

/// 2x2 Jacobian of distort() with respect to (x, y), by forward-mode differentiation in double.
inline Eigen::Matrix2d distortJacobian(const double* k, double x, double y) {
  using J2 = ceres::Jet<double, 2>;
  J2 kj[kDistortion];
  for (int i = 0; i < kDistortion; ++i) kj[i] = J2(k[i]);
  J2 xd, yd;
  distort(kj, J2(x, 0), J2(y, 1), xd, yd);
  Eigen::Matrix2d J;
  J << xd.v[0], xd.v[1], yd.v[0], yd.v[1];
  return J;
}

/// Undistorts normalised coordinates: Newton in double to convergence, then one Newton step in T
/// from the converged point. At the solution that step leaves the value unchanged and gives the
/// exact first derivatives with respect to every parameter (implicit function theorem).
template <typename T>
bool undistort(const T* k, const T& xd, const T& yd, T& x, T& y) {
  double kd[kDistortion];
  for (int i = 0; i < kDistortion; ++i) kd[i] = scalarOf(k[i]);
  const double xd0 = scalarOf(xd), yd0 = scalarOf(yd);
  Eigen::Vector2d p(xd0, yd0);
  bool converged = false;
  for (int it = 0; it < 50; ++it) {
    double fx, fy;
    distort(kd, p.x(), p.y(), fx, fy);
    const Eigen::Vector2d f(fx - xd0, fy - yd0);
    if (!std::isfinite(f.x()) || !std::isfinite(f.y())) return false;
    const Eigen::Vector2d step = distortJacobian(kd, p.x(), p.y()).partialPivLu().solve(f);
    p -= step;
    if (step.norm() < 1e-15) {
      converged = true;
      break;
    }
  }
  if (!converged) {
    double fx, fy;
    distort(kd, p.x(), p.y(), fx, fy);
    if (std::hypot(fx - xd0, fy - yd0) > 1e-12) return false;
  }
  const Eigen::Matrix2d Jinv = distortJacobian(kd, p.x(), p.y()).inverse();
  const T x0(p.x()), y0(p.y());
  T fx, fy;
  distort(k, x0, y0, fx, fy);
  const T rx = fx - xd, ry = fy - yd;
  x = x0 - (T(Jinv(0, 0)) * rx + T(Jinv(0, 1)) * ry);
  y = y0 - (T(Jinv(1, 0)) * rx + T(Jinv(1, 1)) * ry);
  return true;
}

/// p_out = R(w) p + t for a 6-vector pose (w, t).
template <typename T>
void applyPose(const T* pose, const T* p, T* out) {
  ceres::AngleAxisRotatePoint(pose, p, out);
  out[0] += pose[3];
  out[1] += pose[4];
  out[2] += pose[5];
}

/// p_out = R(w)^T (p - t): the inverse pose.
template <typename T>
void applyInversePose(const T* pose, const T* p, T* out) {
  const T q[3] = {p[0] - pose[3], p[1] - pose[4], p[2] - pose[5]};
  const T w_neg[3] = {-pose[0], -pose[1], -pose[2]};
  ceres::AngleAxisRotatePoint(w_neg, q, out);
}

/// Target point -> camera frame for a posed view: p_cam = (T_base_end dT T_end_cam)^-1
/// T_base_target p. dT is a correction of the reported pose applied in the end frame.
template <typename T>
void camFromTargetPosed(const T* ec, const T* bt, const T* dpose,
                        const Eigen::Isometry3d& T_base_end, const T* p_target, T* p_cam) {
  T p_base[3];
  applyPose(bt, p_target, p_base);
  // Into the reported end frame: R_be^T (p - t_be).
  const Eigen::Matrix3d R = T_base_end.linear();
  const Eigen::Vector3d t = T_base_end.translation();
  const T d[3] = {p_base[0] - T(t.x()), p_base[1] - T(t.y()), p_base[2] - T(t.z())};
  T p_end_reported[3];
  for (int r = 0; r < 3; ++r) {
    p_end_reported[r] = T(R(0, r)) * d[0] + T(R(1, r)) * d[1] + T(R(2, r)) * d[2];
  }
  T p_end[3];
  applyInversePose(dpose, p_end_reported, p_end);
  applyInversePose(ec, p_end, p_cam);
}

/// Board point -> camera frame for a posed view of a fixed camera (eye-to-hand): p_cam =
/// T_base_cam^-1 T_base_end dT T_end_board p, with xc = T_base_cam and eb = T_end_board. dT is the
/// same correction of the reported pose as in camFromTargetPosed (applied in the end frame).
template <typename T>
void camFromBoardFixed(const T* xc, const T* eb, const T* dpose,
                       const Eigen::Isometry3d& T_base_end, const T* p_board, T* p_cam) {
  T p_end[3], p_end_corrected[3];
  applyPose(eb, p_board, p_end);
  applyPose(dpose, p_end, p_end_corrected);
  const Eigen::Matrix3d R = T_base_end.linear();
  const Eigen::Vector3d t = T_base_end.translation();
  T p_base[3];
  for (int r = 0; r < 3; ++r) {
    p_base[r] = T(R(r, 0)) * p_end_corrected[0] + T(R(r, 1)) * p_end_corrected[1] +
                T(R(r, 2)) * p_end_corrected[2] + T(t[r]);
  }
  applyInversePose(xc, p_base, p_cam);
}

/// camFromTargetPosed (eye-in-hand: ec = T_end_cam, bt = T_base_target) or camFromBoardFixed
/// (eye-to-hand: ec = T_base_cam, bt = T_end_board).
template <typename T>
void camFromPosed(bool fixed_camera, const T* ec, const T* bt, const T* dpose,
                  const Eigen::Isometry3d& T_base_end, const T* p_target, T* p_cam) {
  if (fixed_camera) {
    camFromBoardFixed(ec, bt, dpose, T_base_end, p_target, p_cam);
  } else {
    camFromTargetPosed(ec, bt, dpose, T_base_end, p_target, p_cam);
  }
}

template <typename T>
bool projectToPixel(const T* intr, const T* k, double skew, const T* p_cam, T* uv) {
  if (scalarOf(p_cam[2]) <= 1e-9) return false;
  const T x = p_cam[0] / p_cam[2], y = p_cam[1] / p_cam[2];
  T xd, yd;
  distort(k, x, y, xd, yd);
  uv[0] = intr[0] * xd + T(skew) * yd + intr[2];
  uv[1] = intr[1] * yd + intr[3];
  return true;
}

/// Stripe pixel -> point on the board plane (camera frame), given the board's origin and z axis in
/// the camera frame.
template <typename T>
bool stripePointOnBoard(const T* intr, const T* k, double skew, const Eigen::Vector2d& uv,
                        const T* origin_cam, const T* axis_cam, T* p) {
  const T yd = (T(uv.y()) - intr[3]) / intr[1];
  const T xd = (T(uv.x()) - intr[2] - T(skew) * yd) / intr[0];
  T x, y;
  if (!undistort(k, xd, yd, x, y)) return false;
  const T num =
      axis_cam[0] * origin_cam[0] + axis_cam[1] * origin_cam[1] + axis_cam[2] * origin_cam[2];
  const T den = axis_cam[0] * x + axis_cam[1] * y + axis_cam[2];
  if (std::abs(scalarOf(den)) < 1e-12) return false;
  const T s = num / den;
  p[0] = x * s;
  p[1] = y * s;
  p[2] = s;
  return true;
}

/// A board feature of a posed view. fixed_camera (eye-to-hand): ec is T_base_cam and bt the
/// board in the flange, T_end_board.
struct FeaturePosed {
  Eigen::Vector3d P;
  Eigen::Vector2d obs;
  Eigen::Isometry3d T_base_end;
  double skew;
  double inv_sigma;
  bool fixed_camera = false;
  template <typename T>
  bool operator()(const T* intr, const T* k, const T* ec, const T* bt, const T* dpose,
                  T* res) const {
    const T p[3] = {T(P.x()), T(P.y()), T(P.z())};
    T pc[3], uv[2];
    camFromPosed(fixed_camera, ec, bt, dpose, T_base_end, p, pc);
    if (!projectToPixel(intr, k, skew, pc, uv)) return false;
    res[0] = (uv[0] - T(obs.x())) * T(inv_sigma);
    res[1] = (uv[1] - T(obs.y())) * T(inv_sigma);
    return true;
  }
};

struct FeatureFree {
  Eigen::Vector3d P;
  Eigen::Vector2d obs;
  double skew;
  double inv_sigma;
  template <typename T>
  bool operator()(const T* intr, const T* k, const T* ct, T* res) const {
    const T p[3] = {T(P.x()), T(P.y()), T(P.z())};
    T pc[3], uv[2];
    applyPose(ct, p, pc);
    if (!projectToPixel(intr, k, skew, pc, uv)) return false;
    res[0] = (uv[0] - T(obs.x())) * T(inv_sigma);
    res[1] = (uv[1] - T(obs.y())) * T(inv_sigma);
    return true;
  }
};

template <typename T>
T planeResidual(const T* n, const T* d, const T* p, double inv_sigma) {
  return (n[0] * p[0] + n[1] * p[1] + n[2] * p[2] - d[0]) * T(inv_sigma);
}

/// A stripe point of a posed view (fixed_camera: as in FeaturePosed).
struct StripePosed {
  Eigen::Vector2d uv;
  Eigen::Isometry3d T_base_end;
  double skew;
  double inv_sigma;
  bool fixed_camera = false;
  template <typename T>
  bool operator()(const T* intr, const T* k, const T* ec, const T* bt, const T* dpose, const T* n,
                  const T* d, T* res) const {
    const T zero[3] = {T(0), T(0), T(0)};
    const T ez[3] = {T(0), T(0), T(1)};
    T o[3], z1[3];
    camFromPosed(fixed_camera, ec, bt, dpose, T_base_end, zero, o);
    camFromPosed(fixed_camera, ec, bt, dpose, T_base_end, ez, z1);
    const T a[3] = {z1[0] - o[0], z1[1] - o[1], z1[2] - o[2]};
    T p[3];
    if (!stripePointOnBoard(intr, k, skew, uv, o, a, p)) return false;
    res[0] = planeResidual(n, d, p, inv_sigma);
    return true;
  }
};

struct StripeFree {
  Eigen::Vector2d uv;
  double skew;
  double inv_sigma;
  template <typename T>
  bool operator()(const T* intr, const T* k, const T* ct, const T* n, const T* d, T* res) const {
    const T o[3] = {ct[3], ct[4], ct[5]};
    const T ez[3] = {T(0), T(0), T(1)};
    T a[3];
    ceres::AngleAxisRotatePoint(ct, ez, a);
    T p[3];
    if (!stripePointOnBoard(intr, k, skew, uv, o, a, p)) return false;
    res[0] = planeResidual(n, d, p, inv_sigma);
    return true;
  }
};

/// Prior on a robot pose correction: rotation and translation, whitened.
struct PosePrior {
  double inv_sigma_rot, inv_sigma_trans;
  template <typename T>
  bool operator()(const T* dpose, T* res) const {
    for (int i = 0; i < 3; ++i) res[i] = dpose[i] * T(inv_sigma_rot);
    for (int i = 3; i < 6; ++i) res[i] = dpose[i] * T(inv_sigma_trans);
    return true;
  }
};

/// The cost functions refineJointly adds: the functors above with automatic derivatives
/// (ceres::AutoDiffCostFunction, residual and parameter-block sizes fixed). Defined in
/// calib/joint_refinement.cpp, so that tests evaluate the very instantiations the refinement uses.
/// The caller owns the result.
ceres::CostFunction* autoDiffCost(const FeaturePosed& f);
ceres::CostFunction* autoDiffCost(const FeatureFree& f);
ceres::CostFunction* autoDiffCost(const StripePosed& f);
ceres::CostFunction* autoDiffCost(const StripeFree& f);
ceres::CostFunction* autoDiffCost(const PosePrior& f);

}  // namespace lscan::calib::detail
