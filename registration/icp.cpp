#include "registration/icp.hpp"

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <Eigen/Cholesky>
#include <Eigen/Eigenvalues>
#include <Eigen/QR>
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <sstream>
#include <vector>

namespace lscan::registration {

namespace {

using Matrix6d = Eigen::Matrix<double, 6, 6>;
using Vector6d = Eigen::Matrix<double, 6, 1>;

// The grid-seed stage ends when a step is below these.
constexpr double kCoarseTranslationTolMm = 1e-3;
constexpr double kCoarseRotationTolRad = 1e-5;
// Next gate = clamp(kGateFactor * RMS point distance of the gated pairs, floor, current gate).
constexpr double kGateFactor = 3.0;
// On a noisy scan, closest-point correspondences that switch between model samples keep the full
// stage's steps from shrinking below the tolerances: it has settled (stalled at that noise floor)
// once kStallIterations successive steps are each below kStallFactor x the tolerances.
constexpr double kStallFactor = 20.0;
constexpr int kStallIterations = 4;
// The full stage is also converged when the pose returns to one of its last kCycleLength poses
// (within the tolerances): the closest-point assignment then repeats, and the iteration cycles
// among those poses for ever (seen on boxes: a 5-step cycle of 2e-3 mm / 5e-5 rad steps).
constexpr int kCycleLength = 8;
// The grid-seed stage only steers the pose into the exact stages' basin; it uses this share of
// the subset's size (coarse_point_count / kGridSubsetDivisor points, spread evenly).
constexpr int kGridSubsetDivisor = 4;

/// Sums of one pass over (a subset of) the scan at a fixed pose.
struct Accumulator {
  Matrix6d H = Matrix6d::Zero();
  Vector6d b = Vector6d::Zero();
  Eigen::Vector3d sum_p = Eigen::Vector3d::Zero();  // gated points minus the linearisation centre
  double sum_pp = 0.0;                              // sum |p - c|^2 of the gated points
  double sum_d2 = 0.0;                              // point-to-point distance^2 of gated pairs
  long gated = 0;
  long inliers = 0;        // closest model point within inlier_distance_mm
  long in_region = 0;      // points inside the model's bounding region
  long continuing = 0;     // points beyond it on a model face's plane (within the inlier distance)
  double inlier_r2 = 0.0;  // point-to-plane residual^2 of the inliers

