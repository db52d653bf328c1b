#include "pipeline/calibration_stage.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <atomic>
#include <exception>
#include <cmath>
#include <map>
#include <mutex>

#include "calib/camera_file_io.hpp"
#include "calib/input_error.hpp"
#include "calib/pose.hpp"
#include "pipeline/laser_difference.hpp"

namespace lscan::pipeline {
namespace {

constexpr double kRadToDeg = 57.295779513082320877;

std::string fmt(double v, int precision = 3) {
  char buf[64];
  std::snprintf(buf, sizeof buf, "%.*f", precision, v);
  return buf;
}

void checkSize(const GrayImage& image, const calib::CalibrationDataset& dataset,
               const calib::Capture& capture, const char* column) {
  if (image.width == dataset.image_width && image.height == dataset.image_height) return;
  throw InputError((dataset.directory / "captures.csv").string(), capture.csv_line, column,
                   "image is " + std::to_string(image.width) + "x" + std::to_string(image.height) +
                       ", dataset.yaml says " + std::to_string(dataset.image_width) + "x" +
                       std::to_string(dataset.image_height));
}

/// The convex hull of 2-D points, counter-clockwise (Andrew's monotone chain).
std::vector<Eigen::Vector2d> convexHull(std::vector<Eigen::Vector2d> p) {
  std::sort(p.begin(), p.end(), [](const Eigen::Vector2d& a, const Eigen::Vector2d& b) {
    return a.x() < b.x() || (a.x() == b.x() && a.y() < b.y());
  });
  if (p.size() < 3) return p;
  const auto cross = [](const Eigen::Vector2d& o, const Eigen::Vector2d& a,
                        const Eigen::Vector2d& b) {
    return (a.x() - o.x()) * (b.y() - o.y()) - (a.y() - o.y()) * (b.x() - o.x());
  };
  std::vector<Eigen::Vector2d> h(2 * p.size());
  std::size_t k = 0;
  for (std::size_t i = 0; i < p.size(); ++i) {
    while (k >= 2 && cross(h[k - 2], h[k - 1], p[i]) <= 0) --k;
    h[k++] = p[i];
  }
  for (std::size_t i = p.size() - 1, t = k + 1; i > 0; --i) {
    while (k >= t && cross(h[k - 2], h[k - 1], p[i - 1]) <= 0) --k;
    h[k++] = p[i - 1];
  }
  h.resize(k - 1);
  return h;
}

/// Whether q lies in the counter-clockwise convex polygon `hull` or within `margin` of it.
bool withinHull(const std::vector<Eigen::Vector2d>& hull, const Eigen::Vector2d& q, double margin) {
  if (hull.empty()) return false;
  bool inside = hull.size() >= 3;
  double nearest = 1e300;
  for (std::size_t i = 0; i < hull.size(); ++i) {
    const Eigen::Vector2d& a = hull[i];
    const Eigen::Vector2d& b = hull[(i + 1) % hull.size()];
    const Eigen::Vector2d ab = b - a, aq = q - a;
    if (ab.x() * aq.y() - ab.y() * aq.x() < 0.0) inside = false;
    const double t = ab.squaredNorm() > 0.0 ? std::clamp(aq.dot(ab) / ab.squaredNorm(), 0.0, 1.0)
                                            : 0.0;
    nearest = std::min(nearest, (aq - t * ab).norm());
  }
  return inside || nearest <= margin;
}

/// A valid hand-eye solve's residuals into the calibration info, and a warning when its rotation
/// axes spread less than 3x the solver's minimum, naming the pose that would strengthen it.
/// `mover` turns ("the robot's", "the board's"); `pose` is the suggested pose up to its axis.
void recordHandEye(CalibrationStageResult& result, const calib::HandEyeOptions& hand_eye,
                   const char* mover, const char* pose) {
  const calib::HandEyeResult& he = result.hand_eye;
  result.info.residuals["hand_eye_rms_rotation_rad"] = he.rms_rotation_rad;
  result.info.residuals["hand_eye_rms_translation_mm"] = he.rms_translation_mm;
  if (he.axis_spread_rad < 3.0 * hand_eye.min_axis_spread_rad) {
    result.warnings.push_back(std::string("hand-eye: ") + mover + " rotation axes spread only " +
                              fmt(he.axis_spread_rad * kRadToDeg, 1) + " deg; " + pose + " (" +
                              fmt(he.weakest_axis_end.x(), 2) + ", " +
                              fmt(he.weakest_axis_end.y(), 2) + ", " +
                              fmt(he.weakest_axis_end.z(), 2) + ") would strengthen it");
  }
}

}  // namespace

void applyCameraConstraints(const calib::CameraCalibrationOptions& camera,
                            calib::JointRefinementOptions& refinement) {
  if (camera.fixed_camera) {
    refinement.refine_intrinsics = false;
    refinement.refine_distortion = false;
    refinement.prior.reset();
    return;
  }
  refinement.fix_k3 = camera.fix_k3;
  refinement.zero_tangential = refinement.zero_tangential || camera.zero_tangential;
  for (std::size_t i = 0; i < camera.fix_distortion.size(); ++i) {
    refinement.fix_distortion[i] = refinement.fix_distortion[i] || camera.fix_distortion[i];
  }
  if (camera.prior) refinement.prior = *camera.prior;
}

StripeExtractorOptions calibrationStripeOptions() {
  StripeExtractorOptions o;
  o.axis = ScanAxis::kPerColumn;
  o.method = SubpixelMethod::kSteger;
  o.policy = PeakPolicy::kStrongest;
  o.min_peak_intensity = 25;
  return o;
}

CalibrationImages loadCalibrationImages(const calib::CalibrationDataset& dataset,
                                        GrayConversion laser_channel) {
  const std::size_t n = dataset.captures.size();
  CalibrationImages images;
  images.board.resize(n);
  images.laser.resize(n);
  images.laser_clear.resize(n);
  images.single_image.assign(n, false);
  std::vector<char> single(n, 0);
  const auto loadOne = [&](std::size_t i) {
    const calib::Capture& c = dataset.captures[i];
    if (c.singleImage()) {
      // One colour photo: the laser's channel and the other two.
      const std::filesystem::path path = dataset.directory / c.board_image;
      GrayImage r = loadGrayImage(path, GrayConversion::kRed);
      checkSize(r, dataset, c, "board_image");
      GrayImage g = loadGrayImage(path, GrayConversion::kGreen);
      GrayImage b = loadGrayImage(path, GrayConversion::kBlue);
      if (r.pixels == g.pixels && g.pixels == b.pixels) {
        throw InputError((dataset.directory / "captures.csv").string(), c.csv_line, "board_image",
                         "'" + c.board_image.generic_string() +
                             "' has no colour (its channels are equal), but the laser line is to "
                             "be found in it by colour (laser_in_board_image, or laser_image = "
                             "board_image): take colour images, or a laser and a clear image");
      }
      GrayImage* laser = &r;
      GrayImage* other_a = &g;
      GrayImage* other_b = &b;
      if (dataset.laser_colour == calib::LaserColour::kGreen) {
        laser = &g;
        other_a = &r;
      } else if (dataset.laser_colour == calib::LaserColour::kBlue) {
        laser = &b;
        other_b = &r;
      }
      GrayImage low(r.width, r.height), high(r.width, r.height);
      for (std::size_t p = 0; p < low.pixels.size(); ++p) {
        low.pixels[p] = std::min(other_a->pixels[p], other_b->pixels[p]);
        high.pixels[p] = std::max(other_a->pixels[p], other_b->pixels[p]);
      }
      images.board[i] = std::move(low);
      images.laser[i] = std::move(*laser);
      images.laser_clear[i] = std::move(high);
      single[i] = 1;
      return;
    }
    images.board[i] = loadGrayImage(dataset.directory / c.board_image, GrayConversion::kLuma);
    checkSize(images.board[i], dataset, c, "board_image");
    if (c.laser_image.empty()) return;
    images.laser[i] = loadGrayImage(dataset.directory / c.laser_image, laser_channel);
    checkSize(images.laser[i], dataset, c, "laser_image");
    // The clear twin in the laser's channel, so that the difference compares like with like.
    images.laser_clear[i] = laser_channel == GrayConversion::kLuma
                                ? images.board[i]
                                : loadGrayImage(dataset.directory / c.board_image, laser_channel);
  };
  // Errors are kept per image and the first in captures.csv order is thrown: the same input
  // always gives the same message.
  std::vector<std::exception_ptr> errors(n);
  tbb::parallel_for(std::size_t{0}, n, [&](std::size_t i) {
    try {
      loadOne(i);
    } catch (...) {
      errors[i] = std::current_exception();
    }
  });
  for (const std::exception_ptr& e : errors) {
    if (e) std::rethrow_exception(e);
  }
  for (std::size_t i = 0; i < n; ++i) images.single_image[i] = single[i] != 0;
  return images;
}

CalibrationStageResult runCalibrationStage(const calib::CalibrationDataset& dataset,
                                           const CalibrationImages& images,
                                           const CalibrationStageOptions& options,
                                           const StageProgress& progress) {
  CalibrationStageResult result;
  result.model.has_laser_plane = false;  // set when the stage succeeds
  result.model.has_hand_eye = false;
  const int n = static_cast<int>(dataset.captures.size());
  auto report = [&](const std::string& step, int done, int total) {
    if (progress) progress(step, done, total);
  };

  // 1. Camera: detect the board in every clear image, then Zhang's method.
  std::vector<calib::BoardDetection> detections(n);
  std::atomic<int> detected{0};
  std::mutex progress_mutex;
  report("detecting the board", 0, n);
  tbb::parallel_for(0, n, [&](int i) {
    detections[i] =
        calib::detectBoard(images.board[i].view(), dataset.board, options.camera.detection);
    const int done = ++detected;
    std::lock_guard<std::mutex> lock(progress_mutex);
    report("detecting the board", done, n);
  });
  std::vector<calib::ViewFeatures> features;
  std::vector<calib::SkippedView> not_found;
  for (int i = 0; i < n; ++i) {
    const calib::Capture& c = dataset.captures[i];
    if (!detections[i].found) {
      not_found.push_back({c.view, detections[i].reason, detections[i].problem});
      result.warnings.push_back("view " + std::to_string(c.view) + " (" + c.board_image.string() +
                                "): board " + detections[i].reason);
      continue;
    }
    // Eye-to-hand: the inverted pose (T_end_base) makes the consistency rule's board pose
    // T_end_base X T_cam_board the board in the flange, constant within a mounting, as it is.
    std::optional<Eigen::Isometry3d> pose = c.T_base_end;
    if (pose && dataset.mount == calib::Mount::kEyeToHand) pose = pose->inverse();
    features.push_back(
        {c.view, c.target, pose, detections[i].features_px, detections[i].ambiguous_180,
         detections[i].ambiguous_90, detections[i].feature_ids});
  }
  report("calibrating the camera", 0, 1);
  result.camera_status.ran = true;
  result.camera = calib::calibrateCameraFromDetections(features, dataset.board, dataset.image_width,
                                                       dataset.image_height, options.camera);
  result.camera.skipped.insert(result.camera.skipped.begin(), not_found.begin(), not_found.end());
  if (result.camera.too_few_views) {
    // Every view with its reason, named by its board image.
    result.camera.reason = calib::tooFewViewsReason(result.camera, n, [&](int view) {
      for (const calib::Capture& c : dataset.captures) {
        if (c.view == view) return c.board_image.generic_string();
      }
      return std::string();
    });
  }
  if (!result.camera.valid) {
    result.camera_status.reason = result.camera.reason;
    result.hand_eye_status.reason = "needs the camera";
    result.plane_status.reason = "needs the camera";
    return result;
  }
  result.camera_status.ok = true;
  result.model.camera = result.camera.camera;
  result.info.residuals["reprojection_rms_px"] = result.camera.rms_px;
  result.info.sigmas["fx_px"] = result.camera.fx_sigma_px;
  result.info.sigmas["fy_px"] = result.camera.fy_sigma_px;
  result.info.sigmas["cx_px"] = result.camera.cx_sigma_px;
  result.info.sigmas["cy_px"] = result.camera.cy_sigma_px;
  for (int i = 0; i < result.camera.camera.distortionCount(); ++i) {
    const double sd = result.camera.distortion_sigma[static_cast<std::size_t>(i)];
    if (sd > 0.0) result.info.sigmas[calib::kDistortionSigmaNames[i]] = sd;
  }
  if (result.camera.intrinsics_fixed) {
    // Known intrinsics: no sigma of this calibration's own.
    for (const char* key : {"fx_px", "fy_px", "cx_px", "cy_px"}) result.info.sigmas.erase(key);
  }
  report("calibrating the camera", 1, 1);

  std::map<int, int> capture_of_view;  // view id -> index into dataset.captures
  for (int i = 0; i < n; ++i) capture_of_view[dataset.captures[i].view] = i;

  // 2. Hand-eye: calibrated views with robot poses, paired within each placement.
  std::vector<calib::HandEyeView> hand_eye_views;
  std::vector<int> hand_eye_view_index;  // into result.camera.views
  std::map<int, int> posed_per_target;
  for (std::size_t k = 0; k < result.camera.views.size(); ++k) {
    const calib::CalibratedView& v = result.camera.views[k];
    const calib::Capture& c = dataset.captures[capture_of_view.at(v.view)];
    if (!c.T_base_end) continue;
    hand_eye_views.push_back({*c.T_base_end, v.T_cam_target, v.target});
    hand_eye_view_index.push_back(static_cast<int>(k));
    ++posed_per_target[v.target];
  }
  const bool any_pair = std::any_of(posed_per_target.begin(), posed_per_target.end(),
                                    [](const auto& kv) { return kv.second >= 2; });
  const bool fixed = dataset.mount == calib::Mount::kEyeToHand;
  result.model.mount = dataset.mount;
  if (!any_pair) {
    result.hand_eye_status.reason =
        fixed ? "the board on the flange was seen from fewer than two robot poses (eye_to_hand "
                "needs at least 3 robot poses with distinct rotations)"
              : "no target placement was seen from two or more robot poses (the paper's step 2 "
                "needs the target fixed and at least 3 robot poses)";
  } else if (fixed) {
    // Eye-to-hand: T_base_cam and T_end_board (calib/eye_to_hand.hpp).
    report("hand-eye", 0, 1);
    result.hand_eye_status.ran = true;
    std::vector<calib::EyeToHandView> views;
    for (const calib::HandEyeView& hv : hand_eye_views) {
      views.push_back({hv.T_base_end, hv.T_cam_target, hv.target});
    }
    calib::EyeToHandOptions e2h;
    e2h.hand_eye = options.hand_eye;
    result.eye_to_hand = calib::calibrateEyeToHand(views, e2h);
    result.hand_eye = result.eye_to_hand.solve;
    if (result.eye_to_hand.valid) {
      result.hand_eye_status.ok = true;
      result.model.T_base_cam = result.eye_to_hand.T_base_cam;
      result.model.has_hand_eye = true;
      recordHandEye(result, options.hand_eye, "the board's",
                    "a pose turning the board about base-frame axis");
      result.info.residuals["board_on_flange_rms_mm"] = result.eye_to_hand.board_rms_translation_mm;
      // The placement poses of the joint refinement are the board in the flange.
      for (const auto& [target, T] : result.eye_to_hand.T_end_board_by_target) {
        if (posed_per_target[target] >= 2) {
          result.T_base_target_by_placement.emplace_back(target, T);
        }
      }
    } else {
      result.hand_eye_status.reason = result.eye_to_hand.reason;
    }
    report("hand-eye", 1, 1);
  } else {
    report("hand-eye", 0, 1);
    result.hand_eye_status.ran = true;
    result.hand_eye = calib::calibrateHandEye(hand_eye_views, options.hand_eye);
    if (result.hand_eye.valid) {
      result.hand_eye_status.ok = true;
      result.model.T_end_cam = result.hand_eye.T_end_cam;
      result.model.has_hand_eye = true;
      recordHandEye(result, options.hand_eye, "the robot's",
                    "a pose rotating about end-frame axis");
      // Board pose in the base frame per placement, eq. (2), averaged over its views.
      std::map<int, std::vector<Eigen::Isometry3d>> per_target;
      for (const auto& hv : hand_eye_views) {
        per_target[hv.target].push_back(hv.T_base_end * result.hand_eye.T_end_cam *
                                        hv.T_cam_target);
      }
      for (const auto& [target, poses] : per_target) {
        if (posed_per_target[target] >= 2) {
          result.T_base_target_by_placement.emplace_back(target, calib::meanPose(poses));
        }
      }
    } else {
      result.hand_eye_status.reason = result.hand_eye.reason;
    }
    report("hand-eye", 1, 1);
  }

  // 3. Laser plane: stripe of (laser - clear), points on the board plane, TLS fit.
  std::vector<int> laser_views;  // indices into result.camera.views
  for (std::size_t k = 0; k < result.camera.views.size(); ++k) {
    const int i = capture_of_view.at(result.camera.views[k].view);
    if (!dataset.captures[i].laser_image.empty()) laser_views.push_back(static_cast<int>(k));
  }
  if (laser_views.empty()) {
    result.plane_status.reason = "no calibrated view has a laser image";
  } else {
    result.plane_status.ran = true;
    StripeExtractorOptions stripe_options = options.stripe;
    StripeProfile profile;
    GrayImage difference;
    if (options.derive_steger_sigma) {
      // The stripe's width (FWHM, measured on the raw pixels, whatever the smoothing) over every
      // laser view sets Steger's smoothing.
      StripeExtractor probe(dataset.image_width, dataset.image_height, stripe_options);
      std::vector<double> widths;
      for (const int k : laser_views) {
        const int i = capture_of_view.at(result.camera.views[k].view);
        subtractBackground(images.laser[i], images.laser_clear[i], difference);
        probe.extract(difference.view(), profile);
        appendStripeWidths(profile, widths);
      }
      if (!widths.empty()) {
        std::nth_element(widths.begin(),
                         widths.begin() + static_cast<std::ptrdiff_t>(widths.size() / 2),
                         widths.end());
        stripe_options.steger_sigma_px = stegerSigmaForStripeWidth(widths[widths.size() / 2]);
      }
    }
    result.steger_sigma_px = stripe_options.steger_sigma_px;
    StripeExtractor extractor(dataset.image_width, dataset.image_height, stripe_options);
    std::vector<Eigen::Vector2d> pixels;
    const double s = dataset.board.spacing_mm;
    const double margin = options.board_margin_spacings * s;
    const double x_max = (dataset.board.type == calib::BoardType::kAsymmetricCircles
                              ? 2 * (dataset.board.cols - 1) + 1
                              : dataset.board.cols - 1) *
                             s +
                         margin;
    const double y_max = (dataset.board.rows - 1) * s + margin;
    std::vector<Eigen::Vector3d> board_normals;  // one per entry of result.laser_views
    const std::vector<Eigen::Vector3d> layout = calib::boardPointsTargetMm(dataset.board);
    int done = 0;
    for (const int k : laser_views) {
      report("laser stripes", done++, static_cast<int>(laser_views.size()));
      const calib::CalibratedView& v = result.camera.views[k];
      const int i = capture_of_view.at(v.view);
      subtractBackground(images.laser[i], images.laser_clear[i], difference);
      if (i < static_cast<int>(images.single_image.size()) && images.single_image[i]) {
        // One colour photo: only the board's outline in the image (the grid and its margin).
        const Eigen::Vector3d outline_target[4] = {
            {-margin, -margin, 0.0}, {x_max, -margin, 0.0}, {x_max, y_max, 0.0},
            {-margin, y_max, 0.0}};
        std::vector<Eigen::Vector2d> outline_px;
        for (const Eigen::Vector3d& p : outline_target) {
          if (const auto uv = calib::project(result.camera.camera, v.T_cam_target * p)) {
            outline_px.push_back(*uv);
          }
        }
        maskOutsideConvexPolygon(difference, outline_px);
      }
      extractor.extract(difference.view(), profile);
      filterProfile(profile, options.stripe_filter);
      pixels.clear();
      for (int line = 0; line < profile.line_count; ++line) {
        const int slot = profile.index(line);
        if (profile.valid(slot)) pixels.push_back(profile.pixel(slot));
      }
      LaserViewReport lv;
      lv.view = v.view;
      lv.stripe_points = static_cast<int>(pixels.size());
      const calib::BoardPlanePoints on_plane =
          calib::pointsOnBoardPlane(result.camera.camera, v.T_cam_target, pixels);
      const Eigen::Isometry3d T_target_cam = v.T_cam_target.inverse();
      // A partial view (ChArUco): only the part of the board it saw, the convex hull of its
      // identified corners widened by the margin.
      std::vector<Eigen::Vector2d> seen_hull;
      if (!v.feature_ids.empty()) {
        std::vector<Eigen::Vector2d> seen;
        for (const int id : v.feature_ids) seen.push_back(layout[static_cast<std::size_t>(id)].head<2>());
        seen_hull = convexHull(std::move(seen));
      }
      const int normal_index = static_cast<int>(board_normals.size());
      std::vector<Eigen::Vector2d>& used_pixels = result.plane_point_pixels.emplace_back();
      for (std::size_t q = 0; q < on_plane.points_cam_mm.size(); ++q) {
        const Eigen::Vector3d& p_cam = on_plane.points_cam_mm[q];
        const Eigen::Vector3d p_target = T_target_cam * p_cam;
        if (p_target.x() < -margin || p_target.x() > x_max || p_target.y() < -margin ||
            p_target.y() > y_max) {
          continue;
        }
        if (!v.feature_ids.empty() && !withinHull(seen_hull, p_target.head<2>(), margin)) continue;
        result.plane_points_cam_mm.push_back(p_cam);
        result.plane_point_views.push_back(normal_index);
        used_pixels.push_back(pixels[on_plane.source_index[q]]);
        ++lv.on_board;
      }
      if (lv.on_board == 0) {
        lv.skipped =
            lv.stripe_points == 0 ? "no laser stripe found" : "the stripe misses the board";
        result.warnings.push_back("view " + std::to_string(v.view) + " (" +
                                  dataset.captures[i].laser_image.string() + "): " + lv.skipped);
      }
      board_normals.push_back(v.T_cam_target.linear().col(2));
      result.laser_views.push_back(lv);
    }
    report("laser stripes", done, static_cast<int>(laser_views.size()));
    std::string reason;
    result.plane = calib::fitLaserPlane(result.plane_points_cam_mm, result.plane_point_views,
                                        board_normals, options.plane, &reason);
    if (!result.plane) {
      result.plane_status.reason = reason;
    } else {
      result.plane_status.ok = true;
      result.model.laser_plane = result.plane->plane;
      result.model.has_laser_plane = true;
      result.info.residuals["plane_rms_mm"] = result.plane->rms_mm;
      result.info.sigmas["plane_normal_rad"] = result.plane->normal_sigma_rad;
      result.info.sigmas["plane_distance_mm"] = result.plane->distance_sigma_mm;
      // Per-view statistics and depth coverage.
      std::vector<double> sum_sq(board_normals.size(), 0.0);
      std::vector<int> count(board_normals.size(), 0), inliers(board_normals.size(), 0);
      double z_min = 1e300, z_max = -1e300;
      for (std::size_t p = 0; p < result.plane_points_cam_mm.size(); ++p) {
        const int vi = result.plane_point_views[p];
        const double r =
            calib::signedDistanceMm(result.plane->plane, result.plane_points_cam_mm[p]);
        sum_sq[vi] += r * r;
        ++count[vi];
        if (result.plane->inlier_mask[p]) {
          ++inliers[vi];
          z_min = std::min(z_min, result.plane_points_cam_mm[p].z());
          z_max = std::max(z_max, result.plane_points_cam_mm[p].z());
        }
      }
      for (std::size_t vi = 0; vi < board_normals.size(); ++vi) {
        LaserViewReport& lv = result.laser_views[vi];
        lv.inliers = inliers[vi];
        lv.rms_mm = count[vi] ? std::sqrt(sum_sq[vi] / count[vi]) : 0.0;
      }
      result.info.residuals["plane_depth_span_mm"] = z_max - z_min;
      if (z_max - z_min < 20.0) {
        result.warnings.push_back("laser plane: the stripe points span only " +
                                  fmt(z_max - z_min, 1) +
                                  " mm in depth; views nearer or farther from the board would "
                                  "constrain the plane's tilt better");
      }
    }
  }
  result.closed_form = result.model;

  // 4. Joint refinement of everything (beyond the paper), from the closed-form start.
  if (options.joint_refinement && result.complete()) {
    report("joint refinement", 0, 1);
    calib::JointRefinementInput in;
    in.initial = result.model;
    in.board_points_target_mm = calib::boardPointsTargetMm(dataset.board);
    in.T_base_target = result.T_base_target_by_placement;
    // Only the plane fit's RANSAC inliers take part (outliers are reflections or stray pixels).
    std::vector<std::vector<Eigen::Vector2d>> inlier_pixels(result.plane_point_pixels.size());
    std::vector<std::size_t> next(result.plane_point_pixels.size(), 0);
    const std::size_t stride =
        static_cast<std::size_t>(std::max(1, options.refinement_stripe_stride));
    for (std::size_t p = 0; p < result.plane_points_cam_mm.size(); ++p) {
      const int vi = result.plane_point_views[p];
      const std::size_t q = next[vi]++;
      const Eigen::Vector2d& uv = result.plane_point_pixels[vi][q];
      if (result.plane->inlier_mask[p] && q % stride == 0) inlier_pixels[vi].push_back(uv);
    }
    std::map<int, int> laser_entry;  // view id -> index into laser_views
    for (std::size_t k = 0; k < result.plane_point_pixels.size(); ++k) {
      laser_entry[result.laser_views[k].view] = static_cast<int>(k);
    }
    for (const calib::CalibratedView& v : result.camera.views) {
      const calib::Capture& c = dataset.captures[capture_of_view.at(v.view)];
      calib::JointView jv;
      jv.view = v.view;
      jv.target = v.target;
      jv.T_base_end = c.T_base_end;
      jv.features_px = v.features_px;
      jv.feature_ids = v.feature_ids;
      jv.T_cam_target = v.T_cam_target;
      if (const auto it = laser_entry.find(v.view); it != laser_entry.end()) {
        jv.stripe_px = inlier_pixels[it->second];
      }
      in.views.push_back(std::move(jv));
    }
    calib::JointRefinementOptions refinement = options.refinement;
    applyCameraConstraints(options.camera, refinement);
    result.refined = calib::refineJointly(in, refinement);
    const calib::JointRefinementResult& jr = *result.refined;
    if (jr.converged) {
      result.model = jr.model;
      result.info.residuals["refined_reprojection_rms_px"] = jr.feature_rms_px;
      result.info.residuals["refined_plane_rms_mm"] = jr.stripe_rms_mm;
      if (jr.has_covariance) {
        const calib::JointSigmas& sg = jr.sigmas;
        result.info.sigmas["fx_px"] = sg.fx_px;
        result.info.sigmas["fy_px"] = sg.fy_px;
        result.info.sigmas["cx_px"] = sg.cx_px;
        result.info.sigmas["cy_px"] = sg.cy_px;
        for (int i = 0; i < jr.model.camera.distortionCount(); ++i) {
          const double sd = sg.distortion[static_cast<std::size_t>(i)];
          if (sd > 0.0) {
            result.info.sigmas[calib::kDistortionSigmaNames[i]] = sd;
          } else {
            result.info.sigmas.erase(calib::kDistortionSigmaNames[i]);
          }
        }
        if (result.camera.intrinsics_fixed) {
          for (const char* key : {"fx_px", "fy_px", "cx_px", "cy_px"}) {
            result.info.sigmas.erase(key);
          }
        }
        result.info.sigmas["plane_normal_rad"] = sg.plane_normal_rad;
        result.info.sigmas["plane_distance_mm"] = sg.plane_distance_mm;
        const char* axes[3] = {"x", "y", "z"};
        // Eye-to-hand: the sigmas of T_base_cam, and the point in the base frame.
        const std::string he = fixed ? "T_base_cam_" : "T_end_cam_";
        const std::string point = fixed ? "point_base_" : "point_end_";
        for (int a = 0; a < 3; ++a) {
          result.info.sigmas[he + "r" + axes[a] + "_rad"] = sg.T_end_cam_rotation_rad[a];
          result.info.sigmas[he + "t" + axes[a] + "_mm"] = sg.T_end_cam_translation_mm[a];
          result.info.sigmas[point + axes[a] + "_mm"] = sg.point_end_mm[a];
        }
      } else {
        result.warnings.push_back("joint refinement: no covariance: " + jr.reason);
      }
    } else {
      result.warnings.push_back("joint refinement did not converge (" + jr.reason +
                                "); the closed-form result is kept");
    }
    report("joint refinement", 1, 1);
  }

  // Laser views that could not take part: listed after the used ones.
  for (int i = 0; i < n; ++i) {
    const calib::Capture& c = dataset.captures[i];
    if (!c.laser_image.empty() && !detections[i].found) {
      result.laser_views.push_back(
          {c.view, 0, 0, 0, 0.0, "the board was not found in its clear image"});
    }
  }
  return result;
}

}  // namespace lscan::pipeline
