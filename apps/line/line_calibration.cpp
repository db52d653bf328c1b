#include "apps/line/line_calibration.hpp"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <system_error>

#include "apps/cli_common.hpp"
#include "calib/calibration_dataset.hpp"
#include "calib/input_error.hpp"
#include "calib/pose.hpp"
#include "calib/sensor_model_io.hpp"
#include "lscan/version.hpp"
#include "sim/dataset_generator.hpp"

namespace lscan::apps {
namespace {

std::string number(double x) {
  std::ostringstream s;
  s.precision(4);
  s << x;
  return s.str();
}

/// A temporary directory removed at scope exit.
class ScratchDirectory {
 public:
  ScratchDirectory() {
    path_ = std::filesystem::temp_directory_path() /
            ("lscan-run-calibration-" + std::to_string(::getpid()));
    std::filesystem::remove_all(path_);
    std::filesystem::create_directories(path_);
  }
  ~ScratchDirectory() {
    std::error_code ec;
    std::filesystem::remove_all(path_, ec);
  }
  ScratchDirectory(const ScratchDirectory&) = delete;
  ScratchDirectory& operator=(const ScratchDirectory&) = delete;
  const std::filesystem::path& path() const { return path_; }

 private:
  std::filesystem::path path_;
};

}  // namespace

std::vector<std::string> calibrationLimitFailures(const pipeline::CalibrationStageResult& r,
                                                  const CalibrationLimits& limits) {
  std::vector<std::string> failures;
  for (const auto& [name, status] : {std::pair{"camera", &r.camera_status},
                                     std::pair{"hand-eye", &r.hand_eye_status},
                                     std::pair{"laser plane", &r.plane_status}}) {
    if (!status->ok) {
      failures.push_back(std::string(name) + " not calibrated: " +
                         (status->reason.empty() ? "no data" : status->reason));
    }
  }
  if (!failures.empty()) return failures;
  const bool refined = r.refined && r.refined->converged;
  const double reprojection_px = refined ? r.refined->feature_rms_px : r.camera.rms_px;
  const double plane_mm = refined ? r.refined->stripe_rms_mm : r.plane->rms_mm;
  if (!(reprojection_px <= limits.max_reprojection_rms_px)) {
    failures.push_back("reprojection RMS " + number(reprojection_px) + " px > " +
                       number(limits.max_reprojection_rms_px) + " px");
  }
  if (!(plane_mm <= limits.max_plane_rms_mm)) {
    failures.push_back("laser plane RMS " + number(plane_mm) + " mm > " +
                       number(limits.max_plane_rms_mm) + " mm");
  }
  if (!refined || !r.refined->has_covariance) {
    failures.push_back("no hand-eye uncertainty (the joint refinement gave no covariance" +
                       (r.refined && !r.refined->reason.empty() ? ": " + r.refined->reason
                                                                : std::string()) +
                       ")");
    return failures;
  }
  const calib::JointSigmas& sg = r.refined->sigmas;
  const double sigma_mm = sg.T_end_cam_translation_mm.maxCoeff();
  const double sigma_rad = sg.T_end_cam_rotation_rad.maxCoeff();
  if (!(sigma_mm <= limits.max_hand_eye_sigma_mm)) {
    failures.push_back("hand-eye translation 1-sigma " + number(sigma_mm) + " mm > " +
                       number(limits.max_hand_eye_sigma_mm) + " mm");
  }
  if (!(sigma_rad <= limits.max_hand_eye_sigma_rad)) {
    failures.push_back("hand-eye rotation 1-sigma " + number(radToDeg(sigma_rad)) + " deg > " +
                       number(radToDeg(limits.max_hand_eye_sigma_rad)) + " deg");
  }
  return failures;
}

LineCalibration prepareLineCalibration(const LineCalibrationConfig& config,
                                       const sim::Scenario& twin_scenario, std::uint64_t seed,
                                       bool quiet) {
  LineCalibration out;
  if (config.mode == CalibrationMode::kFile) {
    out.model = calib::readSensorModel(config.file).model;
    out.summary = "sensor model " + config.file.string();
    return out;
  }
  // On-site: capture on the twin, or read the dataset the robot captured.
  std::unique_ptr<ScratchDirectory> scratch;
  std::filesystem::path dataset_dir = config.dataset;
  if (dataset_dir.empty()) {
    scratch = std::make_unique<ScratchDirectory>();
    dataset_dir = scratch->path();
    ProgressBar bar("calibration capture (twin)", 16, quiet);
    sim::GenerateOptions generate;
    generate.directory = dataset_dir;
    generate.seed = seed;
    generate.progress = [&bar](long done, long) { bar.update(done); };
    const sim::GenerateSummary captured = sim::generateCalibrationDataset(twin_scenario, generate);
    bar.finish();
    if (!captured.valid) {
      throw std::runtime_error("on-site calibration: the twin could not capture the dataset: " +
                               captured.reason);
    }
  }
  pipeline::CalibrationStageOptions options;
  const calib::CalibrationDataset dataset = calib::readCalibrationDataset(dataset_dir);
  const pipeline::CalibrationImages images =
      pipeline::loadCalibrationImages(dataset, options.laser_channel);
  std::unique_ptr<ProgressBar> bar;
  std::string step_shown;
  pipeline::CalibrationStageResult result = pipeline::runCalibrationStage(
      dataset, images, options, [&](const std::string& step, int done, int total) {
        if (step != step_shown) {
          if (bar) bar->finish();
          bar = std::make_unique<ProgressBar>("calibration: " + step, total, quiet);
          step_shown = step;
        }
        bar->update(done);
      });
  if (bar) bar->finish();
  const std::vector<std::string> failures = calibrationLimitFailures(result, config.limits);
  if (!failures.empty()) {
    std::string why;
    for (const std::string& f : failures) why += (why.empty() ? "" : "; ") + f;
    throw std::runtime_error("on-site calibration failed its limits, the line does not start: " +
                             why + " (nothing written)");
  }
  result.info.lscan_version = kVersion;
  result.info.source = config.dataset.empty() ? "on-site calibration on the twin"
                                              : dataset.directory.string();
  for (const std::string& w : result.warnings) result.info.warnings.push_back(w);
  const std::filesystem::path out_dir = config.file.parent_path();
  if (!out_dir.empty()) std::filesystem::create_directories(out_dir);
  calib::writeSensorModel(config.file, result.model, result.info);
  out.model = result.model;
  out.calibrated_on_site = true;
  const calib::JointSigmas& sg = result.refined->sigmas;
  out.summary = "on-site calibration written to " + config.file.string() + ": reprojection RMS " +
                number(result.refined->feature_rms_px) + " px, plane RMS " +
                number(result.refined->stripe_rms_mm) + " mm, hand-eye 1-sigma " +
                number(sg.T_end_cam_translation_mm.maxCoeff()) + " mm / " +
                number(radToDeg(sg.T_end_cam_rotation_rad.maxCoeff())) + " deg";
  return out;
}

}  // namespace lscan::apps
