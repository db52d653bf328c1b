#pragma once
/// The paper's whole study (section IV) on the twin, what `lscan experiment paper` and `make demo`
/// run:
///  1. simulate the 16-image calibration dataset (III-E) and calibrate it: closed form (the
///     paper's sequence) and joint refinement (pipeline::runCalibrationStage);
///  2. simulate the verification dataset and measure Table II (pipeline::runVerification);
///  3. the pose experiment, Tables III-IV (pose_experiment.hpp);
///  4. one side-by-side table: the paper's figure, lscan's, the twin's truth;
///  5. a report folder: calib.yaml, the datasets, the clouds (PLY), PNG plots, index.html and
///     results.json.
/// A stage that fails throws (std::runtime_error naming the stage and the reason); what earlier
/// stages wrote stays.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "apps/experiment/pose_experiment.hpp"
#include "pipeline/calibration_stage.hpp"
#include "pipeline/verification.hpp"
#include "sim/scenario.hpp"

namespace lscan::experiment {

struct PaperExperimentOptions {
  std::filesystem::path out;                     ///< created if missing; files are overwritten
  std::filesystem::path model = "models/prism.stl";  ///< the prism's CAD model
  std::uint64_t seed = 1;  ///< calibration seed; verification seed + 1, pose seed + 2
  int trials = 10;         ///< pose trials (relative transforms)
  double sweep_speed_mm_s = 0.0;  ///< pose sweeps; 0 = the twin's 50 mm/s
  bool quick = false;      ///< only shown in the report's command line (the CLI's --quick)
  /// The twin; the built-in paper rig (sim::defaultScenario) when unset.
  std::optional<sim::Scenario> scenario;
};

/// One line of the side-by-side table; absent values print as "-".
struct PaperTableRow {
  std::string section;   ///< e.g. "intrinsics (eq. 18)"
  std::string quantity;  ///< e.g. "fx [px]"
  std::optional<double> paper, closed_form, refined, truth;
  int decimals = 3;
};

struct PaperExperimentResult {
  sim::Scenario scenario;  ///< the twin (its truth)
  pipeline::CalibrationStageResult calibration;
  double calibration_seconds = 0.0;  ///< reading + decoding + calibration stage
  pipeline::VerificationResult verification;
  PoseExperimentResult pose;
  std::vector<PaperTableRow> table;
  std::vector<std::filesystem::path> files;  ///< everything written, relative to out
  double seconds = 0.0;
};

/// Progress of the current step: `done` of `total`.
using StepProgress = std::function<void(const std::string& step, long done, long total)>;

/// Runs everything and writes the folder. Throws std::runtime_error when a stage fails and
/// InputError on I/O errors. A pose experiment with failed positions does not throw: the result
/// says so (pose.complete).
PaperExperimentResult runPaperExperiment(const PaperExperimentOptions& options,
                                         const StepProgress& progress = {});

/// The table as aligned text.
std::string paperTableText(const std::vector<PaperTableRow>& table);

/// Every figure as one JSON object.
std::string paperExperimentJson(const PaperExperimentResult& result);

}  // namespace lscan::experiment
