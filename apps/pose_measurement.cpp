#include "apps/pose_measurement.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <limits>
#include <sstream>
#include <utility>

#include "calib/input_error.hpp"
#include "calib/plane_fit.hpp"
#include "calib/resident.hpp"
#include "registration/icp.hpp"

namespace lscan::apps {

namespace {

std::int64_t nsSince(std::chrono::steady_clock::time_point t) {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(std::chrono::steady_clock::now() - t)
      .count();
}

/// The q-quantile (0..1) of `values` (reordered).
double quantile(std::vector<double>& values, double q) {
  const auto k = static_cast<std::ptrdiff_t>(q * static_cast<double>(values.size() - 1));
  std::nth_element(values.begin(), values.begin() + k, values.end());
  return values[static_cast<std::size_t>(k)];
}

/// Extent between the lo_q and 1 - lo_q quantiles along `axis` of the points selected by `keep`
/// (`values`: scratch).
template <typename Keep>
std::pair<double, double> robustRange(const std::vector<Eigen::Vector3d>& points,
                                      const Eigen::Vector3d& axis, Keep keep, double lo_q,
                                      std::vector<double>& values) {
  values.clear();
  for (std::size_t i = 0; i < points.size(); ++i) {
    if (keep(i)) values.push_back(axis.dot(points[i]));
  }
  if (values.empty()) return {0.0, 0.0};
  const double lo = quantile(values, lo_q);
  const double hi = quantile(values, 1.0 - lo_q);
  return {lo, hi};
}

}  // namespace

Eigen::Vector3d defaultViewpointBaseMm(std::span<const Eigen::Vector3d> points_base_mm) {
  Eigen::Vector3d centroid = Eigen::Vector3d::Zero();
  std::size_t n = 0;
  for (const Eigen::Vector3d& p : points_base_mm) {
    if (!p.allFinite()) continue;
    centroid += p;
    ++n;
  }
  if (n > 0) centroid /= static_cast<double>(n);
  return centroid + 1000.0 * Eigen::Vector3d::UnitZ();
}

void MeasurementWorkspace::reserve(std::size_t points_count) {
  // The pages are mapped here, not in a later measurement.
  reserveResident(points, points_count, Eigen::Vector3d::Zero().eval());
  reserveResident(signed_mm, points_count, 0.0);
  reserveResident(values, points_count, 0.0);
}

SupportPlaneCrop cropSupportPlane(std::vector<Eigen::Vector3d>& points_base_mm,
                                  const Eigen::Vector3d& viewpoint_base_mm,
                                  const SupportPlaneOptions& options) {
  MeasurementWorkspace workspace;
  return cropSupportPlane(points_base_mm, viewpoint_base_mm, options, workspace);
}

SupportPlaneCrop cropBelowPlane(std::vector<Eigen::Vector3d>& points_base_mm,
                                const Eigen::Vector3d& normal_base, double offset_mm,
                                const Eigen::Vector3d& viewpoint_base_mm, double keep_above_mm) {
  SupportPlaneCrop crop;
  Eigen::Vector3d normal = normal_base;
  double offset = offset_mm;
  if (normal.dot(viewpoint_base_mm) - offset < 0.0) {
    normal = -normal;
    offset = -offset;
  }
  std::size_t kept = 0;
  for (const Eigen::Vector3d& p : points_base_mm) {
    if (normal.dot(p) - offset > keep_above_mm) points_base_mm[kept++] = p;
  }
  crop.found = true;
  crop.configured = true;
  crop.normal_base = normal;
  crop.offset_mm = offset;
  crop.removed = points_base_mm.size() - kept;
  points_base_mm.resize(kept);
  return crop;
}

SupportPlaneCrop cropSupportPlane(std::vector<Eigen::Vector3d>& points_base_mm,
                                  const Eigen::Vector3d& viewpoint_base_mm,
                                  const SupportPlaneOptions& options,
                                  MeasurementWorkspace& workspace) {
  SupportPlaneCrop crop;
  if (options.plane_given) {
    const Eigen::Vector3d n = options.plane_base.head<3>();
    const double norm = n.norm();
    if (!(norm > 0.0) || !options.plane_base.allFinite()) {
      crop.note = "the configured support plane has no normal";
      return crop;
    }
    return cropBelowPlane(points_base_mm, n / norm, options.plane_base(3) / norm,
                          viewpoint_base_mm, options.keep_above_mm);
  }
  const std::size_t n = points_base_mm.size();
  if (n < 100) {
    crop.note = "too few points to look for a support plane";
    return crop;
  }
  std::vector<Eigen::Vector3d> remaining;
  const std::size_t stride =
      std::max<std::size_t>(1, n / static_cast<std::size_t>(std::max(100, options.sample_points)));
  for (std::size_t i = 0; i < n; i += stride) remaining.push_back(points_base_mm[i]);
  const double subset_size = static_cast<double>(remaining.size());
  std::vector<double>& signed_mm = workspace.signed_mm;
  signed_mm.resize(n);
  std::ostringstream notes;
  notes.precision(3);
  bool have = false;
  double best_depth = 0.0;  // distance of the viewpoint from the chosen plane
  for (int k = 0; k < std::max(1, options.max_planes); ++k) {
    if (remaining.size() < 3) break;
    calib::PlaneFitOptions fit_options;
    fit_options.inlier_threshold_mm = options.inlier_mm;
    fit_options.ransac_iterations = 300;
    fit_options.min_inlier_fraction =
        std::min(1.0, options.min_share * subset_size / static_cast<double>(remaining.size()));
    std::string why;
    const std::optional<calib::PlaneFit> fit = calib::fitLaserPlane(remaining, fit_options, &why);
    if (!fit) {
      if (k == 0) notes << "no dominant plane (" << why << ")";
      break;
    }
    // What the next round sees: the points off this plane.
    std::size_t left = 0;
    for (std::size_t i = 0; i < remaining.size(); ++i) {
      if (!fit->inlier_mask[i]) remaining[left++] = remaining[i];
    }
    remaining.resize(left);

    Eigen::Vector3d normal = fit->plane.normal_cam;  // the fit's frame is the points' frame: base
    double offset = fit->plane.distance_mm;
    if (normal.dot(viewpoint_base_mm) - offset < 0.0) {
      normal = -normal;
      offset = -offset;
    }
    std::size_t on_plane = 0, above = 0, off_plane = 0;
    for (std::size_t i = 0; i < n; ++i) {
      signed_mm[i] = normal.dot(points_base_mm[i]) - offset;
      if (std::abs(signed_mm[i]) <= options.inlier_mm) {
        ++on_plane;
      } else {
        ++off_plane;
        if (signed_mm[i] > options.keep_above_mm) ++above;
      }
    }
    if (k > 0) notes << "; ";
    notes << "plane " << k + 1 << ": ";
    const double share = static_cast<double>(on_plane) / static_cast<double>(n);
    if (share < options.min_share) {
      notes << "holds only " << 100 * share << " % of the points";
      break;  // the next planes are smaller still
    }
    if (above < 100 || static_cast<double>(above) <
                           options.min_above_share * static_cast<double>(off_plane)) {
      notes << "not below the other points (" << above << " of " << off_plane
            << " on the sensor's side)";
      continue;
    }
    // In-plane axes; the plane must reach past the other points' footprint on min_sides sides.
    const Eigen::Vector3d u = normal.unitOrthogonal();
    const Eigen::Vector3d v = normal.cross(u);
    int sides = 0;
    double widest = -std::numeric_limits<double>::infinity();
    for (const Eigen::Vector3d& axis : {u, v}) {
      const auto plane = robustRange(
          points_base_mm, axis,
          [&](std::size_t i) { return std::abs(signed_mm[i]) <= options.inlier_mm; }, 0.002,
          workspace.values);
      const auto object = robustRange(
          points_base_mm, axis,
          [&](std::size_t i) { return signed_mm[i] > options.keep_above_mm; }, 0.01,
          workspace.values);
      for (const double margin : {object.first - plane.first, plane.second - object.second}) {
        sides += margin >= options.min_margin_mm;
        widest = std::max(widest, margin);
      }
    }
    if (sides < options.min_sides) {
      notes << "reaches past the other points by " << options.min_margin_mm << " mm on " << sides
            << " of 4 sides (widest margin " << widest << " mm, " << options.min_sides
            << " needed): not a support";
      continue;
    }
    notes << "a support";
    ++crop.candidates;
    const double depth = normal.dot(viewpoint_base_mm) - offset;
    if (!have || depth > best_depth) {
      have = true;
      best_depth = depth;
      crop.normal_base = normal;
      crop.offset_mm = offset;
    }
  }
  if (!have) {
    crop.note = notes.str();
    return crop;
  }
  std::size_t kept = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (crop.normal_base.dot(points_base_mm[i]) - crop.offset_mm > options.keep_above_mm) {
      points_base_mm[kept++] = points_base_mm[i];
    }
  }
  crop.found = true;
  crop.removed = n - kept;
  points_base_mm.resize(kept);
  return crop;
}

