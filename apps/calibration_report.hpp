#pragma once
/// The human-readable report of `lscan calibrate --report DIR`: report.md and index.html (the
/// same content) and PNG figures comparing the closed-form (the paper's sequence) and the jointly
/// refined calibration:
///   reprojection_per_view.png   per-view reprojection RMS, closed form vs refined (bar chart)
///   corner_residuals.png        every board feature's residual (du, dv), both solutions
///   plane_residuals.png         stripe-point-to-laser-plane distances (histogram), both
///   plane_residual_vs_depth.png the same against the camera-frame depth z
///   hand_eye_pairs.png          flange rotation angle of every pose pair, used / dropped
/// The folder appears complete or not at all: everything is written into a temporary directory
/// beside DIR, which is then renamed to DIR (an existing DIR is replaced).

#include <string>
#include <vector>

#include "calib/calibration_dataset.hpp"
#include "calib/pose_set_check.hpp"
#include "pipeline/calibration_stage.hpp"

namespace lscan::apps {

/// The pose-set check's input from a stage result: the posed, calibrated views (in the order the
/// stage gave them to the hand-eye solver), the closed-form T_end_cam when the hand-eye ran, the
/// board centre and the depths of the plane fit's inlier points.
calib::PoseSetInput poseSetInput(const calib::CalibrationDataset& dataset,
                                 const pipeline::CalibrationStageResult& result);

/// The view ids of poseSetInput(...).views, in the same order (to name PosePair / SuggestedPose
/// indices in reports).
std::vector<int> poseSetViewIds(const calib::CalibrationDataset& dataset,
                                const pipeline::CalibrationStageResult& result);

struct CalibrationReportInput {
  const calib::CalibrationDataset* dataset = nullptr;
  const pipeline::CalibrationStageResult* result = nullptr;
  const pipeline::CalibrationStageOptions* options = nullptr;
  const calib::PoseSetCheck* pose_check = nullptr;
  std::string model_path;    ///< where the sensor model was written
  std::string command_line;  ///< how lscan was called
  double seconds = 0.0;      ///< calibration time
};

/// Writes the report folder `dir` (see the header comment). Throws lscan::InputError naming the
/// directory or file that cannot be written; then nothing is left behind.
/// Precondition: every pointer of `input` is set.
void writeCalibrationReport(const std::string& dir, const CalibrationReportInput& input);

}  // namespace lscan::apps
