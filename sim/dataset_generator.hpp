#pragma once
/// Writes the twin's datasets in lscan's documented formats (docs/formats.md), each with a
/// truth.yaml beside it (docs/twin.md, "Truth file"): the true sensor model, the noise settings,
/// and per view the true T_base_end, T_base_target and T_cam_target (4x4, mm).
///   calibration:  dataset.yaml, captures.csv, images/  (the paper's 16 images, III-E)
///   verification: the same layout, 4 views 20 mm apart (IV-C)
/// Images are rendered in parallel (TBB, one image per task); the output depends only on the
/// scenario and the seed.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <optional>
#include <string>

#include "calib/calibration_dataset.hpp"
#include "sim/scenario.hpp"

namespace lscan::sim {

struct GenerateOptions {
  std::filesystem::path directory;  ///< created if missing; existing files are overwritten
  std::uint64_t seed = 1;
  /// Set: every view with a laser image is written as one colour photo instead of a laser and a
  /// clear image (captures.csv laser_image = board_image, dataset.yaml laser_colour): the clear
  /// view in all three channels (each with its own noise) and the stripe, rendered without noise,
  /// added to the laser colour's channel (clipped at 255). No crosstalk between channels.
  std::optional<calib::LaserColour> single_image_colour;
  /// Calibration datasets: kEyeToHand renders the camera fixed above the platform and the board on
  /// the flange (sim/procedure.hpp, planEyeToHandCalibration); dataset.yaml says `mount:
  /// eye_to_hand` and truth.yaml holds mount, T_base_cam and T_end_board instead of T_end_cam.
  calib::Mount mount = calib::Mount::kEyeInHand;
  /// Called after each image with (done, total); serialised, possibly from a worker thread.
  std::function<void(long done, long total)> progress;
};

struct GenerateSummary {
  bool valid = false;
  std::string reason;  ///< why nothing was written (a pose the UR5 cannot reach)
  int views = 0;
  int images = 0;
  double median_render_ms = 0.0;  ///< wall time of one image's rendering, median
};

GenerateSummary generateCalibrationDataset(const Scenario& scenario,
                                           const GenerateOptions& options);
GenerateSummary generateVerificationDataset(const Scenario& scenario,
                                            const GenerateOptions& options);

/// The reported pose of a distinct static robot pose: the true one perturbed by N(0, pose_sigma)
/// per axis in translation and rotation (base frame); the true one when noise_free.
Eigen::Isometry3d reportedStaticPose(const Scenario& scenario, const Eigen::Isometry3d& T_true,
                                     std::uint64_t seed, int robot_pose);

}  // namespace lscan::sim
