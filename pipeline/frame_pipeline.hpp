#pragma once
/// Frames -> point cloud in the robot base frame. Per frame (eq. 2 of the paper):
///   T_base_end(t) from the robot stream (never extrapolated; frames outside its span or in a gap
///   are rejected and counted), extractStripe -> filterProfile -> triangulateProfileToBase (one
///   RayTable built per sensor model; p_base = T_base_end(t) * T_end_cam * p_cam as each point is
///   made, with the records the cloud stores beside it; its SIMD level is the extractor's `simd`),
/// and the points are appended to the cloud in frame order (bulk copies).
/// A fixed sensor (SensorModel::mount == kEyeToHand) over a part the robot carries: the robot
/// stream is the flange holding the part, and the cloud is in that flange frame,
/// p_end = T_base_end(t)^-1 * T_base_cam * p_cam (docs/conventions.md).
///
/// Two executions of the same per-frame functions: kSerial (a plain loop, the reference) and kTbb
/// (a pipeline with a serial in-order input, a parallel middle and a serial in-order output; at
/// most max_frames_in_flight frames in flight). Their clouds are bit-identical. Every frame in
/// flight owns one slot of a pool sized once per run (image copy, profile, points, extractor), so
/// the hot path does not allocate (the cloud grows amortised unless the source knows its size).
/// This file pair is the only place that knows about threads.

#include <array>
#include <cstdint>
#include <functional>
#include <memory>

#include "calib/scan_recording.hpp"
#include "calib/sensor_model.hpp"
#include "calib/triangulation.hpp"
#include "pipeline/point_cloud.hpp"
#include "pipeline/pose_interpolation.hpp"
#include "pipeline/profile_filter.hpp"
#include "pipeline/stripe_extractor.hpp"

namespace lscan::pipeline {

/// One camera frame on the camera clock (exposure mid-time).
struct Frame {
  ImageView image;
  std::int64_t t_ns = 0;
  std::uint32_t index = 0;  ///< position in the recording; stored with every point
  /// steady_clock time (ns) at which the frame became available, where latency starts; 0: the
  /// source does not know, and the pipeline takes the moment next() returned.
  std::int64_t available_ns = 0;
};

/// steady_clock now in ns, the clock of Frame::available_ns and of every latency.
std::int64_t steadyNowNs();

/// Width and height of a source's frames; {0, 0} when not known in advance.
struct FrameSize {
  int width = 0;
  int height = 0;
};

/// Where frames come from. next() is called from one thread at a time, in order.
class FrameSource {
 public:
  virtual ~FrameSource() = default;
  /// Fills `frame` and returns true, or returns false at the end.
  virtual bool next(Frame& frame) = 0;
  /// Whether a frame's image stays valid after later next() calls (until the source dies). When
  /// false the pipeline copies each image into the frame's slot.
  virtual bool stableViews() const = 0;
  /// Total number of frames when known, else -1 (used to size buffers and for progress).
  virtual long sizeHint() const { return -1; }
  /// The size of every frame when known before the first next(), so that the pipeline allocates
  /// its image copies up front (not while the first frames wait); {0, 0} when not known.
  virtual FrameSize frameSizeHint() const { return {}; }
};

/// The frames of a scan recording, in order (frames.raw memory-mapped: stable views; PNG frames
/// decoded one at a time: not stable). The recording must outlive the source.
class RecordingSource : public FrameSource {
 public:
  explicit RecordingSource(const calib::ScanRecording& recording);
  /// Reads through `reader` (made from `recording`; it must outlive the source), so that several
  /// runs share one memory map (benchmarks: the pages are mapped once).
  RecordingSource(const calib::ScanRecording& recording, calib::FrameReader& reader);
  bool next(Frame& frame) override;
  bool stableViews() const override;
  long sizeHint() const override;
  FrameSize frameSizeHint() const override;

