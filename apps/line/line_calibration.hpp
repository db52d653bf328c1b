#pragma once
/// Calibration as the line's first stage, as in a real cell: line.yaml names a sensor model to
/// read, or asks for on-site calibration. Then the robot runs the paper's capture procedure
/// (section III-E: 4 target placements at pose I, then 6 poses with clear and laser images) on
/// the twin (sim's dataset generator, into a temporary directory), or a calibration dataset
/// directory is read; lscan calibrates (pipeline::runCalibrationStage), checks the result against
/// the configured limits, writes it, and only then does the line start scanning.

#include <cstdint>
#include <string>
#include <vector>

#include "apps/line/line_config.hpp"
#include "calib/sensor_model.hpp"
#include "pipeline/calibration_stage.hpp"
#include "sim/scenario.hpp"

namespace lscan::apps {

/// The limits `result` fails, one sentence each ("reprojection RMS 0.61 px > 0.5 px"); empty when
/// every stage ran and every limit holds. Uses the refined figures when the joint refinement
/// converged, else the closed-form ones; the hand-eye 1-sigma needs the refinement's covariance.
std::vector<std::string> calibrationLimitFailures(const pipeline::CalibrationStageResult& result,
                                                  const CalibrationLimits& limits);

struct LineCalibration {
  calib::SensorModel model;
  bool calibrated_on_site = false;
  std::string summary;  ///< one line for the log
};

/// Reads or calibrates the sensor model (progress on stderr unless quiet). Throws InputError for
/// a bad file or dataset and std::runtime_error naming the failed limits (nothing is written).
LineCalibration prepareLineCalibration(const LineCalibrationConfig& config,
                                       const sim::Scenario& twin_scenario, std::uint64_t seed,
                                       bool quiet);

}  // namespace lscan::apps
