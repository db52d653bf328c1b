#pragma once
/// Pose measurement in real scenes (`lscan experiment pose --scenes`): a set of scene kinds of the
/// twin (sim/scan_scene.hpp) -- supports seen on some sides only, sweeps that start or end on the
/// part, clamps touching it, a neighbour beside it, the part partly beyond the laser line, and
/// a symmetric part measured up to its symmetry, and scenes that must be refused (nothing but
/// clutter, too little of the part) --
/// each swept at several platform angles and seeds, rendered in memory, run through the frame
/// pipeline and measured by apps::PoseMeasurer with no guess, then compared with the truth.
///
/// A pose reported as registered that is more than 1 mm or 0.5 deg off the truth (or any
/// registered pose in a scene without the part) is wrong. Scenes run in parallel (TBB).

#include <Eigen/Geometry>
#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "apps/experiment/pose_experiment.hpp"
#include "apps/pose_measurement.hpp"
#include "calib/sensor_model.hpp"
#include "sim/scan_scene.hpp"
#include "sim/scenario.hpp"

namespace lscan::experiment {

struct SceneKind {
  std::string name;
  std::string description;
  sim::ScanScene scene;
  /// What was seen fixes the part's pose: it must register. Otherwise it must be refused.
  bool must_register = true;
};

/// The standard set (at least 6 kinds that must register and 2 that must be refused).
std::vector<SceneKind> standardSceneKinds();

struct SceneExperimentOptions {
  int poses = 10;  ///< platform angles (and seeds) per kind
  std::uint64_t seed = 1;
  double sweep_speed_mm_s = 100.0;
  /// As the pose experiment's: the final ICP may take up to 150 iterations.
  apps::PoseMeasurementOptions measurement = defaultMeasurementOptions();
  double wrong_translation_mm = 1.0;
  double wrong_rotation_rad = 0.008726646259971648;  ///< 0.5 deg
};

struct SceneTrial {
  int kind = 0;
  int pose = 0;
  double platform_angle_rad = 0.0;
  Eigen::Isometry3d T_base_object_true = Eigen::Isometry3d::Identity();
  bool registered = false;
  bool wrong = false;
  std::string reason;  ///< why not registered
  /// When registered, against the truth up to the part's symmetry (axial: the axis' point and
  /// direction).
  double translation_error_mm = 0.0, rotation_error_rad = 0.0;
  std::string symmetry = "none";  ///< the model's (registration::ModelSymmetry::name)
  double fitness = 0.0, coverage = 0.0, seen_share = 0.0;
  double weak_share = 0.0, condition_ratio = 0.0, runner_up = 0.0;
  long cloud_points = 0;
  double registration_seconds = 0.0;
};

struct SceneKindSummary {
  std::string name;
  bool must_register = true;
  int trials = 0, registered = 0, wrong = 0;
  double mean_translation_mm = 0.0, mean_rotation_rad = 0.0;  ///< over the registered, not wrong
  double max_translation_mm = 0.0, max_rotation_rad = 0.0;
};

struct SceneExperimentResult {
  std::vector<SceneKind> kinds;
  std::vector<SceneTrial> trials;
  std::vector<SceneKindSummary> summaries;  ///< one per kind
  /// Over the kinds that must register: registered share and mean errors of the right poses.
  double registered_share = 0.0;
  double mean_translation_mm = 0.0, mean_rotation_rad = 0.0;
  int wrong = 0;  ///< over every kind
  double seconds = 0.0;
};

using SceneProgress = std::function<void(int done, int total)>;

/// Runs every kind `options.poses` times. Throws InputError when a sweep cannot be planned.
SceneExperimentResult runSceneExperiment(const sim::Scenario& scenario,
                                         const calib::SensorModel& sensor,
                                         const std::vector<SceneKind>& kinds,
                                         const SceneExperimentOptions& options = {},
                                         const SceneProgress& progress = {});

/// The table (one row per kind, then the totals).
std::string sceneExperimentText(const SceneExperimentResult& result);
std::string sceneExperimentJson(const SceneExperimentResult& result);

}  // namespace lscan::experiment