 private:
  const calib::ScanRecording* recording_;
  std::unique_ptr<calib::FrameReader> own_reader_;
  calib::FrameReader* reader_;
  int next_ = 0;
};

/// What a live source does when its buffer is full because the pipeline is slower than the camera.
enum class OverflowPolicy : std::uint8_t {
  kBlock,       ///< the producer waits (no frame lost; the camera's timing slips)
  kDropOldest,  ///< the oldest waiting frame is dropped and counted
};

struct LiveSourceOptions {
  double rate_hz = 100.0;  ///< frames per second the producer aims at (<= 0: as fast as it can)
  int buffer_frames = 8;   ///< frames waiting for the pipeline at most (>= 1)
  OverflowPolicy overflow = OverflowPolicy::kBlock;
};

/// Fills `image` (already sized) with frame `index` and sets its camera-clock time; false ends the
/// stream. Called on the producer thread; must not throw.
using CaptureFunction =
    std::function<bool(std::uint32_t index, GrayImage& image, std::int64_t& t_ns)>;

/// A camera-like source: a producer thread captures frames at a fixed rate into a ring of
/// buffer_frames + 2 images (allocated once). The stream starts at the first next() call, as a
/// camera's acquisition starts when its consumer is ready: what the consumer allocates before it
/// delays no frame. A frame's view stays valid until the next next() call. The destructor stops
/// the producer and joins it.
class LiveSource : public FrameSource {
 public:
  LiveSource(int width, int height, CaptureFunction capture, const LiveSourceOptions& options = {});
  ~LiveSource() override;
  LiveSource(const LiveSource&) = delete;
  LiveSource& operator=(const LiveSource&) = delete;