  Accumulator& operator+=(const Accumulator& o) {
    H += o.H;
    b += o.b;
    sum_p += o.sum_p;
    sum_pp += o.sum_pp;
    sum_d2 += o.sum_d2;
    gated += o.gated;
    inliers += o.inliers;
    in_region += o.in_region;
    continuing += o.continuing;
    inlier_r2 += o.inlier_r2;
    return *this;
  }
};

struct PassSettings {
  double gate2;
  double inlier2;
  double kernel_scale;
  RobustKernel kernel;
  bool exact;  // closest points by descent (else the grid seed alone)
  /// Bound on how far any scan point has moved (summed over the steps) since the first pass.
  double moved_mm;
  /// The model's bounding region (IcpOptions::region_margin_mm, model frame): the points in it
  /// are the fitness's denominator.
  Eigen::Vector3d region_lo, region_hi;
};

/// Last exact answer per scan point (index -1: none yet), the start of the next descent, and
/// the value of moved_mm up to which it provably stays the descent's answer (its margin).
struct CachedNearest {
  int32_t index = -1;
  double valid_until_mm = 0.0;
};
using CorrespondenceCache = std::vector<CachedNearest>;

/// order[k] = input index of the k-th point in a cache-friendly order: bucketed by cells of
/// about cell_mm over the bounding box (x fastest; a counting sort, so O(n)). Successive queries
/// then touch nearby model memory, where an unordered scan (random samples) misses the cache.
std::vector<std::size_t> spatialOrder(std::span<const Eigen::Vector3d> points, double cell_mm) {
  Eigen::Vector3d lo = points.front(), hi = points.front();
  for (const Eigen::Vector3d& p : points) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  // At most ~n cells: a scan spread wide (clutter far off) gets larger cells.
  const double max_cells = std::max(1024.0, static_cast<double>(points.size()));
  Eigen::Array3d dims;
  for (;;) {
    dims = ((hi - lo).array() / cell_mm).floor() + 1.0;
    const double cells = dims.prod();
    if (cells <= max_cells) break;
    cell_mm *= 1.05 * std::cbrt(cells / max_cells);
  }
  const auto nx = static_cast<std::size_t>(dims.x()), ny = static_cast<std::size_t>(dims.y());
  const double inv_cell = 1.0 / cell_mm;
  std::vector<uint32_t> cell(points.size());
  std::vector<std::size_t> start(static_cast<std::size_t>(dims.prod()) + 1, 0);
  for (std::size_t i = 0; i < points.size(); ++i) {
    const Eigen::Vector3d g = (points[i] - lo) * inv_cell;
    const auto x = std::min(static_cast<std::size_t>(g.x()), nx - 1);
    const auto y = std::min(static_cast<std::size_t>(g.y()), ny - 1);
    const auto z =
        std::min(static_cast<std::size_t>(g.z()), static_cast<std::size_t>(dims.z()) - 1);
    cell[i] = static_cast<uint32_t>(x + nx * (y + ny * z));
    ++start[cell[i] + 1];
  }
  for (std::size_t k = 1; k < start.size(); ++k) start[k] += start[k - 1];
  std::vector<std::size_t> order(points.size());
  for (std::size_t i = 0; i < points.size(); ++i) order[start[cell[i]]++] = i;
  return order;
}

/// Accumulates points[idx] for idx in [begin, end) of `indices` (or of all points if empty).
void accumulateRange(const RegistrationModel& model, std::span<const Eigen::Vector3d> points,
                     const std::vector<std::size_t>& indices, std::size_t begin, std::size_t end,
                     const Eigen::Matrix3d& R, const Eigen::Vector3d& t, const Eigen::Vector3d& c,
                     const PassSettings& s, CorrespondenceCache& cache, Accumulator& acc) {
  const auto& model_points = model.points_mm();
  const auto& model_normals = model.normals();
  // Grid seeds are the pass's cache misses: their loads start this many points ahead.
  constexpr std::size_t kAhead = 12;
  for (std::size_t k = begin; k < end; ++k) {
    if (k + kAhead < end) {
      const std::size_t ahead = indices.empty() ? k + kAhead : indices[k + kAhead];
      if (!s.exact || cache[ahead].index < 0) model.prefetchSeed(R * points[ahead] + t);
    }
    const std::size_t i = indices.empty() ? k : indices[k];
    const Eigen::Vector3d p = R * points[i] + t;
    const bool in_region = (p.array() >= s.region_lo.array()).all() &&
                           (p.array() <= s.region_hi.array()).all();
    acc.in_region += in_region;
    int j;
    if (s.exact) {
      CachedNearest& cached = cache[i];
      if (cached.index < 0 || !(s.moved_mm < cached.valid_until_mm)) {
        const NearestPoint nearest = model.closestPointWithMargin(p, cached.index);
        // The small allowance covers rounding in the distances and in the pose products.
        cached = {nearest.index, s.moved_mm + nearest.margin_mm - 1e-9};
      }
      j = cached.index;
    } else {
      j = model.approximateClosestPoint(p);
    }
    if (j < 0) continue;
    const Eigen::Vector3d& q = model_points[static_cast<std::size_t>(j)];
    const Eigen::Vector3d& n = model_normals[static_cast<std::size_t>(j)];
    const double d2 = (p - q).squaredNorm();
    const double r = n.dot(p - q);
    if (d2 <= s.inlier2) {
      ++acc.inliers;
      acc.inlier_r2 += r * r;
    } else if (!in_region && r * r <= s.inlier2) {
      ++acc.continuing;  // a surface going on past the model's edge: a larger object
    }
    if (d2 > s.gate2) continue;
    const double w = robustWeight(s.kernel, r, s.kernel_scale);
    const Eigen::Vector3d pc = p - c;
    Vector6d J;
    J.head<3>() = pc.cross(n);  // d r / d omega for p -> p + omega x (p - c)
    J.tail<3>() = n;            // d r / d v
    acc.H.noalias() += (w * J) * J.transpose();
    acc.b += (w * r) * J;
    acc.sum_p += pc;
    acc.sum_pp += pc.squaredNorm();
    acc.sum_d2 += d2;
    ++acc.gated;
  }
}

Accumulator accumulate(const RegistrationModel& model, std::span<const Eigen::Vector3d> points,
                       const std::vector<std::size_t>& indices, const Eigen::Isometry3d& T,
                       const Eigen::Vector3d& c, const PassSettings& s, Execution execution,
                       CorrespondenceCache& cache) {
  const std::size_t count = indices.empty() ? points.size() : indices.size();
  const Eigen::Matrix3d R = T.linear();
  const Eigen::Vector3d t = T.translation();
  Accumulator acc;
  if (execution == Execution::kSerial) {
    accumulateRange(model, points, indices, 0, count, R, t, c, s, cache, acc);
  } else {
    acc = tbb::parallel_deterministic_reduce(
        tbb::blocked_range<std::size_t>(0, count, 2048), Accumulator{},
        [&](const tbb::blocked_range<std::size_t>& range, Accumulator a) {
          accumulateRange(model, points, indices, range.begin(), range.end(), R, t, c, s, cache, a);
          return a;
        },
        [](Accumulator a, const Accumulator& o) {
          a += o;
          return a;
        });
  }
  return acc;
}

/// xi_y = A xi_x for the perturbation about point x re-expressed about point y:
/// omega x (p - x) + v_x = omega x (p - y) + v_y  =>  v_y = v_x + omega x (y - x).
Matrix6d movePerturbation(const Eigen::Vector3d& y_minus_x) {
  Matrix6d A = Matrix6d::Identity();
  // omega x d = -[d]x omega
  A.block<3, 3>(3, 0) << 0, y_minus_x.z(), -y_minus_x.y(),  //
      -y_minus_x.z(), 0, y_minus_x.x(),                     //
      y_minus_x.y(), -y_minus_x.x(), 0;
  return A;
}

}  // namespace

double robustWeight(RobustKernel kernel, double r, double scale) {
  const double a = std::abs(r);
  switch (kernel) {
    case RobustKernel::kNone:
      return 1.0;
    case RobustKernel::kHuber:
      return a <= scale ? 1.0 : scale / a;
    case RobustKernel::kTukey: {
      if (a >= scale) return 0.0;
      const double u = 1.0 - (r / scale) * (r / scale);
      return u * u;
    }
  }
  return 1.0;
}

FitnessRegion fitnessRegion(const RegistrationModel& model, const IcpOptions& options) {
  const double diagonal = (model.bounds_hi_mm() - model.bounds_lo_mm()).norm();
  const Eigen::Vector3d grow = Eigen::Vector3d::Constant(std::max(
      options.inlier_distance_mm,
      options.region_margin_mm > 0.0 ? options.region_margin_mm : 0.05 * diagonal));
  return {model.bounds_lo_mm() - grow, model.bounds_hi_mm() + grow};
}

IcpResult alignScanToModel(const RegistrationModel& model,
                           std::span<const Eigen::Vector3d> points_scan_mm,
                           const Eigen::Isometry3d& T_model_scan_guess, const IcpOptions& options) {
  assert(options.max_correspondence_mm > 0.0 && options.max_iterations > 0);
  IcpResult result;
  result.T_model_scan = T_model_scan_guess;
  if (points_scan_mm.size() < 6) {
    result.reason = "the scan has " + std::to_string(points_scan_mm.size()) + " points (< 6)";
    return result;
  }
  const auto non_finite = std::count_if(points_scan_mm.begin(), points_scan_mm.end(),
                                        [](const Eigen::Vector3d& p) { return !p.allFinite(); });
  if (non_finite > 0) {
    result.reason = "the scan has " + std::to_string(non_finite) + " non-finite (NaN or inf) of " +
                    std::to_string(points_scan_mm.size()) + " points; remove them first";
    return result;
  }
  const double gate_floor = std::max(options.min_correspondence_mm, 2.0 * model.spacing_mm());
  double gate = std::min(std::max(options.max_correspondence_mm, gate_floor), model.band_mm());
  const Eigen::Vector3d c = model.centroid_mm();
  const FitnessRegion region = fitnessRegion(model, options);
  const Eigen::Vector3d region_lo = region.lo_mm;
  const Eigen::Vector3d region_hi = region.hi_mm;

  // The scan, copied in a spatial order; `coarse` lists the positions (in that copy) of the
  // stride subset of the input order.
  const auto n = points_scan_mm.size();
  const std::vector<std::size_t> order = spatialOrder(points_scan_mm, 8.0 * model.voxel_mm());
  std::vector<Eigen::Vector3d> scan(n);
  for (std::size_t k = 0; k < n; ++k) scan[k] = points_scan_mm[order[k]];
  std::vector<std::size_t> coarse;
  if (options.coarse_point_count > 0 && n > static_cast<std::size_t>(options.coarse_point_count)) {
    const std::size_t stride = (n + static_cast<std::size_t>(options.coarse_point_count) - 1) /
                               static_cast<std::size_t>(options.coarse_point_count);
    coarse.reserve(n / stride + 1);
    for (std::size_t k = 0; k < n; ++k)
      if (order[k] % stride == 0) coarse.push_back(k);
  }
  std::vector<std::size_t> grid_subset;  // positions; empty: the coarse subset
  if (options.coarse_point_count >= kGridSubsetDivisor) {
    const std::size_t have = coarse.empty() ? n : coarse.size();
    const auto want = static_cast<std::size_t>(options.coarse_point_count / kGridSubsetDivisor);
    if (have > want) {
      const std::size_t stride = (have + want - 1) / want;
      grid_subset.reserve(have / stride + 1);
      for (std::size_t k = 0; k < have; k += stride)
        grid_subset.push_back(coarse.empty() ? k : coarse[k]);
    }
  }
  // Stages: subset with grid seeds -> subset with exact closest points -> every point, exact.
  enum class Stage { kSubsetGrid, kSubsetExact, kFull };
  Stage stage = Stage::kSubsetGrid;
  static const std::vector<std::size_t> kAll;  // empty = every point
  CorrespondenceCache cache(n);
  // Any scan point's motion in one step is at most angle x its distance from c plus |v| (see the
  // update below); that distance is at most |p - s| + |T s - c| with s the scan's centroid.
  Eigen::Vector3d scan_centroid = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : points_scan_mm) scan_centroid += p;
  scan_centroid /= static_cast<double>(n);
  double scan_radius_mm = 0.0;
  for (const Eigen::Vector3d& p : points_scan_mm)
    scan_radius_mm = std::max(scan_radius_mm, (p - scan_centroid).squaredNorm());
  scan_radius_mm = std::sqrt(scan_radius_mm);
  double moved_mm = 0.0;

