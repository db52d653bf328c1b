#pragma once
/// The paper's pose measurement experiment (IV-D, Figs. 10-14, Tables III-IV) on the twin, end to
/// end: the prism target stands on the rotary platform, which is turned in steps (10 deg) between
/// positions; at each position the twin's sweep is rendered in memory (twin_scan_source.hpp), run
/// through the frame pipeline into a cloud in the base frame, and measured by apps::PoseMeasurer
/// (shared with `lscan pose`): the support plane (the platform) is cropped, the cloud registered
/// to the CAD model with no initial guess (point-pair voting, then point-to-plane ICP). The
/// relative transforms between consecutive positions are compared with the true ones
/// (registration/relative_pose.hpp). Positions run in parallel (TBB), one task each.

#include <Eigen/Geometry>
#include <array>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <limits>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "apps/pose_measurement.hpp"
#include "calib/sensor_model.hpp"
#include "registration/mesh.hpp"
#include "registration/pose_covariance.hpp"
#include "registration/relative_pose.hpp"
#include "sim/part_models.hpp"
#include "sim/scenario.hpp"

namespace lscan::experiment {

/// PoseMeasurementOptions with the final ICP's max_iterations raised to 150.
inline apps::PoseMeasurementOptions defaultMeasurementOptions() {
  apps::PoseMeasurementOptions o;
  o.global.icp.max_iterations = 150;
  return o;
}

struct PoseExperimentOptions {
  int trials = 10;  ///< relative transforms; the platform takes trials + 1 positions
  double step_rad = 0.17453292519943295;  ///< platform turn between positions (10 deg)
  /// Angle of the first position; the twin's scan default (30 deg) when unset (NaN).
  double start_angle_rad = std::numeric_limits<double>::quiet_NaN();
  std::uint64_t seed = 1;
  /// Sweep speed (mm/s); 0 = the scenario's (50 mm/s, ~230 frames). Faster = fewer frames.
  double sweep_speed_mm_s = 0.0;
  /// Support-plane crop, model sampling, global alignment and ICP (apps/pose_measurement.hpp,
  /// shared with `lscan pose`); the final ICP may take up to 150 iterations (with 60, one of the
  /// 11 default positions stopped short of the 1e-4 mm / 1e-6 rad step tolerances).
  apps::PoseMeasurementOptions measurement = defaultMeasurementOptions();
  std::string model_file = "<CAD model>";  ///< names the model in errors (unit mismatch)
  /// When set, every position's cloud (whole pipeline output) is written here as
  /// position_NN.ply.
  std::filesystem::path clouds_directory;
  /// Keep each registered position's object points and their distances to the model (plots).
  bool keep_object_points = false;
  /// The robot's reported-pose error common to one sweep, for each pose's covariance; unset: the
  /// twin's own (twinRobotPoseNoise of the scenario's scan).
  std::optional<registration::RobotPoseNoise> robot_noise;
  /// The sensor model's stated 1-sigma (calib::CalibrationInfo::sigmas, e.g. a calib.yaml's),
  /// propagated into each covariance; empty: the sensor model is taken as exact.
  std::map<std::string, double> calibration_sigmas;
};

/// The twin's robot stream error (sim/robot_stream_error.hpp) as the covariance's robot noise: a
/// sinusoidal drift of amplitude A and random phase has the standard deviation A / sqrt(2) per
/// axis and the correlation cos(2 pi dt / period) (period: robot_drift_period_s, the middle of
/// the twin's spread of periods); the jitter is the twin's sample-to-sample jitter.
registration::RobotPoseNoise twinRobotPoseNoise(const sim::Scenario& scenario);

/// How often the true pose lies within the stated 2-sigma, per axis (tx ty tz rx ry rz of
/// registration/pose_covariance.hpp), over registered cases with a covariance.
struct CoverageTable {
  int cases = 0;
  std::array<int, 6> inside{};        ///< |error| <= 2 sigma
  std::array<double, 6> share{};      ///< inside / cases
  std::array<double, 6> rms_z{};      ///< RMS of error / sigma (1 for a right sigma)
  std::array<double, 6> median_sigma{};  ///< mm, rad
  int inside_all = 0;                 ///< every axis within 2 sigma
};

/// Adds one case (error as registration::poseErrorVector, covariance's sigma).
void addCoverageCase(CoverageTable& table, const registration::Vector6d& error,
                     const registration::Vector6d& sigma);
/// Fills share, rms_z and median_sigma from the cases added (their sigmas given again).
void finishCoverage(CoverageTable& table, std::span<const registration::Vector6d> errors,
                    std::span<const registration::Vector6d> sigmas);

/// One platform position: truth, the cloud, the registration.
struct PositionMeasurement {
  int position = 0;
  double platform_angle_rad = 0.0;
  Eigen::Isometry3d T_base_object_true = Eigen::Isometry3d::Identity();
  /// Measured pose (= measurement.T_base_object); meaningful only when registered.
  Eigen::Isometry3d T_base_object = Eigen::Isometry3d::Identity();
  bool registered = false;
  std::string reason;  ///< why not registered: "sweep: ", "frame pipeline: " or "registration: "
  apps::PoseMeasurement measurement;
  long frames = 0;
  long cloud_points = 0;   ///< pipeline output
  double scan_seconds = 0.0;          ///< rendering + frame pipeline
  double registration_seconds = 0.0;  ///< support-plane crop + global alignment + ICP
  std::filesystem::path cloud_file;   ///< when written
  /// When keep_object_points and registered: the cloud without its support plane, in the object
  /// frame (T_base_object^-1 p), and each point's distance to the nearest model sample (mm; NaN
  /// outside the model's search band).
  std::vector<Eigen::Vector3d> object_points_object_mm;
  std::vector<double> object_distances_mm;
  /// The measured pose's covariance (registration/pose_covariance.hpp), when registered.
  registration::PoseCovariance covariance;
};

/// The table over the registered positions with a valid covariance.
CoverageTable coverageOf(std::span<const PositionMeasurement> positions);

/// One relative transform between positions a and b (consecutive), both registered.
struct RelativeTrial {
  int position_a = 0, position_b = 0;
  Eigen::Isometry3d T_a_b_measured = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_a_b_true = Eigen::Isometry3d::Identity();
  registration::RelativePoseError error;
};

struct PoseExperimentResult {
  std::vector<PositionMeasurement> positions;
  std::vector<RelativeTrial> trials;  ///< consecutive pairs where both registered
  registration::RelativePoseErrorSummary summary;
  /// Absolute T_base_object error over the registered positions: mean / max (mm, rad).
  double mean_absolute_translation_mm = 0.0, max_absolute_translation_mm = 0.0;
  double mean_absolute_rotation_rad = 0.0, max_absolute_rotation_rad = 0.0;
  /// The true pose within each position's stated 2-sigma, per axis.
  CoverageTable coverage;
  int trials_requested = 0;
  /// Every position registered and every trial measured; otherwise `reason` names the first
  /// failure.
  bool complete = false;
  std::string reason;
  double seconds = 0.0;
};

/// Called once per finished position (from one thread at a time) with positions done / total.
using PositionProgress = std::function<void(int done, int total)>;

/// Runs the experiment with a (calibrated) sensor model against the object's CAD model (object
/// frame, mm). Never throws on a failed position: its `reason` says why; throws InputError when
/// a cloud cannot be written or the cloud and the model differ in units (PoseMeasurer).
PoseExperimentResult runPoseExperiment(const sim::Scenario& scenario,
                                       const calib::SensorModel& sensor,
                                       const registration::TriangleMesh& object_model,
                                       const PoseExperimentOptions& options = {},
                                       const PositionProgress& progress = {});

/// The coverage bench (`lscan experiment pose --coverage`): several parts (each alone on the
/// platform), platform angles spread over the turn and seeds; each scan measured with no guess and
/// its covariance compared with the truth.
struct CoverageBenchOptions {
  std::vector<sim::PartKind> parts = {sim::PartKind::kPrism, sim::PartKind::kBox,
                                      sim::PartKind::kBracket};
  int angles = 6;  ///< per part, 360 / angles apart
  int seeds = 3;   ///< per angle
  std::uint64_t seed = 1;
  double sweep_speed_mm_s = 0.0;  ///< 0: the scenario's
  apps::PoseMeasurementOptions measurement = defaultMeasurementOptions();
  std::optional<registration::RobotPoseNoise> robot_noise;  ///< unset: twinRobotPoseNoise
  std::map<std::string, double> calibration_sigmas;
};

struct CoverageCase {
  sim::PartKind part = sim::PartKind::kPrism;
  int seed_index = 0;
  PositionMeasurement measurement;  ///< position = case index
};

struct CoverageBenchResult {
  std::vector<CoverageCase> cases;
  CoverageTable table;  ///< over every registered case
  std::vector<std::pair<sim::PartKind, CoverageTable>> per_part;
  registration::RobotPoseNoise robot_noise;  ///< as used
  int not_registered = 0;
  double seconds = 0.0;
};

/// Runs the bench with `sensor` (the scans' pipeline model). Never throws on a failed scan.
CoverageBenchResult runCoverageBench(const sim::Scenario& scenario,
                                     const calib::SensorModel& sensor,
                                     const CoverageBenchOptions& options = {},
                                     const PositionProgress& progress = {});

/// The relative trials of consecutive positions (a, a + 1) that are both registered, and the
/// summary of their errors (pure; used by runPoseExperiment).
std::vector<RelativeTrial> compareConsecutivePositions(
    std::span<const PositionMeasurement> positions);

}  // namespace lscan::experiment
