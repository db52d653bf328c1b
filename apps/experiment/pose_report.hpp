#pragma once
/// What `lscan experiment pose` (and `experiment paper`) show of a pose experiment: a text report
/// with the paper's Tables III-IV beside lscan's figures, one JSON object, and the error
/// histograms of Figs. 13-14 (PNG).

#include <filesystem>
#include <ostream>
#include <string>
#include <vector>

#include "apps/experiment/pose_experiment.hpp"

namespace lscan::experiment {

/// Per position and per trial lines, then Tables III-IV: paper / lscan (mean, max) / truth.
void printPoseExperiment(const PoseExperimentResult& result, std::ostream& out);

/// The whole result as one JSON object (lengths in mm, angles in degrees).
std::string poseExperimentJson(const PoseExperimentResult& result);

/// The coverage table (per axis: cases within 2 sigma, share, RMS of error / sigma, median
/// sigma) as text lines, and as a JSON object {"cases", "axes": [{"axis", "inside", "share",
/// "rms_z", "median_sigma"} ...], "inside_all", "bar": [0.9, 0.98]} (sigma in mm / deg).
void printCoverageTable(const CoverageTable& table, std::ostream& out);
std::string coverageTableJson(const CoverageTable& table);

/// The coverage bench: one line per case, the table over all cases and per part.
void printCoverageBench(const CoverageBenchResult& result, std::ostream& out);
std::string coverageBenchJson(const CoverageBenchResult& result);

/// Writes pose_translation_errors.png (Trans-X/Y/Z/E, Fig. 13) and pose_rotation_errors.png
/// (Rot-X/Y/Z, Fig. 14) into `directory`; returns their paths. Throws InputError when it cannot.
std::vector<std::filesystem::path> writePoseHistograms(const PoseExperimentResult& result,
                                                       const std::filesystem::path& directory);

}  // namespace lscan::experiment
