#include "registration/global_alignment.hpp"

#include <pcl/features/normal_3d.h>
#include <pcl/point_cloud.h>
#include <pcl/point_types.h>
#include <pcl/search/kdtree.h>
#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <Eigen/Geometry>
#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cmath>
#include <numbers>
#include <optional>
#include <random>
#include <unordered_map>
#include <vector>

namespace lscan::registration {

/// The model's downsampled oriented points and the hash of their point pair features.
struct GlobalAligner::PairTable {
  struct Entry {
    int32_t reference;  // model point the pair starts at
    float alpha_bins;   // angle of the second point about the reference normal, in angle bins
  };
  std::vector<Eigen::Vector3d> points;
  std::vector<Eigen::Vector3d> normals;
  std::unordered_map<uint64_t, std::vector<Entry>> pairs;
  double voxel_mm = 0.0;
  double max_distance_mm = 0.0;
};

namespace {

struct VoxelKeyHash {
  size_t operator()(const Eigen::Vector3i& k) const {
    return static_cast<size_t>(k.x()) * 73856093u ^ static_cast<size_t>(k.y()) * 19349663u ^
           static_cast<size_t>(k.z()) * 83492791u;
  }
};

/// Mean point (and mean normal if given) per voxel, in first-seen voxel order (deterministic).
void voxelDownsample(std::span<const Eigen::Vector3d> points,
                     const std::vector<Eigen::Vector3d>* normals, double voxel,
                     std::vector<Eigen::Vector3d>& out_points,
                     std::vector<Eigen::Vector3d>& out_normals) {
  std::unordered_map<Eigen::Vector3i, int, VoxelKeyHash> slot;
  std::vector<int> counts;
  out_points.clear();
  out_normals.clear();
  for (size_t i = 0; i < points.size(); ++i) {
    if (!points[i].allFinite()) continue;
    const Eigen::Vector3i key = (points[i] / voxel).array().floor().cast<int>();
    const auto [it, inserted] = slot.try_emplace(key, static_cast<int>(out_points.size()));
    if (inserted) {
      out_points.push_back(Eigen::Vector3d::Zero());
      out_normals.push_back(Eigen::Vector3d::Zero());
      counts.push_back(0);
    }
    const auto s = static_cast<size_t>(it->second);
    out_points[s] += points[i];
    if (normals) out_normals[s] += (*normals)[i];
    ++counts[s];
  }
  for (size_t s = 0; s < out_points.size(); ++s) {
    out_points[s] /= counts[s];
    if (normals && out_normals[s].norm() > 0) out_normals[s].normalize();
  }
}

/// Rotation taking n onto the x axis.
Eigen::Matrix3d rotationToX(const Eigen::Vector3d& n) {
  return Eigen::Quaterniond::FromTwoVectors(n, Eigen::Vector3d::UnitX()).toRotationMatrix();
}

/// Angle of the pair's second point about the x axis once the reference sits at the origin with
/// its normal along x (Drost et al. 2010, section 3.3).
double pairAngle(const Eigen::Matrix3d& R_ref, const Eigen::Vector3d& ref,
                 const Eigen::Vector3d& other) {
  const Eigen::Vector3d p = R_ref * (other - ref);
  return std::atan2(p.z(), p.y());
}

double angleBetween(const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  return std::atan2(a.cross(b).norm(), a.dot(b));
}

/// Quantised point pair feature F = (|d|, angle(n1, d), angle(n2, d), angle(n1, n2)), eq. (1) of
/// Drost et al. 2010; nullopt for coincident points.
std::optional<uint64_t> pairKey(const Eigen::Vector3d& p1, const Eigen::Vector3d& n1,
                                const Eigen::Vector3d& p2, const Eigen::Vector3d& n2,
                                double distance_step, double angle_step) {
  const Eigen::Vector3d d = p2 - p1;
  const double len = d.norm();
  if (len <= 0.0) return std::nullopt;
  const auto q = [&](double v, double step) {
    return static_cast<uint64_t>(std::max(0.0, v / step));
  };
  return q(len, distance_step) | q(angleBetween(n1, d), angle_step) << 16 |
         q(angleBetween(n2, d), angle_step) << 24 | q(angleBetween(n1, n2), angle_step) << 32;
}

struct Hypothesis {
  Eigen::Isometry3d T_model_scan;
  int votes;
};

/// Same object pose (compared at the model point `at_model_mm`, in the scan frame)?
bool samePose(const Eigen::Isometry3d& a, const Eigen::Isometry3d& b,
              const Eigen::Vector3d& at_model_mm, double mm, double rad) {
  const double moved = (a.inverse() * at_model_mm - b.inverse() * at_model_mm).norm();
  const double angle = Eigen::AngleAxisd(a.linear().transpose() * b.linear()).angle();
  return moved < mm && angle < rad;
}

/// How a pose accounts for each scan point: bit 1 "near" (inside the model's fitness region, or
/// beyond it on the plane of its closest model point: IcpResult::region_count), bit 2
/// "explained" (its closest model point within inlier_mm: IcpResult::inlier_count).
void explainedPoints(const RegistrationModel& model, const FitnessRegion& region,
                     const Eigen::Isometry3d& T_model_scan,
                     std::span<const Eigen::Vector3d> points_scan_mm, double inlier_mm,
                     std::vector<std::uint8_t>& out) {
  out.assign(points_scan_mm.size(), 0);
  const double inlier2 = inlier_mm * inlier_mm;
  for (size_t i = 0; i < points_scan_mm.size(); ++i) {
    const Eigen::Vector3d p = T_model_scan * points_scan_mm[i];
    bool near = region.contains(p);
    bool explained = false;
    const int j = model.closestPoint(p);
    if (j >= 0) {
      const Eigen::Vector3d d = p - model.points_mm()[static_cast<size_t>(j)];
      const double r = model.normals()[static_cast<size_t>(j)].dot(d);
      explained = d.squaredNorm() <= inlier2;
      near = near || r * r <= inlier2;
    }
    out[i] = static_cast<std::uint8_t>((near ? 1 : 0) | (explained ? 2 : 0));
  }
}

SharedFitness sharedFitness(const std::vector<std::uint8_t>& a, const std::vector<std::uint8_t>& b) {
  SharedFitness f;
  int explained_a = 0, explained_b = 0;
  for (size_t i = 0; i < a.size(); ++i) {
    if (!((a[i] | b[i]) & 1)) continue;
    ++f.shared;
    explained_a += (a[i] & 2) != 0;
    explained_b += (b[i] & 2) != 0;
  }
  if (f.shared > 0) {
    f.a = static_cast<double>(explained_a) / f.shared;
    f.b = static_cast<double>(explained_b) / f.shared;
  }
  return f;
}

}  // namespace

GlobalAligner::GlobalAligner(const RegistrationModel& model, const GlobalAlignmentOptions& options)
    : model_(model), options_(options), table_(std::make_unique<PairTable>()) {
  Eigen::Vector3d lo = model.points_mm().front(), hi = lo;
  for (const auto& p : model.points_mm()) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  const double diagonal = (hi - lo).norm();
  table_->voxel_mm = options_.voxel_mm > 0.0 ? options_.voxel_mm : 0.05 * diagonal;
  table_->max_distance_mm = diagonal;
  std::vector<Eigen::Vector3d> points, normals;
  voxelDownsample(model.points_mm(), &model.normals(), table_->voxel_mm, points, normals);
  for (size_t i = 0; i < points.size(); ++i) {
    if (normals[i].norm() < 0.5) continue;  // opposite normals averaged away (a thin wall)
    table_->points.push_back(points[i]);
    table_->normals.push_back(normals[i]);
  }
  const double angle_step = 2.0 * std::numbers::pi / options_.angle_bins;
  const auto n = table_->points.size();
  for (size_t r = 0; r < n; ++r) {
    const Eigen::Matrix3d R = rotationToX(table_->normals[r]);
    for (size_t i = 0; i < n; ++i) {
      if (i == r) continue;
      const auto key = pairKey(table_->points[r], table_->normals[r], table_->points[i],
                               table_->normals[i], table_->voxel_mm, angle_step);
      if (!key) continue;
      table_->pairs[*key].push_back(
          {static_cast<int32_t>(r),
           static_cast<float>(pairAngle(R, table_->points[r], table_->points[i]) / angle_step)});
    }
  }
}

GlobalAligner::~GlobalAligner() = default;

SharedFitness sharedFitness(const RegistrationModel& model, const IcpOptions& options,
                            const Eigen::Isometry3d& T_model_scan_a,
                            const Eigen::Isometry3d& T_model_scan_b,
                            std::span<const Eigen::Vector3d> points_scan_mm) {
  const FitnessRegion region = fitnessRegion(model, options);
  std::vector<std::uint8_t> a, b;
  explainedPoints(model, region, T_model_scan_a, points_scan_mm, options.inlier_distance_mm, a);
  explainedPoints(model, region, T_model_scan_b, points_scan_mm, options.inlier_distance_mm, b);
  return sharedFitness(a, b);
}

double GlobalAligner::coverageCellMm() const {
  return options_.coverage_cell_mm > 0.0 ? options_.coverage_cell_mm
                                         : options_.icp.inlier_distance_mm;
}

GlobalAlignmentResult GlobalAligner::align(
    std::span<const Eigen::Vector3d> points_scan_mm,
    const std::optional<Eigen::Vector3d>& viewpoint_scan_mm,
    const ViewFootprint* footprint) const {
  GlobalAlignmentResult result;
  const auto start = std::chrono::steady_clock::now();
  const auto since = [](std::chrono::steady_clock::time_point t) {
    return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() -
                                                                t)
        .count();
  };
  const auto non_finite = std::count_if(points_scan_mm.begin(), points_scan_mm.end(),
                                        [](const Eigen::Vector3d& p) { return !p.allFinite(); });
  if (non_finite > 0) {
    result.icp.reason = "the scan has " + std::to_string(non_finite) +
                        " non-finite (NaN or inf) points; remove them first";
    return result;
  }
  const double voxel = table_->voxel_mm;
  std::vector<Eigen::Vector3d> points, unused_normals;
  voxelDownsample(points_scan_mm, nullptr, voxel, points, unused_normals);
  if (points.size() < 10) {
    result.icp.reason = "the scan has too few points for global alignment (" +
                        std::to_string(points.size()) + " voxels of " + std::to_string(voxel) +
                        " mm)";
    return result;
  }
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  for (const auto& p : points) centroid += p;
  centroid /= static_cast<double>(points.size());
  const Eigen::Vector3d viewpoint =
      viewpoint_scan_mm.value_or(centroid + Eigen::Vector3d(0, 0, 1000));

