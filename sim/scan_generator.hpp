#pragma once
/// The twin's scan: the robot sweeps the sensor linearly over the prism target (sim/prism_model)
/// standing on a rotary platform, and the camera records laser frames (docs/twin.md, "Scan").
///   Frames: 93 fps, exposure mid-times on the camera clock with a small jitter.
///   Robot: T_base_end at 125 Hz on the robot clock (camera clock = robot clock + offset), with an
///   encoder-like error: a slowly drifting systematic error plus a small sample-to-sample jitter.
///   Stripe: where the laser plane (camera frame) meets the scene (the mesh and the platform),
///   drawn one Gaussian cross-section per image column (or per row where the stripe is steep),
///   hidden where another face is nearer along the camera ray (occlusion) or between the emitter
///   and the point (shadow); weaker secondary peaks on the glass face (spurious reflections).
/// The twin uses the camera model only (calib/camera_model): no extractor, no solver.

#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "calib/image.hpp"
#include "sim/prism_model.hpp"
#include "sim/scan_scene.hpp"
#include "sim/scenario.hpp"

namespace lscan::sim {

/// How the sensor travels along the sweep line (docs/twin.md, "Sweeps").
enum class SweepKind {
  kStraight,      ///< once over the sweep at the constant speed
  kBackAndForth,  ///< forward, a turn at constant deceleration kTurnAccelerationMmS2, back over
                  ///< the same line to the start
  kRamp,          ///< once over the sweep, the speed rising linearly from 0.5 to 1.5 x the speed
};

/// "straight", "back_and_forth", "ramp".
const char* sweepKindName(SweepKind kind);
bool parseSweepKind(const std::string& name, SweepKind& kind);

/// Deceleration (and acceleration) of the back-and-forth turn, mm/s^2: a turn of 2 v / a seconds
/// that passes v^2 / (2 a) beyond the sweep's end.
inline constexpr double kTurnAccelerationMmS2 = 500.0;

/// The distance travelled along the sweep direction (mm) tau_s seconds after the sweep's start,
/// for a sweep of `length_mm` at `speed_mm_s` (kRamp: the mean speed). Defined for every tau
/// (before the start and after the end the motion continues as it was).
double sweepTravelMm(SweepKind kind, double speed_mm_s, double length_mm, double tau_s);
/// The sweep's duration (s): from its start to the end of its last leg.
double sweepDurationS(SweepKind kind, double speed_mm_s, double length_mm);

/// Where everything is: the platform, the object on it, the sweep.
struct ScanPlan {
  bool valid = false;
  std::string reason;
  Eigen::Isometry3d T_base_platform = Eigen::Isometry3d::Identity();  ///< unrotated platform
  Eigen::Isometry3d T_base_object = Eigen::Isometry3d::Identity();
  Eigen::Isometry3d T_base_cam_start = Eigen::Isometry3d::Identity();  ///< at t_start_ns
  Eigen::Vector3d velocity_base_mm_s = Eigen::Vector3d::Zero();  ///< forward, at the (mean) speed
  SweepKind sweep = SweepKind::kStraight;
  double sweep_length_mm = 0.0;  ///< one leg, from the start pose along velocity_base_mm_s
  std::int64_t t_start_ns = 0;           ///< camera clock
  std::vector<std::int64_t> frame_t_ns;  ///< exposure mid-times, camera clock
  std::vector<std::int64_t> robot_t_ns;  ///< robot clock

  /// The true flange pose at camera-clock time t (sweepTravelMm along the velocity's direction).
  Eigen::Isometry3d trueTBaseEnd(std::int64_t t_cam_ns, const Scenario& s) const;
};

/// Plans the sweep over `scene` (sim/scan_scene.hpp; default: the prism alone on the platform);
/// `max_frames` > 0 keeps only that many frames (centred on the sweep); `sweep`: how the sensor
/// travels over it.
ScanPlan planScan(const Scenario& scenario, const ScanSpec& spec, std::uint64_t seed,
                  int max_frames = 0, const ScanScene& scene = {},
                  SweepKind sweep = SweepKind::kStraight);

/// One drawn stripe sample (for tests): its pixel and the surface point (camera frame, mm).
struct StripeSample {
  double u = 0.0, v = 0.0;
  Eigen::Vector3d p_cam_mm = Eigen::Vector3d::Zero();
  SurfaceMaterial material = SurfaceMaterial::kHousing;
  bool per_column = true;  ///< a vertical profile in column round(u); else horizontal in row
};

/// Renders laser scan frames of a scene (object mesh + platform) through the full camera model.
class ScanRenderer {
 public:
  ScanRenderer(const Scenario& scenario, const ScanSpec& spec, Mesh object,
               const Eigen::Isometry3d& T_base_object, const Eigen::Isometry3d& T_base_platform);
  /// A whole scene in the base frame (SceneLayout::mesh); `line_length_mm` > 0 lights only the
  /// points within half of it from the camera's axis (camera |x|).
  ScanRenderer(const Scenario& scenario, const ScanSpec& spec, Mesh scene_base,
               double line_length_mm);

  /// Renders the frame seen from T_base_cam into `out` (resized once); `seed` drives noise,
  /// speckle and spurious peaks. `drawn` (optional) receives the stripe samples drawn.
  void render(const Eigen::Isometry3d& T_base_cam, std::uint64_t seed, GrayImage& out,
              std::vector<StripeSample>* drawn = nullptr) const;

 private:
  Scenario scenario_;
  ScanSpec spec_;
  Mesh scene_;  ///< object in the base frame, plus the platform square (2 faces)
  double line_half_length_mm_ = 0.0;  ///< 0: unlimited
};

struct ScanOptions {
  std::filesystem::path directory;
  std::uint64_t seed = 1;
  bool png = false;    ///< frames/NNNNNN.png instead of frames.raw
  int max_frames = 0;  ///< 0: the whole sweep
  ScanScene scene;     ///< what is swept (default: the prism alone on the platform)
  SweepKind sweep = SweepKind::kStraight;
  /// false: sequence.yaml's robot_clock_offset_ns is 0 while robot.csv's stamps follow the true
  /// offset spec.robot_clock_offset_ns (a recording whose clock offset is unknown: a reader that
  /// takes the 0 places every robot sample wrong by the true offset); truth.yaml keeps the truth.
  bool offset_known = true;
  std::function<void(long done, long total)> progress;
};

struct ScanSummary {
  bool valid = false;
  std::string reason;
  int frames = 0;
  int robot_samples = 0;
  double median_render_ms = 0.0;
};

/// Writes the scan recording (calib/scan_recording.hpp) and truth.yaml: the sensor model keys,
/// T_base_object, T_base_platform, platform_angle_deg, the scene, the sweep, the true and the
/// recorded clock offsets, and per frame and per robot sample the true T_base_end.
ScanSummary generateScanRecording(const Scenario& scenario, const ScanSpec& spec,
                                  const ScanOptions& options);

}  // namespace lscan::sim