  Eigen::Isometry3d T = T_model_scan_guess;
  Accumulator last;
  bool have_last_full = false;
  int stage_iterations = 0;
  int stalled_iterations = 0;  // successive full-stage steps below the stall bound
  std::array<Eigen::Isometry3d, kCycleLength> recent;  // the last full-stage poses (a ring)
  int recent_count = 0;
  for (int it = 0; it < options.max_iterations; ++it) {
    const bool full = stage == Stage::kFull || (coarse.empty() && stage == Stage::kSubsetExact);
    const bool exact = stage != Stage::kSubsetGrid;
    const bool at_floor = gate <= gate_floor * (1.0 + 1e-12);
    const PassSettings settings{
        gate * gate,
        options.inlier_distance_mm * options.inlier_distance_mm,
        at_floor ? options.kernel_scale_mm : std::max(options.kernel_scale_mm, gate),
        options.kernel,
        exact,
        moved_mm,
        region_lo,
        region_hi};
    const std::vector<std::size_t>& points =
        full ? kAll : (exact || grid_subset.empty() ? coarse : grid_subset);
    const Accumulator acc =
        accumulate(model, scan, points, T, c, settings, options.execution, cache);
    result.iterations = it + 1;
    ++stage_iterations;
    if (acc.gated < 6) {
      result.T_model_scan = T;
      result.reason = "only " + std::to_string(acc.gated) + " scan points within " +
                      std::to_string(gate) + " mm of the model (iteration " +
                      std::to_string(it + 1) + ")";
      return result;
    }
    if (full) {
      last = acc;
      have_last_full = true;
    }
    // Gauss-Newton step; a tiny Levenberg damping keeps exactly singular systems (a plane) finite.
    const double damping = 1e-12 * std::max(acc.H.diagonal().maxCoeff(), 1e-300);
    Matrix6d H = acc.H + damping * Matrix6d::Identity();
    if (options.free_rotation) {
      // A stiff spring against the free rotation about its axis: the step stays orthogonal to it.
      Vector6d f;
      f << options.free_axis_model, options.free_axis_model.cross(c - options.free_point_model_mm);
      H += acc.H.diagonal().maxCoeff() * f * f.transpose() / f.squaredNorm();
    }
    const Vector6d xi = -H.ldlt().solve(acc.b);
    if (!xi.allFinite()) {
      result.T_model_scan = T;
      result.reason = "the normal equations could not be solved (non-finite step)";
      return result;
    }
    const Eigen::Vector3d omega = xi.head<3>();
    const Eigen::Vector3d v = xi.tail<3>();
    // p -> exp(omega) (p - c) + c + v, applied on the left of T.
    const double angle = omega.norm();
    const Eigen::Matrix3d dR = angle > 0.0
                                   ? Eigen::AngleAxisd(angle, omega / angle).toRotationMatrix()
                                   : Eigen::Matrix3d::Identity();
    Eigen::Isometry3d T_new = Eigen::Isometry3d::Identity();
    T_new.linear() = dR * T.linear();
    T_new.translation() = dR * (T.translation() - c) + c + v;
    // Keep R orthonormal over many products.
    T_new.linear() = Eigen::Quaterniond(T_new.linear()).normalized().toRotationMatrix();
    moved_mm += (1.0 + 1e-9) *
                (angle * (scan_radius_mm + (T * scan_centroid - c).norm()) + v.norm() + 1e-9);
    T = T_new;

    const double rms_d = std::sqrt(acc.sum_d2 / static_cast<double>(acc.gated));
    const double new_gate = std::clamp(kGateFactor * rms_d, gate_floor, gate);
    const bool gate_settled = new_gate > gate * (1.0 - 1e-3);
    gate = new_gate;

    const bool small_step =
        stage == Stage::kSubsetGrid
            ? (v.norm() < kCoarseTranslationTolMm && angle < kCoarseRotationTolRad)
            : (v.norm() < options.translation_tolerance_mm &&
               angle < options.rotation_tolerance_rad);
    const bool stall_step = v.norm() < kStallFactor * options.translation_tolerance_mm &&
                            angle < kStallFactor * options.rotation_tolerance_rad;
    stalled_iterations = full && stall_step && gate_settled ? stalled_iterations + 1 : 0;
    bool cycled = false;
    if (full && gate_settled) {
      for (int k = 0; k < std::min(recent_count, kCycleLength) && !cycled; ++k) {
        const Eigen::Isometry3d& P = recent[static_cast<std::size_t>(k)];
        cycled = (T * c - P * c).norm() < options.translation_tolerance_mm &&
                 Eigen::AngleAxisd(T.linear() * P.linear().transpose()).angle() <
                     options.rotation_tolerance_rad;
      }
      recent[static_cast<std::size_t>(recent_count % kCycleLength)] = T;
      ++recent_count;
    } else {
      recent_count = 0;
    }
    if (full && gate_settled &&
        (small_step || stalled_iterations >= kStallIterations || cycled)) {
      result.converged = true;
      break;
    }
    // Next stage once this one has settled (or has used a third of the iteration budget).
    if (!full && (small_step || stage_iterations >= std::max(1, options.max_iterations / 3))) {
      stage = stage == Stage::kSubsetGrid ? Stage::kSubsetExact : Stage::kFull;
      stage_iterations = 0;
    }
  }
  result.T_model_scan = T;