  // Scan normals by local PCA of the full scan around each downsampled point, oriented towards
  // the sensor.
  std::vector<Eigen::Vector3d> scan_points, scan_normals;
  {
    auto surface = pcl::make_shared<pcl::PointCloud<pcl::PointNormal>>();
    for (const auto& p : points_scan_mm) {
      if (!p.allFinite()) continue;
      pcl::PointNormal q;
      q.getVector3fMap() = p.cast<float>();
      surface->push_back(q);
    }
    auto keypoints = pcl::make_shared<pcl::PointCloud<pcl::PointNormal>>();
    for (const auto& p : points) {
      pcl::PointNormal q;
      q.getVector3fMap() = p.cast<float>();
      keypoints->push_back(q);
    }
    pcl::NormalEstimation<pcl::PointNormal, pcl::PointNormal> estimator;
    estimator.setInputCloud(keypoints);
    estimator.setSearchSurface(surface);
    estimator.setSearchMethod(pcl::make_shared<pcl::search::KdTree<pcl::PointNormal>>());
    estimator.setRadiusSearch(options_.normal_radius_mm > 0 ? options_.normal_radius_mm
                                                            : 2.0 * voxel);
    estimator.setViewPoint(static_cast<float>(viewpoint.x()), static_cast<float>(viewpoint.y()),
                           static_cast<float>(viewpoint.z()));
    pcl::PointCloud<pcl::PointNormal> with_normals;
    estimator.compute(with_normals);
    for (size_t i = 0; i < with_normals.size(); ++i) {
      const Eigen::Vector3d nrm = with_normals[i].getNormalVector3fMap().cast<double>();
      if (!nrm.allFinite() || nrm.norm() < 0.5) continue;
      scan_points.push_back(points[i]);
      scan_normals.push_back(nrm.normalized());
    }
  }
  if (scan_points.size() < 10) {
    result.icp.reason = "too few scan points with a normal for global alignment";
    return result;
  }

