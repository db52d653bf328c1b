#pragma once
/// The production line's loop (`lscan run`): frames from a CellSource are cut into one scan per
/// part by the robot's scan signal (apps/line/scan_signal.hpp), run through the frame pipeline in
/// chunks while the sweep goes on (each chunk once the robot stream covers it: poses are never
/// extrapolated), and when the signal says the sweep has ended the part's cloud is registered to
/// the model and reported. With early registration (LineRunConfig) the global alignment runs in
/// the background on the cloud so far while the sweep goes on, so that only ICP remains at its end
/// (the line's first sweep too: apps/line/part_swept_detector.hpp). A part that fails is reported
/// with its reason and the line goes on. Buffers (chunk images, the part's cloud, the robot log)
/// are allocated once and reused, so the memory stays flat over hours.

#include <Eigen/Geometry>
#include <atomic>
#include <cstdint>
#include <cstdio>
#include <functional>
#include <map>
#include <optional>
#include <string>

#include "apps/line/cell_source.hpp"
#include "apps/line/line_config.hpp"
#include "apps/pose_measurement.hpp"
#include "calib/scan_recording.hpp"
#include "calib/sensor_model.hpp"
#include "pipeline/frame_pipeline.hpp"
#include "pipeline/point_cloud.hpp"
#include "registration/pose_covariance.hpp"