PoseMeasurer::PoseMeasurer(const registration::TriangleMesh& mesh, std::string model_file,
                           const PoseMeasurementOptions& options)
    : model_file_(std::move(model_file)), options_(options) {
  const auto start = std::chrono::steady_clock::now();
  model_diagonal_mm_ = registration::boundingBox(mesh).diagonal_mm();
  model_ = std::make_unique<registration::RegistrationModel>(
      registration::sampleSurface(mesh, options_.sampling), options_.model);
  options_.global.symmetry = options_.symmetry == SymmetrySource::kAuto
                                 ? registration::detectSymmetry(*model_)
                                 : registration::ModelSymmetry{};
  aligner_ = std::make_unique<registration::GlobalAligner>(*model_, options_.global);
  preparation_ns_ = nsSince(start);
}

PoseMeasurer::~PoseMeasurer() = default;

PoseMeasurement PoseMeasurer::measure(
    std::span<const Eigen::Vector3d> points_base_mm,
    const std::optional<Eigen::Vector3d>& viewpoint_base_mm,
    const std::optional<Eigen::Isometry3d>& T_base_object_guess,
    const SupportPlaneCrop* known_support) const {
  MeasurementWorkspace workspace;
  return measure(points_base_mm, workspace, viewpoint_base_mm, T_base_object_guess,
                 known_support);
}