  // Voting (Drost et al. 2010, section 3.4): per reference point, an accumulator over
  // (model reference point, rotation angle bin). Reference points vote independently (in
  // parallel, one accumulator per thread); their peaks are kept in reference order.
  const int bins = options_.angle_bins;
  const double angle_step = 2.0 * std::numbers::pi / bins;
  const size_t n_model = table_->points.size();
  const double max2 = table_->max_distance_mm * table_->max_distance_mm;
  const size_t reference_stride = static_cast<size_t>(std::max(1, options_.reference_stride));
  const size_t reference_count = (scan_points.size() + reference_stride - 1) / reference_stride;
  std::vector<std::optional<Hypothesis>> peaks(reference_count);
  tbb::enumerable_thread_specific<std::vector<int>> accumulators(
      [&] { return std::vector<int>(n_model * static_cast<size_t>(bins)); });
  const auto vote = [&](size_t slot, std::vector<int>& accumulator) {
    const size_t r = slot * reference_stride;
    std::fill(accumulator.begin(), accumulator.end(), 0);
    const Eigen::Matrix3d R_s = rotationToX(scan_normals[r]);
    for (size_t i = 0; i < scan_points.size(); ++i) {
      if (i == r || (scan_points[i] - scan_points[r]).squaredNorm() > max2) continue;
      const auto key = pairKey(scan_points[r], scan_normals[r], scan_points[i], scan_normals[i],
                               voxel, angle_step);
      if (!key) continue;
      const auto found = table_->pairs.find(*key);
      if (found == table_->pairs.end()) continue;
      // Rotation taking the model pair onto the scan pair: alpha_s - alpha_m in (-2 pi, 2 pi),
      // shifted by 2 pi to bins [0, 2 bins) and wrapped; bin b covers [b, b + 1) steps.
      const float shifted = static_cast<float>(
          (pairAngle(R_s, scan_points[r], scan_points[i]) + 2.0 * std::numbers::pi) / angle_step);
      for (const PairTable::Entry& e : found->second) {
        int bin = static_cast<int>(shifted - e.alpha_bins);
        bin = bin >= bins ? bin - bins : bin;
        bin = std::clamp(bin, 0, bins - 1);
        ++accumulator[static_cast<size_t>(e.reference) * static_cast<size_t>(bins) +
                      static_cast<size_t>(bin)];
      }
    }
    const auto peak = std::max_element(accumulator.begin(), accumulator.end());
    if (*peak < 3) return;
    const auto flat = static_cast<size_t>(peak - accumulator.begin());
    const size_t m = flat / static_cast<size_t>(bins);
    const double alpha = (static_cast<double>(flat % static_cast<size_t>(bins)) + 0.5) * angle_step;
    // p_scan = s_r + R_s^T R_x(alpha) R_m (p_model - m_r)
    const Eigen::Matrix3d R =
        R_s.transpose() * Eigen::AngleAxisd(alpha, Eigen::Vector3d::UnitX()).toRotationMatrix() *
        rotationToX(table_->normals[m]);
    Eigen::Isometry3d T_scan_model = Eigen::Isometry3d::Identity();
    T_scan_model.linear() = R;
    T_scan_model.translation() = scan_points[r] - R * table_->points[m];
    peaks[slot] = Hypothesis{T_scan_model.inverse(), *peak};
  };
  tbb::parallel_for(tbb::blocked_range<size_t>(0, reference_count, 4),
                    [&](const tbb::blocked_range<size_t>& range) {
                      std::vector<int>& accumulator = accumulators.local();
                      for (size_t slot = range.begin(); slot != range.end(); ++slot)
                        vote(slot, accumulator);
                    });
  std::vector<Hypothesis> hypotheses;
  for (const auto& peak : peaks) {
    if (peak) hypotheses.push_back(*peak);
  }