  bool next(Frame& frame) override;
  bool stableViews() const override { return false; }
  FrameSize frameSizeHint() const override;
  /// Frames dropped so far (kDropOldest) and captured so far.
  long dropped() const;
  long captured() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

enum class Execution : std::uint8_t { kSerial, kTbb };

/// How runFrames() (and FramePipeline) run frames: threads, frames in flight.
struct FrameLoopOptions {
  Execution execution = Execution::kTbb;
  int threads = 0;               ///< kTbb: worker threads of a task arena; 0: the current arena
  int max_frames_in_flight = 0;  ///< kTbb: tokens; 0: 2 x threads (at least 2)
};

/// Threads and frames in flight a loop with these options uses (kSerial: 1 and 1).
struct FrameLoopPlan {
  int threads = 1;
  int tokens = 1;
};
FrameLoopPlan planFrameLoop(const FrameLoopOptions& options);

/// Where per-frame latency goes, p50 and p99 of each part (ns): fetch = available -> the frame read
/// and its image copied (waiting for the source, waking the reading thread); queue = fetched ->
/// its work starts (waiting for a thread); work; output = work done -> `done` returned (waiting
/// for earlier frames to leave in order, and `done` itself).
struct LatencyParts {
  std::int64_t fetch_p50_ns = 0, fetch_p99_ns = 0;
  std::int64_t queue_p50_ns = 0, queue_p99_ns = 0;
  std::int64_t work_p50_ns = 0, work_p99_ns = 0;
  std::int64_t output_p50_ns = 0, output_p99_ns = 0;
};

/// Wall time and per-frame latency (Frame::available_ns -> the frame's `done` returned).
struct FrameLoopStats {
  long frames = 0;
  std::int64_t wall_ns = 0;
  std::int64_t latency_p50_ns = 0;
  std::int64_t latency_p99_ns = 0;
  std::int64_t latency_max_ns = 0;
  LatencyParts parts;
  int threads = 1;
  int tokens = 1;
  double framesPerSecond() const { return wall_ns > 0 ? frames * 1e9 / wall_ns : 0.0; }
};

/// Per-frame work: called concurrently for different frames. `slot` in [0, plan.tokens) belongs to
/// this frame alone while it is in flight (index per-slot scratch with it).
using FrameWork = std::function<void(const Frame& frame, int slot)>;
/// Called serially, in frame order, after the frame's work.
using FrameDone = std::function<void(const Frame& frame, int slot)>;

/// The frame loop of FramePipeline with caller-supplied work, for benchmark variants measured the
/// same way (same source handling, image copies, threads, tokens and latency): kSerial is a plain
/// loop; kTbb a serial in-order input, a parallel middle and a serial in-order output.
FrameLoopStats runFrames(FrameSource& source, const FrameLoopOptions& options,
                         const FrameWork& work, const FrameDone& done = {});

struct FramePipelineOptions {
  StripeExtractorOptions extractor;
  ProfileFilterOptions filter;
  calib::TriangulationOptions triangulation;
  PoseInterpolationOptions pose;
  Execution execution = Execution::kTbb;
  int threads = 0;               ///< kTbb: worker threads of a task arena; 0: the current arena
  int max_frames_in_flight = 0;  ///< kTbb: tokens; 0: 2 x threads (at least 2)
};

/// Sums over all frames, in ns of thread time (they add up to more than wall time in parallel).
struct StageTimes {
  std::int64_t source_ns = 0;       ///< FrameSource::next and the image copy when needed
  std::int64_t pose_ns = 0;         ///< trajectory query
  std::int64_t extract_ns = 0;      ///< StripeExtractor::extract
  std::int64_t filter_ns = 0;       ///< filterProfile
  /// triangulateProfileToBase: triangulation, the per-point move to the base frame (fused into the
  /// triangulation loop) and the cloud records of each point (line, intensity, width)
  std::int64_t triangulate_ns = 0;
  std::int64_t transform_ns = 0;  ///< T_base_cam = T_base_end * T_end_cam only (once per frame)
  std::int64_t append_ns = 0;     ///< bulk copies of the prepared records into the cloud
};

struct FramePipelineStats {
  long frames = 0;       ///< frames read from the source
  long frames_used = 0;  ///< frames with a pose (their points are in the cloud)
  /// Frames without a pose, by PoseQueryStatus ([kOk] stays 0).
  std::array<long, kPoseQueryStatusCount> frames_rejected{};
  // Points of the used frames (slot 0 of every line): extraction, filter, triangulation.
  long lines = 0;          ///< image lines looked at
  long no_peak = 0;        ///< lines without a peak above the extractor's threshold
  long refine_failed = 0;  ///< lines whose sub-pixel step failed
  long extracted = 0;      ///< valid points after extraction
  long low_intensity = 0;  ///< removed by the filter's intensity gate (all slots)
  long saturated = 0;      ///< removed for saturation (all slots)
  long bad_width = 0;      ///< removed by the width gate (all slots)
  long discontinuous = 0;  ///< removed by the continuity test
  long rescued = 0;        ///< replaced by a continuous candidate (not a loss)
  long isolated = 0;       ///< removed as short segments
  long outside_table = 0;  ///< pixel outside the ray table
  /// Triangulation verdicts by calib::TriangulationStatus; [kOk] = points kept.
  std::array<long, calib::kTriangulationStatusCount> triangulation{};
  long points = 0;  ///< points appended to the cloud
  StageTimes times;
  std::int64_t wall_ns = 0;         ///< whole run
  std::int64_t latency_p50_ns = 0;  ///< frame handed to the pipeline -> its points appended
  std::int64_t latency_p99_ns = 0;
  std::int64_t latency_max_ns = 0;
  LatencyParts latency_parts;
  int threads = 1;  ///< threads the run could use
  int tokens = 1;   ///< frames in flight at most

  long framesRejected() const;
  double framesPerSecond() const { return wall_ns > 0 ? frames * 1e9 / wall_ns : 0.0; }
};

/// Called from one thread at a time after each frame is appended, with the frames done so far.
using FrameProgress = std::function<void(long frames_done)>;

class FramePipeline {
 public:
  /// Builds the ray table of the model's camera. Frames must have the camera's size.
  FramePipeline(const calib::SensorModel& model, const FramePipelineOptions& options = {});
  ~FramePipeline();
  FramePipeline(const FramePipeline&) = delete;
  FramePipeline& operator=(const FramePipeline&) = delete;

  /// Runs every frame of `source` and appends its points to `cloud` (not cleared) in frame order.
  FramePipelineStats run(FrameSource& source, const RobotTrajectory& trajectory, PointCloud& cloud,
                         const FrameProgress& progress = {}) const;

  const FramePipelineOptions& options() const { return options_; }

  struct Slot;  ///< one frame in flight (defined in the .cpp)

 private:
  void process(Slot& slot) const;

  calib::SensorModel model_;
  FramePipelineOptions options_;
  std::unique_ptr<const calib::RayTable> rays_;
};

}  // namespace lscan::pipeline