  if (!have_last_full) {
    const PassSettings settings{gate * gate,
                                options.inlier_distance_mm * options.inlier_distance_mm,
                                options.kernel_scale_mm,
                                options.kernel,
                                true,
                                moved_mm,
                                region_lo,
                                region_hi};
    last = accumulate(model, scan, kAll, T, c, settings, options.execution, cache);
  }
  // Statistics of the last full pass (taken before its step, which was below the tolerances).
  result.inlier_count = static_cast<int>(last.inliers);
  result.region_count = static_cast<int>(last.in_region + last.continuing);
  result.fitness = result.region_count > 0 ? static_cast<double>(last.inliers) /
                                                 static_cast<double>(result.region_count)
                                           : 0.0;
  result.inlier_rmse_mm =
      last.inliers > 0 ? std::sqrt(last.inlier_r2 / static_cast<double>(last.inliers)) : 0.0;
  // Information about the model origin: xi_c = A xi_o, H_o = A^T H_c A.
  const Matrix6d A_c_from_o = movePerturbation(c);  // perturbation about 0 expressed about c
  result.information = A_c_from_o.transpose() * last.H * A_c_from_o;
  if (last.gated >= 6) {
    const Eigen::Vector3d m = last.sum_p / static_cast<double>(last.gated);  // centroid - c
    const double radius2 = last.sum_pp / static_cast<double>(last.gated) - m.squaredNorm();
    const Matrix6d A_c_from_m = movePerturbation(-m);
    Matrix6d H_m = A_c_from_m.transpose() * last.H * A_c_from_m;
    const double L = std::sqrt(std::max(radius2, 1e-300));
    H_m.topRows<3>() /= L;
    H_m.leftCols<3>() /= L;
    if (options.free_rotation) {
      // The free rotation in these scaled coordinates about the centroid c + m; the analysis on
      // the 5 motions orthogonal to it.
      const Eigen::Vector3d& a = options.free_axis_model;
      Vector6d f;
      f << L * a, a.cross(c + m - options.free_point_model_mm);
      const Eigen::HouseholderQR<Vector6d> qr(f);
      const Matrix6d Q_full = qr.householderQ();
      const Eigen::Matrix<double, 6, 5> Q = Q_full.rightCols<5>();
      const Eigen::Matrix<double, 5, 5> H5 = Q.transpose() * H_m * Q;
      const Eigen::SelfAdjointEigenSolver<Eigen::Matrix<double, 5, 5>> eig(H5);
      const double lmax = eig.eigenvalues()(4);
      const double lmin = std::max(eig.eigenvalues()(0), 0.0);
      result.condition_ratio = lmax > 0.0 ? lmin / lmax : 0.0;
      result.weak_share = lmin / static_cast<double>(last.gated);
      result.weak_direction = Q * eig.eigenvectors().col(0);
    } else {
      const Eigen::SelfAdjointEigenSolver<Matrix6d> eig(H_m);
      const double lmax = eig.eigenvalues()(5);
      const double lmin = std::max(eig.eigenvalues()(0), 0.0);
      result.condition_ratio = lmax > 0.0 ? lmin / lmax : 0.0;
      result.weak_share = lmin / static_cast<double>(last.gated);
      result.weak_direction = eig.eigenvectors().col(0);
    }
  }