namespace lscan::apps {

/// One finished part, as reported on the JSON line.
struct PartReport {
  std::int32_t part = 0;        ///< the scan id of the robot signal
  std::int64_t t_first_ns = 0;  ///< first and last frame of the sweep, camera clock
  std::int64_t t_last_ns = 0;
  long frames = 0;               ///< frames of the sweep received
  long frames_without_pose = 0;  ///< of those, rejected by the pose lookup
  long points = 0;               ///< cloud points of the sweep
  bool sweep_complete = true;    ///< false: the stream ended before the signal did
  PoseMeasurement pose;
  /// How the pose was found: "global" (global alignment on the whole cloud at the sweep's end),
  /// "early" (ICP on the whole cloud from the early registration of the cloud so far) or
  /// "global_after_early" (the early pose did not register on the whole cloud; global again).
  std::string registration = "global";
  /// Frames of the sweep in the cloud the early registration ran on (0: none ran). A sweep after
  /// others starts it at `early_registration_share` of their frames, the line's first sweep once
  /// its cloud shows the whole part (`early_registration_first_sweep`).
  long early_frames = 0;
  double early_wait_ms = 0.0;    ///< at the sweep's end, waiting for the early registration
  double early_global_ms = 0.0;  ///< the early global alignment (in the background)
  /// End of sweep -> pose ready: from the moment the sweep's data was complete (the robot's end
  /// signal and the sweep's last frame both received) to the pose.
  double latency_ms = 0.0;
  /// The pose's 6x6 covariance (registration/pose_covariance.hpp; docs/conventions.md, "Pose
  /// covariance"), computed after the pose (not part of latency_ms); unset when not registered
  /// or not asked for (LineRunOptions::covariance), invalid (with its reason) when it could not
  /// be estimated.
  std::optional<registration::PoseCovariance> covariance;
  double covariance_ms = 0.0;  ///< the covariance's computation, after the pose
  std::string cloud_path;  ///< where the part's cloud was kept (LineRunOptions::keep_cloud)
  /// Steady clock when the part's measurement (the pose and its covariance) was complete: the
  /// outputs' latencies are counted from it.
  std::int64_t pose_steady_ns = 0;
};

/// What the line does with the sweep that is about to begin (LineRunOptions::before_part).
struct PartDecision {
  bool scan = true;  ///< false: the sweep is left out (no part, its frames are not used)
  /// Set: the line scans with this sensor model from this sweep on (same camera size).
  std::optional<calib::SensorModel> model;
  /// With `model`: its stated 1-sigma (calib::CalibrationInfo::sigmas), for the covariance.
  std::map<std::string, double> model_sigmas;
};

/// What each part's pose covariance is computed from, besides the part's cloud and flange poses.
struct LineCovarianceOptions {
  bool enabled = false;
  PoseMeasurementOptions measurement;  ///< as the measurer's (crop margin, ICP gates)
  std::map<std::string, double> calibration_sigmas;  ///< of the sensor model in use
  registration::RobotPoseNoise robot;                ///< the robot's reported-pose noise
};

/// The report as one JSON object on one line (no newline): part, t_first_ns, t_last_ns, frames,
/// points, status ("ok" / "not_registered"), reason, T_base_object (4x4 rows, mm),
/// euler_zyx_deg {rx, ry, rz} (R = Rz Ry Rx), translation_mm, fitness, rmse_mm, registration,
/// latency_ms and its parts timing_ms {early_wait, crop, global, icp}, with early_frames and
/// early_global_ms (spent during the sweep, not part of the latency); when registered with a
/// covariance asked for, covariance_ms and the covariance's members (apps/pose_uncertainty.hpp,
/// covarianceJsonMembers), or "covariance": null, "sigma": null with "covariance_reason".
std::string partReportJson(const PartReport& report);

struct LineRunOptions {
  LineRunConfig line;
  pipeline::FramePipelineOptions pipeline;
  double duration_s = 0.0;  ///< > 0: stop after this long (finishing the current part)
  /// Set (e.g. by SIGINT/SIGTERM): finish the current part, then stop.
  const std::atomic<bool>* stop_requested = nullptr;
  /// Called for every finished part, in part order, one part at a time: on the line's thread,
  /// or (a registered part whose covariance is computed) on the part's completion thread while
  /// the line goes on with the next sweep. The same for keep_cloud and on_part_cloud.
  std::function<void(const PartReport&)> on_part;
  /// Called before on_part with the part's cloud (base frame): returns the file it was kept in
  /// ("" when not kept), reported as PartReport::cloud_path.
  std::function<std::string(const PartReport&, const pipeline::PointCloud&)> keep_cloud;
  /// Called between parts, when a new sweep (scan id `part`) begins, before any of its frames is
  /// used: pause (leave sweeps out), resume, or a new sensor model (e.g. after an on-site
  /// calibration, which then runs on the line's thread between parts).
  std::function<PartDecision(std::int32_t part)> before_part;
  /// Called with every finished part and its cloud (base frame, mm) just before on_part (on the
  /// same thread); must not keep the reference.
  std::function<void(const PartReport&, const pipeline::PointCloud&)> on_part_cloud;
  /// Called on the line's thread for every frame received (before it is used); must return at
  /// once (the operator page's live view copies one now and then).
  std::function<void(const pipeline::Frame&)> on_frame;
  bool quiet = false;                              ///< no statistics on stderr
  /// When set, the frames of every sweep and the whole robot stream (with its scan signal) are
  /// written to it as they arrive: a recording `lscan run --source` replays. finish() is the
  /// caller's.
  calib::ScanRecordingWriter* recorder = nullptr;
  /// The measurer's support-plane settings. The platform of a line stays where it is, so the
  /// early registration removes it with the plane the last full sweep found: a partial sweep does
  /// not show the platform around the whole part, which the crop's own test needs. The first sweep
  /// has no such plane: its early registration waits until the cloud so far passes that test.
  SupportPlaneOptions support;
  /// Each registered part's pose covariance (PartReport::covariance), after its pose.
  LineCovarianceOptions covariance;
};

struct LineRunSummary {
  long frames = 0;
  long frames_dropped = 0;
  long parts = 0;
  long parts_ok = 0;
  double seconds = 0.0;
  double latency_p50_ms = 0.0, latency_p99_ms = 0.0, latency_max_ms = 0.0;
  std::string stopped_by;  ///< "end of stream", "signal" or "duration"
};

/// Runs the line until the source ends, a stop is requested or the duration is over.
LineRunSummary runLine(CellSource& source, const calib::SensorModel& model,
                       const PoseMeasurer& measurer, const LineRunOptions& options);

}  // namespace lscan::apps
