// `lscan calibrate DATASET --out calib.yaml`: the paper's simultaneous calibration (camera, laser
// plane, hand-eye) from one calibration dataset, via pipeline::runCalibrationStage.
#include <CLI/CLI.hpp>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <ctime>
#include <filesystem>
#include <iostream>
#include <sstream>

#include "apps/calibration_report.hpp"
#include "apps/cli_common.hpp"
#include "calib/calibration_dataset.hpp"
#include "calib/camera_file_io.hpp"
#include "calib/input_error.hpp"
#include "calib/pose.hpp"
#include "calib/pose_set_check.hpp"
#include "calib/sensor_model_io.hpp"
#include "lscan/version.hpp"
#include "pipeline/calibration_stage.hpp"

namespace lscan::apps {
namespace {

struct CalibrateOptions {
  std::string dataset;
  std::string out;
  std::string report;
  bool json = false;
  bool quiet = false;
  std::string hand_eye_method = "tsai";
  std::string camera;        ///< --camera FILE: known intrinsics, fixed
  std::string camera_prior;  ///< --camera-prior FILE: known intrinsics as a prior
  std::string fix;           ///< --fix LIST: distortion terms held fixed
  CLI::Option* fix_option = nullptr;
  std::string robot_sigma;   ///< --robot-sigma MM,DEG: the robot's accuracy, imposed
};

/// --robot-sigma MM,DEG: the robot's pose accuracy per axis, imposed on the joint refinement
/// instead of estimated from the data; 0,0 takes the robot poses as exact.
void applyRobotSigma(const std::string& text, calib::JointRefinementOptions& refinement) {
  const std::size_t comma = text.find(',');
  double values[2] = {0, 0};
  bool ok = comma != std::string::npos && text.find(',', comma + 1) == std::string::npos;
  for (int i = 0; ok && i < 2; ++i) {
    const std::string part = i == 0 ? text.substr(0, comma) : text.substr(comma + 1);
    char* end = nullptr;
    values[i] = std::strtod(part.c_str(), &end);
    ok = !part.empty() && end == part.c_str() + part.size() && std::isfinite(values[i]) &&
         values[i] >= 0;
  }
  if (!ok) {
    throw CLI::ValidationError("--robot-sigma", "'" + text +
                                                    "': expected MM,DEG, two numbers >= 0 (e.g. "
                                                    "0.05,0.005)");
  }
  if ((values[0] > 0) != (values[1] > 0)) {
    throw CLI::ValidationError("--robot-sigma",
                               "both zero (exact poses) or both positive: '" + text + "'");
  }
  refinement.estimate_robot_sigma = false;
  refinement.robot_translation_sigma_mm = values[0];
  refinement.robot_rotation_sigma_rad = degToRad(values[1]);
}

/// --fix LIST: comma-separated k1..k6, p1,p2 (together) or `none`. Replaces the default (k3).
void applyFixList(const std::string& list, calib::CameraCalibrationOptions& camera) {
  static constexpr const char* kNames[8] = {"k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"};
  camera.fix_k3 = false;
  camera.fix_distortion.fill(false);
  std::size_t start = 0;
  bool none = false;
  int terms = 0;
  while (start <= list.size()) {
    const std::size_t end = std::min(list.find(',', start), list.size());
    const std::string name = list.substr(start, end - start);
    start = end + 1;
    if (name == "none") {
      none = true;
      continue;
    }
    bool known = false;
    for (int i = 0; i < 8; ++i) {
      if (name == kNames[i]) {
        camera.fix_distortion[static_cast<std::size_t>(i)] = true;
        known = true;
        ++terms;
      }
    }
    if (!known) {
      throw CLI::ValidationError("--fix", "unknown term '" + name +
                                              "' (allowed: k1, k2, k3, k4, k5, k6, p1, p2, none)");
    }
    if (end == list.size()) break;
  }
  if (none && terms > 0) throw CLI::ValidationError("--fix", "'none' cannot be combined with terms");
  if (camera.fix_distortion[2] != camera.fix_distortion[3]) {
    throw CLI::ValidationError(
        "--fix", "p1 and p2 are fixed together (OpenCV's CALIB_FIX_TANGENT_DIST): give both");
  }
}

std::string utcNow() {
  const std::time_t t = std::time(nullptr);
  std::tm tm{};
  gmtime_r(&t, &tm);
  char buf[32];
  std::strftime(buf, sizeof buf, "%Y-%m-%dT%H:%M:%SZ", &tm);
  return buf;
}

calib::HandEyeMethod methodOrThrow(const std::string& name) {
  if (name == "tsai") return calib::HandEyeMethod::kTsaiLenz;
  if (name == "opencv-tsai") return calib::HandEyeMethod::kOpenCvTsai;
  if (name == "opencv-park") return calib::HandEyeMethod::kOpenCvPark;
  if (name == "opencv-horaud") return calib::HandEyeMethod::kOpenCvHoraud;
  if (name == "opencv-andreff") return calib::HandEyeMethod::kOpenCvAndreff;
  if (name == "opencv-daniilidis") return calib::HandEyeMethod::kOpenCvDaniilidis;
  throw CLI::ValidationError("--hand-eye-method", "unknown method '" + name + "'");
}

std::string statusText(const pipeline::StageStatus& s) {
  if (s.ok) return "ok";
  return (s.ran ? "failed: " : "not run: ") + s.reason;
}

std::string vec3(const Eigen::Vector3d& v, int precision) {
  return "(" + formatFixed(v.x(), precision) + ", " + formatFixed(v.y(), precision) + ", " +
         formatFixed(v.z(), precision) + ")";
}

std::string finiteOr(double v, int precision, const std::string& otherwise) {
  return std::isfinite(v) ? formatFixed(v, precision) : otherwise;
}

void printPoseCheck(const calib::PoseSetCheck& c, const std::vector<int>& view_ids) {
  const calib::HandEyeConditioning& h = c.conditioning;
  std::cout << "pose-set check: " << c.posed_views << " posed views, " << c.pairs.size()
            << " pairs (" << h.pairs_used << " used)";
  if (!c.pairs.empty()) {
    std::cout << ", pair rotation " << formatFixed(radToDeg(c.min_rotation_rad), 1) << " .. "
              << formatFixed(radToDeg(c.max_rotation_rad), 1) << " deg (median "
              << formatFixed(radToDeg(c.median_rotation_rad), 1) << ")";
  }
  std::cout << "\n";
  if (h.pairs_used > 0) {
    std::cout << "  axis spread " << formatFixed(radToDeg(h.axis_spread_rad), 1)
              << " deg, information condition " << finiteOr(h.information_condition, 2, "infinite")
              << " (lambda " << vec3(h.information_eigenvalues, 4) << "), Tsai rotation system "
              << finiteOr(h.tsai_rotation_condition, 2, "infinite") << "\n";
  }
  if (c.depth_points > 0) {
    std::cout << "  stripe depth " << formatFixed(c.depth_min_mm, 1) << " .. "
              << formatFixed(c.depth_max_mm, 1) << " mm (span " << formatFixed(c.depth_span_mm, 1)
              << " mm)\n";
  }
  for (const auto& w : c.warnings) std::cout << "  warning: " << w << "\n";
  if (c.suggestion) {
    const calib::SuggestedPose& s = *c.suggestion;
    std::cout << "  suggested extra pose (x y z mm, rx ry rz rad): "
              << vec3(s.T_base_end.translation(), 2) << ", "
              << vec3(rotationVector(s.T_base_end.linear()), 5) << "\n"
              << "    = view " << view_ids[s.reference_view] << "'s flange rotated "
              << formatFixed(radToDeg(s.rotation_rad), 1) << " deg about end axis "
              << vec3(s.rotation_axis_end, 3) << " through the board centre; information "
              << "condition -> " << finiteOr(s.after.information_condition, 2, "infinite") << "\n";
  }
}

void printText(const pipeline::CalibrationStageResult& r, const calib::CalibrationDataset& d,
               double seconds) {
  const auto& cam = r.closed_form.camera;
  std::cout << "closed form (the paper's sequence)\n";
  std::cout << "camera:    " << statusText(r.camera_status) << "\n";
  if (r.camera_status.ok) {
    std::cout << "  views used " << r.camera.views.size() << " of " << d.captures.size()
              << ", reprojection RMS " << formatFixed(r.camera.rms_px, 3) << " px"
              << (r.camera.intrinsics_fixed ? " (known intrinsics, held fixed)" : "") << "\n"
              << "  fx " << formatFixed(cam.fx, 2) << " +- " << formatFixed(r.camera.fx_sigma_px, 2)
              << "  fy " << formatFixed(cam.fy, 2) << " +- " << formatFixed(r.camera.fy_sigma_px, 2)
              << "  cx " << formatFixed(cam.cx, 2) << " +- " << formatFixed(r.camera.cx_sigma_px, 2)
              << "  cy " << formatFixed(cam.cy, 2) << " +- " << formatFixed(r.camera.cy_sigma_px, 2)
              << " px\n  distortion";
    for (int i = 0; i < cam.distortionCount(); ++i)
      std::cout << " " << formatFixed(cam.distortion[i], 5);
    std::cout << "\n";
    for (const auto& s : r.camera.skipped) {
      std::cout << "  skipped view " << s.view << ": " << s.reason << "\n";
    }
    // Views whose board numbering the consistency rule turned (docs/conventions.md).
    std::string turned;
    for (const auto& v : r.camera.views) {
      if (v.quarter_turns == 0) continue;
      turned += (turned.empty() ? "" : ", ") + std::to_string(v.view) + " (" +
                std::to_string(90 * v.quarter_turns) + " deg)";
    }
    if (!turned.empty()) {
      std::cout << "  renumbered (the board's numbering turned to agree within its placement): "
                   "view "
                << turned << "\n";
    }
  }
  std::cout << "laser plane: " << statusText(r.plane_status) << "\n";
  if (r.plane) {
    const auto& p = r.plane->plane;
    std::cout << "  n = (" << formatFixed(p.normal_cam.x(), 6) << ", "
              << formatFixed(p.normal_cam.y(), 6) << ", " << formatFixed(p.normal_cam.z(), 6)
              << "), d = " << formatFixed(p.distance_mm, 3) << " mm"
              << "  (1 sigma: " << formatFixed(radToDeg(r.plane->normal_sigma_rad), 4) << " deg, "
              << formatFixed(r.plane->distance_sigma_mm, 4) << " mm)\n";
    if (const auto paper = calib::paperFormFromPlane(p)) {
      std::cout << "  paper form: z = " << formatFixed(paper->l1, 4) << " x + "
                << formatFixed(paper->l2, 4) << " y + " << formatFixed(paper->l3_mm, 3) << "\n";
    }
    std::cout << "  points " << r.plane->inliers << " inliers of " << r.plane_points_cam_mm.size()
              << ", RMS " << formatFixed(r.plane->rms_mm, 4) << " mm\n";
  }
  for (const auto& lv : r.laser_views) {
    std::cout << "  view " << lv.view << ": " << lv.stripe_points << " stripe points, "
              << lv.on_board << " on the board, RMS " << formatFixed(lv.rms_mm, 4) << " mm"
              << (lv.skipped.empty() ? "" : " (" + lv.skipped + ")") << "\n";
  }
  std::cout << "hand-eye:  " << statusText(r.hand_eye_status) << "\n";
  const bool fixed = r.closed_form.mount == calib::Mount::kEyeToHand;
  const char* he_name = fixed ? "T_base_cam" : "T_end_cam";
  if (r.hand_eye_status.ok && fixed) {
    const Eigen::Vector3d t = r.closed_form.T_base_cam.translation();
    const Eigen::Vector3d w = rotationVector(r.closed_form.T_base_cam.linear());
    const Eigen::Vector3d tb = r.eye_to_hand.T_end_board.translation();
    std::cout << "  mount eye_to_hand (camera fixed, board on the flange)\n"
              << "  T_base_cam t = " << vec3(t, 3) << " mm, rotvec " << vec3(w, 5) << " rad\n"
              << "  T_end_board t = " << vec3(tb, 3) << " mm, rotvec "
              << vec3(rotationVector(r.eye_to_hand.T_end_board.linear()), 5) << " rad\n"
              << "  pairs " << r.hand_eye.pairs_used.size() << ", residual RMS "
              << formatFixed(radToDeg(r.hand_eye.rms_rotation_rad), 4) << " deg / "
              << formatFixed(r.hand_eye.rms_translation_mm, 3) << " mm, board-in-flange spread "
              << formatFixed(r.eye_to_hand.board_rms_translation_mm, 3) << " mm RMS, axis spread "
              << formatFixed(radToDeg(r.hand_eye.axis_spread_rad), 1) << " deg\n";
  } else if (r.hand_eye_status.ok) {
    const Eigen::Vector3d t = r.closed_form.T_end_cam.translation();
    const Eigen::Vector3d w = rotationVector(r.closed_form.T_end_cam.linear());
    std::cout << "  T_end_cam t = (" << formatFixed(t.x(), 3) << ", " << formatFixed(t.y(), 3)
              << ", " << formatFixed(t.z(), 3) << ") mm, rotvec (" << formatFixed(w.x(), 5) << ", "
              << formatFixed(w.y(), 5) << ", " << formatFixed(w.z(), 5) << ") rad\n"
              << "  pairs " << r.hand_eye.pairs_used.size() << ", residual RMS "
              << formatFixed(radToDeg(r.hand_eye.rms_rotation_rad), 4) << " deg / "
              << formatFixed(r.hand_eye.rms_translation_mm, 3) << " mm, axis spread "
              << formatFixed(radToDeg(r.hand_eye.axis_spread_rad), 1) << " deg\n";
  }
  if (r.refined) {
    const calib::JointRefinementResult& j = *r.refined;
    std::cout << "joint refinement: " << (j.converged ? "ok" : "failed: " + j.reason) << "\n";
    if (j.converged) {
      const auto& c0 = r.closed_form.camera;
      const auto& c1 = j.model.camera;
      const Eigen::Isometry3d& X0 = fixed ? r.closed_form.T_base_cam : r.closed_form.T_end_cam;
      const Eigen::Isometry3d& X1 = fixed ? j.model.T_base_cam : j.model.T_end_cam;
      const Eigen::Vector3d t0 = X0.translation();
      const Eigen::Vector3d t1 = X1.translation();
      const calib::JointSigmas& sg = j.sigmas;
      std::cout << "  " << j.iterations << " iterations, " << j.residual_count << " residuals; "
                << "reprojection RMS " << formatFixed(j.feature_rms_px, 3)
                << " px, stripe-to-plane RMS " << formatFixed(j.stripe_rms_mm, 4) << " mm\n"
                << "  robot pose accuracy " << formatFixed(j.robot_translation_sigma_mm, 4)
                << " mm / " << formatFixed(radToDeg(j.robot_rotation_sigma_rad), 5) << " deg per axis ("
                << (j.robot_translation_estimated
                        ? "estimated, redundancy " +
                              formatFixed(j.robot_translation_redundancy +
                                              j.robot_rotation_redundancy,
                                          1)
                    : j.robot_translation_sigma_mm <= 0 ? std::string("poses taken as exact")
                    : j.robot_translation_redundancy + j.robot_rotation_redundancy > 0
                        ? "starting value kept: redundancy " +
                              formatFixed(j.robot_translation_redundancy +
                                              j.robot_rotation_redundancy,
                                          1) +
                              " too low to estimate it"
                        : std::string("as given"))
                << ")\n"
                << "                 closed form -> refined (1 sigma)\n"
                << "  fx [px]      " << formatFixed(c0.fx, 2) << " -> " << formatFixed(c1.fx, 2)
                << " (" << formatFixed(sg.fx_px, 2) << ")\n"
                << "  fy [px]      " << formatFixed(c0.fy, 2) << " -> " << formatFixed(c1.fy, 2)
                << " (" << formatFixed(sg.fy_px, 2) << ")\n"
                << "  cx [px]      " << formatFixed(c0.cx, 2) << " -> " << formatFixed(c1.cx, 2)
                << " (" << formatFixed(sg.cx_px, 2) << ")\n"
                << "  cy [px]      " << formatFixed(c0.cy, 2) << " -> " << formatFixed(c1.cy, 2)
                << " (" << formatFixed(sg.cy_px, 2) << ")\n"
                << "  plane d [mm] " << formatFixed(r.closed_form.laser_plane.distance_mm, 4)
                << " -> " << formatFixed(j.model.laser_plane.distance_mm, 4) << " ("
                << formatFixed(sg.plane_distance_mm, 4) << "), normal moved "
                << formatFixed(radToDeg(calib::angleBetweenRad(r.closed_form.laser_plane,
                                                               j.model.laser_plane)),
                               4)
                << " deg (" << formatFixed(radToDeg(sg.plane_normal_rad), 4) << ")\n";
      const char* axes = "xyz";
      for (int a = 0; a < 3; ++a) {
        std::cout << "  " << he_name << " t" << axes[a] << " [mm] " << formatFixed(t0[a], 3)
                  << " -> "
                  << formatFixed(t1[a], 3) << " (" << formatFixed(sg.T_end_cam_translation_mm[a], 3)
                  << ")\n";
      }
      std::cout << "  " << he_name << " rotation moved "
                << formatFixed(radToDeg(poseDifference(X0, X1).rotation_rad), 4)
                << " deg (1 sigma " << formatFixed(radToDeg(sg.T_end_cam_rotation_rad.x()), 4)
                << ", " << formatFixed(radToDeg(sg.T_end_cam_rotation_rad.y()), 4) << ", "
                << formatFixed(radToDeg(sg.T_end_cam_rotation_rad.z()), 4) << " deg)\n"
                << "  predicted 1 sigma of a point at the working distance ("
                << (fixed ? "base" : "end") << " frame): "
                << formatFixed(sg.point_end_mm.x(), 3) << ", "
                << formatFixed(sg.point_end_mm.y(), 3) << ", "
                << formatFixed(sg.point_end_mm.z(), 3) << " mm\n";
    }
  }
  for (const auto& w : r.warnings) std::cout << "warning: " << w << "\n";
  std::cout << "time: " << formatFixed(seconds, 3) << " s\n";
}

std::string jsonNumber(double v) {
  if (!std::isfinite(v)) return "null";
  std::ostringstream o;
  o.precision(12);
  o << v;
  return o.str();
}

std::string jsonVec3(const Eigen::Vector3d& v) {
  return "[" + jsonNumber(v.x()) + ", " + jsonNumber(v.y()) + ", " + jsonNumber(v.z()) + "]";
}

std::string poseCheckJson(const calib::PoseSetCheck& c, const std::vector<int>& view_ids) {
  const calib::HandEyeConditioning& h = c.conditioning;
  std::ostringstream j;
  j << "{\"posed_views\": " << c.posed_views << ", \"placements\": " << c.placements
    << ", \"pairs\": " << c.pairs.size() << ", \"pairs_used\": " << h.pairs_used
    << ", \"min_rotation_rad\": " << jsonNumber(c.min_rotation_rad)
    << ", \"median_rotation_rad\": " << jsonNumber(c.median_rotation_rad)
    << ", \"max_rotation_rad\": " << jsonNumber(c.max_rotation_rad)
    << ", \"axis_spread_rad\": " << jsonNumber(h.axis_spread_rad)
    << ", \"information_eigenvalues\": " << jsonVec3(h.information_eigenvalues)
    << ", \"information_condition\": " << jsonNumber(h.information_condition)
    << ", \"tsai_rotation_condition\": " << jsonNumber(h.tsai_rotation_condition)
    << ", \"weakest_direction_end\": " << jsonVec3(h.weakest_direction_end)
    << ", \"least_excited_axis_end\": " << jsonVec3(h.least_excited_axis_end)
    << ", \"depth_points\": " << c.depth_points
    << ", \"depth_min_mm\": " << jsonNumber(c.depth_min_mm)
    << ", \"depth_max_mm\": " << jsonNumber(c.depth_max_mm)
    << ", \"depth_span_mm\": " << jsonNumber(c.depth_span_mm)
    << ", \"hand_eye_weak\": " << (c.hand_eye_weak ? "true" : "false")
    << ", \"depth_weak\": " << (c.depth_weak ? "true" : "false") << ", \"warnings\": [";
  for (std::size_t i = 0; i < c.warnings.size(); ++i) {
    j << (i ? ", " : "") << "\"" << jsonEscape(c.warnings[i]) << "\"";
  }
  j << "], \"suggestion\": ";
  if (!c.suggestion) {
    j << "null";
  } else {
    const calib::SuggestedPose& s = *c.suggestion;
    j << "{\"reference_view\": " << view_ids[s.reference_view]
      << ", \"t_mm\": " << jsonVec3(s.T_base_end.translation())
      << ", \"rotvec_rad\": " << jsonVec3(rotationVector(s.T_base_end.linear()))
      << ", \"rotation_axis_end\": " << jsonVec3(s.rotation_axis_end)
      << ", \"rotation_rad\": " << jsonNumber(s.rotation_rad)
      << ", \"view_tilt_rad\": " << jsonNumber(s.view_tilt_rad)
      << ", \"information_condition_after\": " << jsonNumber(s.after.information_condition)
      << ", \"information_eigenvalues_after\": " << jsonVec3(s.after.information_eigenvalues)
      << "}";
  }
  j << "}";
  return j.str();
}

void printJson(const pipeline::CalibrationStageResult& r, double seconds, const std::string& out,
               const calib::PoseSetCheck& pose_check, const std::vector<int>& pose_view_ids,
               const std::string& report) {
  std::ostringstream j;
  j.precision(12);
  const auto& cam = r.closed_form.camera;
  auto status = [](const pipeline::StageStatus& s) {
    return std::string("{\"ran\": ") + (s.ran ? "true" : "false") +
           ", \"ok\": " + (s.ok ? "true" : "false") + ", \"reason\": \"" + jsonEscape(s.reason) +
           "\"}";
  };
  j << "{\"output\": \"" << jsonEscape(out) << "\", \"seconds\": " << seconds;
  j << ", \"camera\": {\"status\": " << status(r.camera_status);
  if (r.camera_status.ok) {
    j << ", \"fx_px\": " << cam.fx << ", \"fy_px\": " << cam.fy << ", \"cx_px\": " << cam.cx
      << ", \"cy_px\": " << cam.cy << ", \"fx_sigma_px\": " << r.camera.fx_sigma_px
      << ", \"fy_sigma_px\": " << r.camera.fy_sigma_px
      << ", \"cx_sigma_px\": " << r.camera.cx_sigma_px
      << ", \"cy_sigma_px\": " << r.camera.cy_sigma_px << ", \"rms_px\": " << r.camera.rms_px
      << ", \"views_used\": " << r.camera.views.size()
      << ", \"intrinsics_fixed\": " << (r.camera.intrinsics_fixed ? "true" : "false")
      << ", \"skipped\": [";
    for (std::size_t i = 0; i < r.camera.skipped.size(); ++i) {
      j << (i ? ", " : "") << "{\"view\": " << r.camera.skipped[i].view << ", \"problem\": \""
        << calib::viewProblemName(r.camera.skipped[i].problem) << "\", \"reason\": \""
        << jsonEscape(r.camera.skipped[i].reason) << "\"}";
    }
    j << "], \"renumbered\": [";
    bool first = true;
    for (const auto& v : r.camera.views) {
      if (v.quarter_turns == 0) continue;
      j << (first ? "" : ", ") << "{\"view\": " << v.view
        << ", \"turn_deg\": " << 90 * v.quarter_turns << "}";
      first = false;
    }
    j << "], \"distortion\": [";
    for (int i = 0; i < cam.distortionCount(); ++i) j << (i ? ", " : "") << cam.distortion[i];
    j << "]";
  }
  j << "}, \"laser_plane\": {\"status\": " << status(r.plane_status);
  if (r.plane) {
    const auto& p = r.plane->plane;
    j << ", \"normal\": [" << p.normal_cam.x() << ", " << p.normal_cam.y() << ", "
      << p.normal_cam.z() << "], \"distance_mm\": " << p.distance_mm
      << ", \"normal_sigma_rad\": " << r.plane->normal_sigma_rad
      << ", \"distance_sigma_mm\": " << r.plane->distance_sigma_mm
      << ", \"rms_mm\": " << r.plane->rms_mm << ", \"inliers\": " << r.plane->inliers;
  }
  const bool fixed = r.closed_form.mount == calib::Mount::kEyeToHand;
  const char* he_key = fixed ? "T_base_cam" : "T_end_cam";
  j << "}, \"hand_eye\": {\"status\": " << status(r.hand_eye_status)
    << ", \"mount\": \"" << calib::mountName(r.closed_form.mount) << "\"";
  if (r.hand_eye_status.ok && fixed) {
    j << ", \"T_end_board\": [";
    const Eigen::Matrix4d B = r.eye_to_hand.T_end_board.matrix();
    for (int i = 0; i < 16; ++i) j << (i ? ", " : "") << B(i / 4, i % 4);
    j << "], \"board_rms_translation_mm\": " << r.eye_to_hand.board_rms_translation_mm;
  }
  if (r.hand_eye_status.ok) {
    j << ", \"" << he_key << "\": [";
    const Eigen::Matrix4d M =
        fixed ? r.closed_form.T_base_cam.matrix() : r.closed_form.T_end_cam.matrix();
    for (int i = 0; i < 16; ++i) j << (i ? ", " : "") << M(i / 4, i % 4);
    j << "], \"rms_rotation_rad\": " << r.hand_eye.rms_rotation_rad
      << ", \"rms_translation_mm\": " << r.hand_eye.rms_translation_mm
      << ", \"pairs\": " << r.hand_eye.pairs_used.size()
      << ", \"axis_spread_rad\": " << r.hand_eye.axis_spread_rad;
  }
  j << "}, \"joint_refinement\": ";
  if (!r.refined) {
    j << "null";
  } else {
    const calib::JointRefinementResult& jr = *r.refined;
    const calib::JointSigmas& sg = jr.sigmas;
    j << "{\"converged\": " << (jr.converged ? "true" : "false") << ", \"reason\": \""
      << jsonEscape(jr.reason) << "\", \"iterations\": " << jr.iterations
      << ", \"reprojection_rms_px\": " << jr.feature_rms_px
      << ", \"stripe_rms_mm\": " << jr.stripe_rms_mm << ", \"robot_sigma\": {\"translation_mm\": "
      << jr.robot_translation_sigma_mm
      << ", \"rotation_deg\": " << radToDeg(jr.robot_rotation_sigma_rad) << ", \"estimated\": "
      << (jr.robot_translation_estimated ? "true" : "false")
      << ", \"redundancy_translation\": " << jr.robot_translation_redundancy
      << ", \"redundancy_rotation\": " << jr.robot_rotation_redundancy
      << "}, \"sigmas\": {\"fx_px\": " << sg.fx_px
      << ", \"fy_px\": " << sg.fy_px << ", \"cx_px\": " << sg.cx_px << ", \"cy_px\": " << sg.cy_px
      << ", \"plane_normal_rad\": " << sg.plane_normal_rad
      << ", \"plane_distance_mm\": " << sg.plane_distance_mm << ", \"" << he_key
      << "_rotation_rad\": [" << sg.T_end_cam_rotation_rad.x() << ", "
      << sg.T_end_cam_rotation_rad.y() << ", " << sg.T_end_cam_rotation_rad.z() << "], \""
      << he_key << "_translation_mm\": [" << sg.T_end_cam_translation_mm.x() << ", "
      << sg.T_end_cam_translation_mm.y() << ", " << sg.T_end_cam_translation_mm.z() << "], \""
      << (fixed ? "point_base_mm" : "point_end_mm") << "\": [" << sg.point_end_mm.x() << ", "
      << sg.point_end_mm.y() << ", " << sg.point_end_mm.z() << "]}}";
  }
  {
    const auto& m = r.model;
    j << ", \"model\": {\"fx_px\": " << m.camera.fx << ", \"fy_px\": " << m.camera.fy
      << ", \"cx_px\": " << m.camera.cx << ", \"cy_px\": " << m.camera.cy
      << ", \"laser_plane_normal\": [" << m.laser_plane.normal_cam.x() << ", "
      << m.laser_plane.normal_cam.y() << ", " << m.laser_plane.normal_cam.z()
      << "], \"laser_plane_distance_mm\": " << m.laser_plane.distance_mm << ", \"mount\": \""
      << calib::mountName(m.mount) << "\", \"" << he_key << "\": [";
    const Eigen::Matrix4d M = fixed ? m.T_base_cam.matrix() : m.T_end_cam.matrix();
    for (int i = 0; i < 16; ++i) j << (i ? ", " : "") << M(i / 4, i % 4);
    j << "]}";
  }
  // The pose-set check reasons about a sensor on the arm; it does not run for eye_to_hand.
  j << ", \"pose_set_check\": " << (fixed ? "null" : poseCheckJson(pose_check, pose_view_ids));
  j << ", \"report\": " << (report.empty() ? "null" : "\"" + jsonEscape(report) + "\"");
  j << ", \"warnings\": [";
  for (std::size_t i = 0; i < r.warnings.size(); ++i) {
    j << (i ? ", " : "") << "\"" << jsonEscape(r.warnings[i]) << "\"";
  }
  j << "]}";
  std::cout << j.str() << "\n";
}

}  // namespace

void registerCalibrateCommand(CLI::App& app) {
  auto opts = std::make_shared<CalibrateOptions>();
  CLI::App* cmd = app.add_subcommand(
      "calibrate",
      "Calibrate camera, laser plane and hand-eye at once from one calibration dataset "
      "(docs/formats.md), as in the paper's section III: Zhang's method on every clear board "
      "image, the laser plane from the stripes on the board, T_end_cam by Tsai-Lenz. Runs every "
      "stage the data allows and writes the sensor model as OpenCV FileStorage YAML. Then checks "
      "the pose set (rotation diversity and conditioning of the hand-eye problem, depth coverage "
      "of the laser plane) and, when it is weak, suggests an extra robot pose. With --report DIR "
      "also writes DIR/index.html, DIR/report.md and PNG figures comparing the closed-form and "
      "the refined calibration (per-view reprojection RMS, feature residuals, laser-plane "
      "residuals, hand-eye pairs), with 1-sigma of every parameter. Square boards (cols == rows) "
      "are numbered consistently from the robot motion (docs/conventions.md); a view whose "
      "laser_image is its board_image (or laser_in_board_image: true) is one colour photo, the "
      "stripe taken by colour (docs/formats.md). ChArUco boards (board type charuco) count every "
      "view with at least min_corners identified corners, also a board cut by the image edge. "
      "When too few views are usable, every view is "
      "listed with its problem. A dataset with `mount: eye_to_hand` (the camera fixed in the "
      "cell, the board on the flange) gives T_base_cam (and the board in the flange, "
      "T_end_board) by AX = XB on the inverted robot poses and the same joint refinement; it "
      "needs at least 3 distinct robot rotations and poses that fit a fixed camera (those of a "
      "sensor on the arm are refused, with both residuals).\n"
      "Example: lscan calibrate build/demo/calibration --out build/demo/calib.yaml "
      "--report build/demo/calib_report");
  cmd->add_option("dataset", opts->dataset, "calibration dataset directory")->required();
  cmd->add_option("--out,-o", opts->out, "sensor model to write (YAML)")->required();
  cmd->add_option("--report", opts->report,
                  "write a human-readable report folder (index.html, report.md, PNG figures); "
                  "an existing folder of that name is replaced");
  cmd->add_flag("--json", opts->json, "print the summary as one JSON object");
  cmd->add_flag("--quiet,-q", opts->quiet, "no progress output");
  cmd->add_option("--hand-eye-method", opts->hand_eye_method,
                  "tsai (lscan's Tsai-Lenz, default), opencv-tsai, opencv-park, opencv-horaud, "
                  "opencv-andreff, opencv-daniilidis")
      ->capture_default_str();
  CLI::Option* camera_opt = cmd->add_option(
      "--camera", opts->camera,
      "known intrinsics, held fixed: an lscan calib.yaml or an OpenCV FileStorage YAML with "
      "image_width, image_height, camera_matrix and distortion_coefficients (the image size must "
      "be the dataset's). Zhang's method does not run; the board poses, laser plane, hand-eye and "
      "joint refinement use this camera");
  CLI::Option* prior_opt = cmd->add_option(
      "--camera-prior", opts->camera_prior,
      "known intrinsics as a prior: the same file forms as --camera; each parameter with a "
      "1-sigma in the file's `sigmas` map (fx_px, fy_px, cx_px, cy_px, k1, k2, p1, p2, k3, ...) "
      "is pulled toward the file's value with that sigma, the others are estimated freely");
  opts->fix_option = cmd->add_option(
      "--fix", opts->fix,
      "distortion terms held fixed, comma-separated (OpenCV's CALIB_FIX_* set): k1..k6, p1,p2 "
      "(together), or `none`; replaces the default `k3`. Fixed terms stay 0, or at the "
      "--camera-prior file's values");
  cmd->add_option("--robot-sigma", opts->robot_sigma,
                  "the robot's pose accuracy per axis, MM,DEG (e.g. 0.05,0.005), imposed on the "
                  "joint refinement; 0,0 takes the robot poses as exact. Without it the accuracy "
                  "is estimated from the data (variance components; 0.05 mm, 0.005 deg only start "
                  "the estimate and fix its translation-to-rotation ratio)");
  camera_opt->excludes(prior_opt);
  camera_opt->excludes(opts->fix_option);
  cmd->callback([opts]() {
    const auto t0 = std::chrono::steady_clock::now();
    pipeline::CalibrationStageOptions options;
    options.hand_eye.method = methodOrThrow(opts->hand_eye_method);
    if (opts->fix_option->count() > 0) applyFixList(opts->fix, options.camera);
    if (!opts->robot_sigma.empty()) applyRobotSigma(opts->robot_sigma, options.refinement);
    if (std::error_code ec; !opts->report.empty() && std::filesystem::exists(opts->report, ec) &&
                            !std::filesystem::is_directory(opts->report, ec)) {
      throw InputError(opts->report, 0, "--report", "exists and is not a directory");
    }
    const calib::CalibrationDataset dataset = calib::readCalibrationDataset(opts->dataset);
    const bool fixed = dataset.mount == calib::Mount::kEyeToHand;
    if (fixed && !opts->report.empty()) {
      throw InputError((dataset.directory / "dataset.yaml").string(), 0, "mount",
                       "--report does not support eye_to_hand datasets yet (its figures are of "
                       "T_end_cam); calibrate without --report");
    }
    if (!opts->camera.empty()) {
      options.camera.fixed_camera =
          calib::readCameraFile(opts->camera, dataset.image_width, dataset.image_height).camera;
    }
    if (!opts->camera_prior.empty()) {
      const calib::CameraPrior prior =
          calib::readCameraFile(opts->camera_prior, dataset.image_width, dataset.image_height);
      if (!prior.hasAnySigma()) {
        throw InputError(opts->camera_prior, 0, "sigmas",
                         "no 1-sigma values (fx_px, fy_px, cx_px, cy_px, k1, ...): a prior needs "
                         "them; use --camera to hold the intrinsics fixed instead");
      }
      options.camera.prior = prior;
    }
    const pipeline::CalibrationImages images =
        pipeline::loadCalibrationImages(dataset, options.laser_channel);
    std::string current_step;
    std::unique_ptr<ProgressBar> bar;
    const bool quiet = opts->quiet || opts->json;
    auto progress = [&](const std::string& step, int done, int total) {
      if (step != current_step) {
        if (bar) bar->finish();
        bar = std::make_unique<ProgressBar>(step, total, quiet);
        current_step = step;
      }
      bar->update(done);
    };
    pipeline::CalibrationStageResult result =
        pipeline::runCalibrationStage(dataset, images, options, progress);
    if (bar) bar->finish();
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    // A stage whose data is there but too weak is an error (nothing is written); a stage whose
    // data is absent (no laser images, no robot poses) leaves its part out of the model.
    if (!result.camera_status.ok) {
      throw std::runtime_error("camera calibration failed: " + result.camera_status.reason +
                               " (no output written)");
    }
    if (result.hand_eye_status.ran && !result.hand_eye_status.ok) {
      throw std::runtime_error("hand-eye calibration failed: " + result.hand_eye_status.reason +
                               " (no output written)");
    }
    if (result.plane_status.ran && !result.plane_status.ok) {
      throw std::runtime_error("laser plane calibration failed: " + result.plane_status.reason +
                               " (no output written)");
    }
    if (!result.complete()) {
      // Partial calibrations are written too, but say what is missing in the file itself.
      if (!result.plane_status.ok) {
        result.info.warnings.push_back("laser plane not calibrated: " + result.plane_status.reason);
      }
      if (!result.hand_eye_status.ok) {
        result.info.warnings.push_back("hand-eye not calibrated: " + result.hand_eye_status.reason);
      }
    }
    result.info.date_utc = utcNow();
    result.info.lscan_version = kVersion;
    result.info.source = dataset.directory.string();
    for (const auto& w : result.warnings) result.info.warnings.push_back(w);
    result.info.residuals["compute_time_s"] = seconds;
    const calib::PoseSetCheck pose_check =
        fixed ? calib::PoseSetCheck{} : calib::checkPoseSet(poseSetInput(dataset, result));
    const std::vector<int> pose_view_ids = poseSetViewIds(dataset, result);
    // The report first (it appears complete or not at all), then the model; a model that cannot
    // be written takes the report with it.
    if (!opts->report.empty()) {
      CalibrationReportInput report;
      report.dataset = &dataset;
      report.result = &result;
      report.options = &options;
      report.pose_check = &pose_check;
      report.model_path = opts->out;
      report.command_line = "lscan calibrate " + opts->dataset + " --out " + opts->out +
                            " --report " + opts->report + " --hand-eye-method " +
                            opts->hand_eye_method;
      if (!opts->camera.empty()) report.command_line += " --camera " + opts->camera;
      if (!opts->camera_prior.empty()) {
        report.command_line += " --camera-prior " + opts->camera_prior;
      }
      if (opts->fix_option->count() > 0) report.command_line += " --fix " + opts->fix;
      report.seconds = seconds;
      writeCalibrationReport(opts->report, report);
    }
    try {
      const std::filesystem::path out_dir = std::filesystem::path(opts->out).parent_path();
      if (!out_dir.empty()) std::filesystem::create_directories(out_dir);
      calib::writeSensorModel(opts->out, result.model, result.info);
    } catch (...) {
      if (!opts->report.empty()) {
        std::error_code ec;
        std::filesystem::remove_all(opts->report, ec);
      }
      throw;
    }
    if (opts->json) {
      printJson(result, seconds, opts->out, pose_check, pose_view_ids, opts->report);
    } else {
      printText(result, dataset, seconds);
      if (fixed) {
        std::cout << "pose-set check: not run (it reasons about a sensor on the arm)\n";
      } else {
        printPoseCheck(pose_check, pose_view_ids);
      }
      std::cout << "wrote " << opts->out << "\n";
      if (!opts->report.empty()) std::cout << "wrote " << opts->report << "/index.html\n";
    }
  });
}

}  // namespace lscan::apps