  std::ostringstream why;
  if (!result.converged)
    why << "did not converge in " << options.max_iterations << " iterations";
  else if (result.fitness < options.min_fitness)
    why << "fitness " << result.fitness << " below " << options.min_fitness
        << " (the scan does not match the model here)";
  else if (result.condition_ratio < options.min_condition_ratio ||
           result.weak_share < options.min_weak_share) {
    // The least constrained motion, named as a rotation or a translation (whichever block of
    // the scaled eigenvector is larger), in the model frame.
    const Vector6d& d = result.weak_direction;
    const bool rotation = d.head<3>().norm() > d.tail<3>().norm();
    const Eigen::Vector3d axis = (rotation ? d.head<3>() : d.tail<3>()).normalized();
    why.precision(3);
    why << (result.condition_ratio < options.min_condition_ratio ? "ill-conditioned: " : "")
        << "weak direction: " << (rotation ? "rotation about (" : "translation along (") << axis.x()
        << ", " << axis.y() << ", " << axis.z() << ") [model frame] held by " << result.weak_share
        << " of the points (min " << options.min_weak_share << "), information eigenvalue ratio "
        << result.condition_ratio << " (min " << options.min_condition_ratio
        << "): the scanned surface does not constrain all 6 degrees of freedom";
  } else if (result.inlier_rmse_mm > options.max_inlier_rmse_mm)
    why << "inlier RMSE " << result.inlier_rmse_mm << " mm above " << options.max_inlier_rmse_mm
        << " mm";
  result.reason = why.str();
  result.registered = result.reason.empty();
  return result;
}

}  // namespace lscan::registration
