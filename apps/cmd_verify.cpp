// `lscan verify DATASET --calib calib.yaml`: the paper's accuracy verification (section IV-C,
// Table II) on a verification dataset, via pipeline::runVerification.
#include <CLI/CLI.hpp>
#include <chrono>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>

#include "apps/cli_common.hpp"
#include "calib/calibration_dataset.hpp"
#include "calib/input_error.hpp"
#include "calib/sensor_model_io.hpp"
#include "pipeline/calibration_stage.hpp"
#include "pipeline/verification.hpp"

namespace lscan::apps {
namespace {

struct VerifyOptions {
  std::string dataset;
  std::string calib;
  bool json = false;
  bool ignore_truth = false;
  bool points = false;
  bool classic_detector = false;
};

const char* sourceName(pipeline::BoardPoseSource s) {
  switch (s) {
    case pipeline::BoardPoseSource::kClearImage:
      return "clear image";
    case pipeline::BoardPoseSource::kLaserImage:
      return "laser image";
    case pipeline::BoardPoseSource::kRobotPose:
      return "robot pose";
    case pipeline::BoardPoseSource::kNone:
      break;
  }
  return "none";
}

const char* familyName(pipeline::GridFamily f) { return f == pipeline::GridFamily::kX ? "x" : "y"; }

std::string stats(const pipeline::ErrorStats& s) {
  return "mean " + formatFixed(s.mean_mm, 4) + " mm, std " + formatFixed(s.std_mm, 4) +
         " mm, max " + formatFixed(s.max_mm, 4) + " mm (" + std::to_string(s.count) + ")";
}

void printText(const pipeline::VerificationResult& r, bool points, double seconds) {
  for (const auto& v : r.views) {
    std::cout << "view " << v.view << ": board pose from " << sourceName(v.board_pose) << ", "
              << v.stripe_points << " stripe points, " << v.crossings << " grid crossings"
              << (v.skipped.empty() ? "" : " (" + v.skipped + ")") << "\n";
  }
  std::cout << "intersection points: " << r.points.size() << "\n";
  if (points) {
    for (const auto& p : r.points) {
      std::cout << "  view " << p.view << " line " << familyName(p.family) << "=" << p.index
                << " uv (" << formatFixed(p.uv.x(), 3) << ", " << formatFixed(p.uv.y(), 3)
                << ") base (" << formatFixed(p.p_base_mm.x(), 3) << ", "
                << formatFixed(p.p_base_mm.y(), 3) << ", " << formatFixed(p.p_base_mm.z(), 3)
                << ")";
      if (p.p_base_true_mm) {
        std::cout << " error " << formatFixed((p.p_base_mm - *p.p_base_true_mm).norm(), 4) << " mm";
      }
      std::cout << "\n";
    }
    for (const auto& m : r.intervals) {
      std::cout << "  interval views " << m.view_a << "-" << m.view_b << " line "
                << familyName(m.family) << "=" << m.index << ": measured "
                << formatFixed(m.measured_mm, 4) << " nominal " << formatFixed(m.nominal_mm, 4)
                << " error " << formatFixed(m.error_mm, 4) << " mm\n";
    }
  }
  std::cout << "interval measurement error (nominal from "
            << (r.nominal_from_truth ? "truth.yaml" : "robot poses + calibrated model")
            << "): " << stats(r.interval_error) << "   [paper: 0.125 / 0.093 mm]\n";
  std::cout << "plane fitting error: " << stats(r.plane_error) << "   [paper: 0.210 / 0.190 mm]\n";
  if (r.plane_error.count > 0) {
    std::cout << "  plane (base): n = (" << formatFixed(r.plane_normal_base.x(), 6) << ", "
              << formatFixed(r.plane_normal_base.y(), 6) << ", "
              << formatFixed(r.plane_normal_base.z(), 6)
              << "), d = " << formatFixed(r.plane_distance_mm, 3) << " mm\n";
  }
  if (r.absolute_error) std::cout << "absolute 3-D error: " << stats(*r.absolute_error) << "\n";
  if (!r.valid) std::cout << "not valid: " << r.reason << "\n";
  for (const auto& w : r.warnings) std::cout << "warning: " << w << "\n";
  std::cout << "time: " << formatFixed(seconds, 3) << " s\n";
}

std::string jsonStats(const pipeline::ErrorStats& s) {
  std::ostringstream j;
  j.precision(12);
  j << "{\"count\": " << s.count << ", \"mean_mm\": " << s.mean_mm << ", \"std_mm\": " << s.std_mm
    << ", \"max_mm\": " << s.max_mm << "}";
  return j.str();
}

void printJson(const pipeline::VerificationResult& r, double seconds) {
  std::ostringstream j;
  j.precision(12);
  j << "{\"valid\": " << (r.valid ? "true" : "false") << ", \"reason\": \"" << jsonEscape(r.reason)
    << "\", \"seconds\": " << seconds << ", \"nominal_from\": \""
    << (r.nominal_from_truth ? "truth" : "robot_poses") << "\", \"views\": [";
  for (std::size_t i = 0; i < r.views.size(); ++i) {
    const auto& v = r.views[i];
    j << (i ? ", " : "") << "{\"view\": " << v.view << ", \"board_pose\": \""
      << sourceName(v.board_pose) << "\", \"stripe_points\": " << v.stripe_points
      << ", \"crossings\": " << v.crossings << ", \"skipped\": \"" << jsonEscape(v.skipped)
      << "\"}";
  }
  j << "], \"points\": [";
  for (std::size_t i = 0; i < r.points.size(); ++i) {
    const auto& p = r.points[i];
    j << (i ? ", " : "") << "{\"view\": " << p.view << ", \"line\": \"" << familyName(p.family)
      << "\", \"index\": " << p.index << ", \"uv\": [" << p.uv.x() << ", " << p.uv.y()
      << "], \"p_base_mm\": [" << p.p_base_mm.x() << ", " << p.p_base_mm.y() << ", "
      << p.p_base_mm.z() << "]";
    if (p.p_base_true_mm) {
      j << ", \"p_base_true_mm\": [" << p.p_base_true_mm->x() << ", " << p.p_base_true_mm->y()
        << ", " << p.p_base_true_mm->z() << "]";
    }
    j << "}";
  }
  j << "], \"intervals\": [";
  for (std::size_t i = 0; i < r.intervals.size(); ++i) {
    const auto& m = r.intervals[i];
    j << (i ? ", " : "") << "{\"view_a\": " << m.view_a << ", \"view_b\": " << m.view_b
      << ", \"line\": \"" << familyName(m.family) << "\", \"index\": " << m.index
      << ", \"measured_mm\": " << m.measured_mm << ", \"nominal_mm\": " << m.nominal_mm
      << ", \"error_mm\": " << m.error_mm << "}";
  }
  j << "], \"interval_error\": " << jsonStats(r.interval_error)
    << ", \"plane_error\": " << jsonStats(r.plane_error) << ", \"plane_base\": {\"normal\": ["
    << r.plane_normal_base.x() << ", " << r.plane_normal_base.y() << ", " << r.plane_normal_base.z()
    << "], \"distance_mm\": " << r.plane_distance_mm
    << "}, \"absolute_error\": " << (r.absolute_error ? jsonStats(*r.absolute_error) : "null")
    << ", \"warnings\": [";
  for (std::size_t i = 0; i < r.warnings.size(); ++i) {
    j << (i ? ", " : "") << "\"" << jsonEscape(r.warnings[i]) << "\"";
  }
  j << "]}";
  std::cout << j.str() << "\n";
}

}  // namespace

void registerVerifyCommand(CLI::App& app) {
  auto opts = std::make_shared<VerifyOptions>();
  CLI::App* cmd = app.add_subcommand(
      "verify",
      "Measure a calibration's accuracy as in the paper's section IV-C (Table II): a fixed board, "
      "the laser stripe laid across its grid at several robot poses. The stripe's crossings with "
      "the grid lines are triangulated with the calibrated model and taken to the base frame; "
      "prints the interval measurement error between neighbouring poses, the plane-fitting "
      "error of all points and, when the dataset has truth.yaml (the twin's), the absolute error.\n"
      "Example: lscan simulate verification --out /tmp/ver && lscan verify /tmp/ver --calib "
      "calib.yaml");
  cmd->add_option("dataset", opts->dataset, "verification dataset directory (calibration format)")
      ->required();
  cmd->add_option("--calib,-c", opts->calib, "sensor model (YAML from lscan calibrate)")
      ->required();
  cmd->add_flag("--json", opts->json, "print the result as one JSON object");
  cmd->add_flag("--ignore-truth", opts->ignore_truth,
                "take nominal intervals from the robot poses even when truth.yaml exists");
  cmd->add_flag("--classic-detector", opts->classic_detector,
                "fall back to cv::findChessboardCorners when the sector-based detector fails "
                "(slow: about a minute per image where the board is cut off)");
  cmd->add_flag("--points", opts->points, "list every intersection point and interval");
  cmd->callback([opts]() {
    const auto t0 = std::chrono::steady_clock::now();
    const calib::LoadedSensorModel model = calib::readSensorModel(opts->calib);
    const calib::CalibrationDataset dataset = calib::readCalibrationDataset(opts->dataset);
    const std::optional<pipeline::VerificationTruth> truth =
        pipeline::readVerificationTruth(dataset.directory);
    pipeline::VerificationOptions options;
    options.use_truth = !opts->ignore_truth;
    options.detection.fallback_classic = opts->classic_detector;
    const pipeline::CalibrationImages images =
        pipeline::loadCalibrationImages(dataset, pipeline::CalibrationStageOptions{}.laser_channel);
    const pipeline::VerificationResult result =
        pipeline::runVerification(dataset, images, model.model, truth ? &*truth : nullptr, options);
    const double seconds =
        std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    if (opts->json) {
      printJson(result, seconds);
    } else {
      printText(result, opts->points, seconds);
    }
    if (!result.valid) throw std::runtime_error("verification failed: " + result.reason);
  });
}

}  // namespace lscan::apps