PoseMeasurement PoseMeasurer::measure(
    std::span<const Eigen::Vector3d> points_base_mm, MeasurementWorkspace& workspace,
    const std::optional<Eigen::Vector3d>& viewpoint_base_mm,
    const std::optional<Eigen::Isometry3d>& T_base_object_guess,
    const SupportPlaneCrop* known_support) const {
  PoseMeasurement m;
  std::vector<Eigen::Vector3d>& points = workspace.points;
  points.clear();
  points.reserve(points_base_mm.size());
  for (const Eigen::Vector3d& p : points_base_mm) {
    if (p.allFinite()) points.push_back(p);
  }
  m.points_in = points.size();
  if (points.size() < 100) {
    m.reason = "the cloud has " + std::to_string(points.size()) + " finite points (< 100)";
    return m;
  }
  const Eigen::Vector3d viewpoint = viewpoint_base_mm.value_or(defaultViewpointBaseMm(points));

  const auto crop_start = std::chrono::steady_clock::now();
  // Where the sensor saw anything (support included): the coverage's footprint.
  const registration::ViewFootprint footprint(points, viewpoint, aligner_->coverageCellMm());
  if (known_support && known_support->found) {
    m.support = cropBelowPlane(points, known_support->normal_base, known_support->offset_mm,
                               viewpoint, options_.support.keep_above_mm);
  } else if (options_.support.enabled) {
    m.support = cropSupportPlane(points, viewpoint, options_.support, workspace);
  }
  m.crop_ns = nsSince(crop_start);
  m.points_used = points.size();
  if (points.size() < 100) {
    m.reason = "only " + std::to_string(points.size()) + " points left above the support plane";
    return m;
  }

  // Unit check: the cloud's robust extent (2 % .. 98 % per axis) against the model's size.
  double extent2 = 0.0;
  for (int a = 0; a < 3; ++a) {
    const auto range = robustRange(
        points, Eigen::Vector3d::Unit(a), [](std::size_t) { return true; }, 0.02, workspace.values);
    extent2 += (range.second - range.first) * (range.second - range.first);
  }
  const double extent = std::sqrt(extent2);
  const double ratio = extent / std::max(model_diagonal_mm_, 1e-300);
  std::ostringstream size;
  size.precision(4);
  size << "the cloud spans " << extent << " mm but the model " << model_diagonal_mm_ << " mm";
  if (ratio > options_.max_extent_ratio) {
    throw InputError(model_file_, 0, "",
                     "unit mismatch: " + size.str() +
                         " (is the model in metres? models are read in millimetres)");
  }
  if (ratio < 1.0 / options_.max_extent_ratio) {
    throw InputError(model_file_, 0, "",
                     "unit mismatch: " + size.str() +
                         " (is the cloud in metres? clouds are read in millimetres)");
  }

  if (T_base_object_guess) {
    const auto icp_start = std::chrono::steady_clock::now();
    registration::IcpOptions icp = options_.global.icp;
    if (symmetry().axial) {
      icp.free_rotation = true;
      icp.free_axis_model = symmetry().axis_model;
      icp.free_point_model_mm = symmetry().point_model_mm;
    }
    m.icp = registration::alignScanToModel(*model_, points, T_base_object_guess->inverse(), icp);
    m.coverage = registration::viewCoverage(*model_, m.icp.T_model_scan, points, footprint);
    m.icp_ns = nsSince(icp_start);
    std::ostringstream why;
    why.precision(3);
    if (m.icp.registered && m.coverage.share() < options_.global.min_coverage) {
      why << "the scan covers " << m.coverage.share()
          << " of the model's surface it should show at this pose (min "
          << options_.global.min_coverage << ")";
    } else if (m.icp.registered && m.coverage.seen_share() < options_.global.min_seen_share) {
      why << "too little of the part seen: " << m.coverage.seen_share()
          << " of its visible side was in view (min " << options_.global.min_seen_share << ")";
    }
    if (!why.str().empty()) {
      m.icp.registered = false;
      m.icp.reason = why.str();
    }
  } else {
    const registration::GlobalAlignmentResult g = aligner_->align(points, viewpoint, &footprint);
    m.coverage = g.coverage;
    m.global = true;
    m.icp = g.icp;
    m.hypotheses_scored = g.hypotheses_scored;
    m.hypotheses_refined = g.hypotheses_refined;
    m.runner_up_fitness = g.runner_up_fitness;
    m.global_ns = g.search_ns;
    m.icp_ns = g.refine_ns;
  }
  m.registered = m.icp.registered;
  m.reason = m.icp.reason;
  m.T_base_object = m.icp.T_model_scan.inverse();
  m.symmetry = symmetry();
  if (!m.symmetry.none()) m.T_base_object = registration::canonicalPose(m.symmetry, m.T_base_object);
  if (m.symmetry.axial) {
    m.free_axis_base = m.T_base_object.linear() * m.symmetry.axis_model;
    m.free_point_base_mm = m.T_base_object * m.symmetry.point_model_mm;
  }
  return m;
}

}  // namespace lscan::apps