  // Pose clustering: greedy, strongest first; a cluster's weight is the sum of its votes.
  std::sort(hypotheses.begin(), hypotheses.end(),
            [](const Hypothesis& a, const Hypothesis& b) { return a.votes > b.votes; });
  const Eigen::Vector3d model_centre = model_.centroid_mm();
  std::vector<Hypothesis> clusters;
  for (const Hypothesis& h : hypotheses) {
    auto it = std::find_if(clusters.begin(), clusters.end(), [&](const Hypothesis& c) {
      return samePose(c.T_model_scan, h.T_model_scan, model_centre, 2.0 * voxel, 2.0 * angle_step);
    });
    if (it == clusters.end())
      clusters.push_back(h);
    else
      it->votes += h.votes;
  }
  std::stable_sort(clusters.begin(), clusters.end(),
                   [](const Hypothesis& a, const Hypothesis& b) { return a.votes > b.votes; });
  result.hypotheses_scored = static_cast<int>(clusters.size());
  if (clusters.empty()) {
    result.icp.reason =
        "no pose hypothesis from the voting (the scan shares no feature with the model)";
    return result;
  }

  // Screen the strongest clusters with a quick ICP on a subset of the scan, then refine the best
  // on every point. The ambiguity test compares the screening scores of distinct poses.
  std::vector<Eigen::Vector3d> subset;
  const size_t stride = std::max<size_t>(1, points_scan_mm.size() / 3000);
  for (size_t i = 0; i < points_scan_mm.size(); i += stride) subset.push_back(points_scan_mm[i]);
  IcpOptions final_icp = options_.icp;
  if (options_.symmetry.axial) {
    final_icp.free_rotation = true;
    final_icp.free_axis_model = options_.symmetry.axis_model;
    final_icp.free_point_model_mm = options_.symmetry.point_model_mm;
  }
  IcpOptions quick = final_icp;
  quick.max_iterations = std::min(quick.max_iterations, 30);
  quick.translation_tolerance_mm = std::max(quick.translation_tolerance_mm, 1e-3);
  quick.rotation_tolerance_rad = std::max(quick.rotation_tolerance_rad, 1e-5);
  // The screenings are independent: one serial ICP per hypothesis, in parallel.
  quick.execution = Execution::kSerial;
  const size_t refine =
      std::min(clusters.size(), static_cast<size_t>(std::max(1, options_.hypotheses_refined)));
  std::optional<ViewFootprint> own_footprint;
  if (!footprint) {
    own_footprint.emplace(points_scan_mm, viewpoint, coverageCellMm());
    footprint = &*own_footprint;
  }
  struct Screened {
    IcpResult icp;
    double coverage = 0.0;
    double score = 0.0;  // fitness x coverage
  };
  std::vector<Screened> screened(refine);
  tbb::parallel_for(size_t{0}, refine, [&](size_t k) {
    screened[k].icp = alignScanToModel(model_, subset, clusters[k].T_model_scan, quick);
    screened[k].coverage =
        viewCoverage(model_, screened[k].icp.T_model_scan, points_scan_mm, *footprint).share();
    screened[k].score = screened[k].icp.fitness * screened[k].coverage;
  });
  result.hypotheses_refined = static_cast<int>(refine);
  // The screenings that passed their quick check first, then by score (fitness x coverage).
  std::sort(screened.begin(), screened.end(), [](const Screened& x, const Screened& y) {
    if (x.icp.registered != y.icp.registered) return x.icp.registered;
    return x.score > y.score;
  });
  // Distinct poses that would themselves be accepted (they cover what they should) are compared
  // with the best on the same scan points: those near either pose (sharedFitness).
  const FitnessRegion region = fitnessRegion(model_, options_.icp);
  std::vector<std::uint8_t> best_points, rival_points;
  // How far the best leads a rival: the explained shares' difference less the share the best
  // leaves unexplained. Below the margin the answer is ambiguous: when the best does not explain
  // the scan either (another object, a scaled copy of the part), a rival nearly as good is an
  // alternative, not a runner-up.
  const auto lead = [](const SharedFitness& f) { return f.a - f.b - (1.0 - f.a); };
  std::optional<SharedFitness> closest_rival;  // .a: the best, .b: the rival
  for (size_t k = 1; k < screened.size(); ++k) {
    if (!screened[k].icp.converged) continue;
    const SymmetricDifference d = differenceUpToSymmetry(
        options_.symmetry, screened[k].icp.T_model_scan.inverse(),
        screened.front().icp.T_model_scan.inverse(), model_centre);
    if (d.translation_mm < 2.0 && d.rotation_rad < 2.0 * std::numbers::pi / 180.0) continue;
    result.runner_up_fitness = std::max(result.runner_up_fitness, screened[k].score);
    if (screened[k].coverage < options_.min_coverage) continue;
    if (best_points.empty()) {
      explainedPoints(model_, region, screened.front().icp.T_model_scan, subset,
                      options_.icp.inlier_distance_mm, best_points);
    }
    explainedPoints(model_, region, screened[k].icp.T_model_scan, subset,
                    options_.icp.inlier_distance_mm, rival_points);
    const SharedFitness f = sharedFitness(best_points, rival_points);
    if (!closest_rival || lead(f) < lead(*closest_rival)) closest_rival = f;
  }
  result.best_score = screened.front().score;
  result.search_ns = since(start);
  const auto refine_start = std::chrono::steady_clock::now();
  result.icp =
      alignScanToModel(model_, points_scan_mm, screened.front().icp.T_model_scan, final_icp);
  result.coverage = viewCoverage(model_, result.icp.T_model_scan, points_scan_mm, *footprint);
  result.refine_ns = since(refine_start);
  if (result.icp.registered && result.icp.fitness < options_.min_fitness) {
    result.icp.registered = false;
    result.icp.reason = "fitness " + std::to_string(result.icp.fitness) + " below " +
                        std::to_string(options_.min_fitness) +
                        " for a pose found without a guess (another object?)";
  } else if (result.icp.registered && result.coverage.share() < options_.min_coverage) {
    result.icp.registered = false;
    result.icp.reason = "the scan covers " + std::to_string(result.coverage.share()) +
                        " of the model's surface it should show at the best pose (min " +
                        std::to_string(options_.min_coverage) +
                        "): too little of the part seen, or another object";
  } else if (result.icp.registered && result.coverage.seen_share() < options_.min_seen_share) {
    result.icp.registered = false;
    result.icp.reason = "too little of the part seen: " +
                        std::to_string(result.coverage.seen_share()) +
                        " of its visible side was in view at the best pose (min " +
                        std::to_string(options_.min_seen_share) + ")";
  } else if (result.icp.registered &&
             result.runner_up_fitness > result.best_score - options_.min_fitness_margin) {
    result.icp.registered = false;
    result.icp.reason = "ambiguous: a different pose fits almost as well (score " +
                        std::to_string(result.runner_up_fitness) + " vs " +
                        std::to_string(result.best_score) + ", fitness x coverage)";
  } else if (result.icp.registered && closest_rival &&
             lead(*closest_rival) < options_.min_fitness_margin) {
    result.icp.registered = false;
    result.icp.reason = "ambiguous: a different pose that covers the scan as well fits almost as "
                        "well (it explains " + std::to_string(closest_rival->b) + " vs " +
                        std::to_string(closest_rival->a) + " of the " +
                        std::to_string(closest_rival->shared) +
                        " screening points near either pose)";
  }
  return result;
}

}  // namespace lscan::registration
