#include "apps/line/line_runner.hpp"

#include <tbb/task_arena.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstring>
#include <future>
#include <limits>
#include <map>
#include <optional>
#include <stdexcept>
#include <vector>

#include "apps/cli_common.hpp"
#include "apps/line/part_swept_detector.hpp"
#include "apps/line/scan_signal.hpp"
#include "apps/pose_uncertainty.hpp"
#include "calib/plane_fit.hpp"
#include "calib/pose.hpp"
#include "pipeline/point_cloud.hpp"
#include "pipeline/pose_interpolation.hpp"

namespace lscan::apps {
namespace {

std::int64_t steadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

void appendNumber(std::string& out, double x, const char* format = "%.6f") {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, x);
  out += buf;
}

/// The frames of one chunk, held in images owned by the line (stable views).
class ChunkSource : public pipeline::FrameSource {
 public:
  ChunkSource(const std::vector<GrayImage>& images, const std::vector<std::int64_t>& t_ns,
              const std::vector<std::uint32_t>& index, int count)
      : images_(images), t_ns_(t_ns), index_(index), count_(count) {}
  bool next(pipeline::Frame& frame) override {
    if (next_ >= count_) return false;
    const auto i = static_cast<std::size_t>(next_++);
    frame.image = images_[i].view();
    frame.t_ns = t_ns_[i];
    frame.index = index_[i];
    return true;
  }
  bool stableViews() const override { return true; }
  // No size hint: the part's cloud then grows geometrically (and keeps its capacity across
  // parts) instead of being re-reserved for every chunk.

 private:
  const std::vector<GrayImage>& images_;
  const std::vector<std::int64_t>& t_ns_;
  const std::vector<std::uint32_t>& index_;
  int count_;
  int next_ = 0;
};

/// Nearest-rank percentile of a copy of the values.
double percentileMs(std::vector<double> values, double p) {
  if (values.empty()) return 0.0;
  std::sort(values.begin(), values.end());
  const auto rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(values.size())));
  return values[std::clamp<std::size_t>(rank, 1, values.size()) - 1];
}

/// Latencies of the most recent parts (a ring, bounded memory).
class LatencyWindow {
 public:
  explicit LatencyWindow(std::size_t capacity) : capacity_(capacity) { values_.reserve(capacity); }
  void add(double ms) {
    if (values_.size() < capacity_) {
      values_.push_back(ms);
    } else {
      values_[next_] = ms;
    }
    next_ = (next_ + 1) % capacity_;
    max_ = std::max(max_, ms);
  }
  double percentile(double p) const { return percentileMs(values_, p); }
  double max() const { return max_; }

 private:
  std::size_t capacity_;
  std::vector<double> values_;
  std::size_t next_ = 0;
  double max_ = 0.0;
};

/// Sweeps whose frame counts decide when the early registration of the next sweep starts.
constexpr std::size_t kRecentSweeps = 9;

/// Crop tests of the cloud so far in the first sweep (each on the whole cloud, on the line's
/// thread), at most: the chunks after the part until the support reaches past it by the crop's
/// margin are a few; more means the crop will not accept this sweep's support anyway.
constexpr int kMaxFirstSweepCropTests = 8;

/// A registered part between its pose and the outputs: its cloud and what its covariance needs.
struct CompletingPart {
  PartReport report;
  pipeline::PointCloud cloud;
  calib::SensorModel model;
  std::map<std::string, double> sigmas;
  std::uint32_t first_frame = 0;  ///< the sweep's first frame index
  std::vector<std::uint32_t> frame;  ///< per point, from first_frame
  std::vector<Eigen::Isometry3d> T_base_end;
  std::vector<std::int64_t> frame_t_ns;
};

/// The part being swept.
struct PartInProgress {
  bool active = false;
  PartReport report;
  std::int64_t last_frame_arrival_ns = 0;  ///< steady clock
};

}  // namespace

std::string partReportJson(const PartReport& r) {
  std::string s = "{\"part\": " + std::to_string(r.part);
  s += ", \"t_first_ns\": " + std::to_string(r.t_first_ns);
  s += ", \"t_last_ns\": " + std::to_string(r.t_last_ns);
  s += ", \"frames\": " + std::to_string(r.frames);
  s += ", \"frames_without_pose\": " + std::to_string(r.frames_without_pose);
  s += ", \"points\": " + std::to_string(r.points);
  s += ", \"object_points\": " + std::to_string(r.pose.points_used);
  s += std::string(", \"sweep_complete\": ") + (r.sweep_complete ? "true" : "false");
  s += std::string(", \"status\": \"") + (r.pose.registered ? "ok" : "not_registered") + "\"";
  s += ", \"reason\": \"" + jsonEscape(r.pose.reason) + "\"";
  if (r.pose.registered) {
    const Eigen::Matrix4d M = r.pose.T_base_object.matrix();
    s += ", \"T_base_object\": [";
    for (int i = 0; i < 4; ++i) {
      s += i ? ", [" : "[";
      for (int j = 0; j < 4; ++j) {
        if (j) s += ", ";
        appendNumber(s, M(i, j), "%.9g");
      }
      s += "]";
    }
    s += "]";
    const Eigen::Vector3d t = r.pose.T_base_object.translation();
    s += ", \"translation_mm\": [";
    for (int i = 0; i < 3; ++i) {
      if (i) s += ", ";
      appendNumber(s, t[i], "%.4f");
    }
    const Eigen::Vector3d e = eulerZyxFromRotation(r.pose.T_base_object.linear());
    s += "], \"euler_zyx_deg\": {\"rx\": ";
    appendNumber(s, radToDeg(e.x()), "%.5f");
    s += ", \"ry\": ";
    appendNumber(s, radToDeg(e.y()), "%.5f");
    s += ", \"rz\": ";
    appendNumber(s, radToDeg(e.z()), "%.5f");
    s += "}";
  } else {
    s += ", \"T_base_object\": null, \"translation_mm\": null, \"euler_zyx_deg\": null";
  }
  s += ", \"fitness\": ";
  appendNumber(s, r.pose.icp.fitness, "%.4f");
  s += ", \"rmse_mm\": ";
  appendNumber(s, r.pose.icp.inlier_rmse_mm, "%.4f");
  s += ", \"registration\": \"" + r.registration + "\"";
  s += ", \"latency_ms\": ";
  appendNumber(s, r.latency_ms, "%.2f");
  s += ", \"timing_ms\": {\"early_wait\": ";
  appendNumber(s, r.early_wait_ms, "%.2f");
  s += ", \"crop\": ";
  appendNumber(s, static_cast<double>(r.pose.crop_ns) * 1e-6, "%.2f");
  s += ", \"global\": ";
  appendNumber(s, static_cast<double>(r.pose.global_ns) * 1e-6, "%.2f");
  s += ", \"icp\": ";
  appendNumber(s, static_cast<double>(r.pose.icp_ns) * 1e-6, "%.2f");
  s += "}, \"early_frames\": " + std::to_string(r.early_frames);
  s += ", \"early_global_ms\": ";
  appendNumber(s, r.early_global_ms, "%.2f");
  if (r.covariance) {
    s += ", \"covariance_ms\": ";
    appendNumber(s, r.covariance_ms, "%.2f");
    if (r.covariance->valid) {
      s += ", " + covarianceJsonMembers(*r.covariance);
    } else {
      s += ", \"covariance\": null, \"sigma\": null, \"covariance_reason\": \"" +
           jsonEscape(r.covariance->reason) + "\"";
    }
  }
  s += "}";
  return s;
}

LineRunSummary runLine(CellSource& source, const calib::SensorModel& model,
                       const PoseMeasurer& measurer, const LineRunOptions& options) {
  const int chunk = options.line.chunk_frames;
  const calib::CameraModel& camera = model.camera;
  // Rebuilt when a sensor model arrives between parts (LineRunOptions::before_part).
  std::optional<pipeline::FramePipeline> frame_pipeline;
  frame_pipeline.emplace(model, options.pipeline);
  ScanSignal signal(source.robotClockOffsetNs());
  // Buffers allocated once.
  std::vector<GrayImage> chunk_images(static_cast<std::size_t>(chunk),
                                      GrayImage(camera.width, camera.height));
  std::vector<std::int64_t> chunk_t(static_cast<std::size_t>(chunk));
  std::vector<std::uint32_t> chunk_index(static_cast<std::size_t>(chunk));
  int chunk_count = 0;
  std::vector<calib::RobotSample> part_samples;
  part_samples.reserve(4096);
  pipeline::PointCloud cloud;
  LatencyWindow latencies(1000);
  // Early registration: the frame counts of recent sweeps fix when the snapshot is taken.
  const double early_share = options.line.early_registration_share;
  std::vector<long> recent_sweep_frames;
  recent_sweep_frames.reserve(kRecentSweeps);
  std::size_t next_recent = 0;
  long early_at_frames = 0;  // 0: no early registration for this part
  std::vector<Eigen::Vector3d> early_points;
  std::future<PoseMeasurement> early;
  // The measurements' buffers, kept across parts: the end of the sweep's (sized ahead during the
  // sweep, so that the pose does not wait for fresh memory) and the early registration's.
  MeasurementWorkspace end_workspace;
  MeasurementWorkspace early_workspace;
  std::optional<SupportPlaneCrop> line_support;  // the platform, as the last full sweep found it
  // The line's first sweep: no previous sweep gives its length nor the platform.
  PartSweptDetector swept(options.support);
  bool watch_first_sweep = false;
  int first_sweep_crop_tests = 0;
  // The covariance's inputs: the sensor model in use with its sigmas, and per part its frames'
  // indices and times (buffers kept across parts).
  calib::SensorModel covariance_model = model;
  std::map<std::string, double> covariance_sigmas = options.covariance.calibration_sigmas;
  std::vector<std::uint32_t> part_frame_index;
  std::vector<std::int64_t> part_frame_t;
  if (options.covariance.enabled) {
    part_frame_index.reserve(4096);
    part_frame_t.reserve(4096);
  }
  PartInProgress part;
  std::int32_t skipped_part = calib::kNoScan;  // the sweep left out (paused, or recalibrated)
  bool await_gap = false;                      // no part starts before a frame between sweeps
  LineRunSummary summary;
  // A registered part whose covariance is computed on a thread of its own while the line goes on
  // with the next sweep; that thread then hands the part to the outputs. One at a time, in part
  // order: the next part waits for it (declared last: destroyed, i.e. waited for, first).
  CompletingPart completing;
  std::future<void> completion;

  const std::int64_t start_ns = steadyNs();
  const auto interval_ns = static_cast<std::int64_t>(options.line.stats_interval_s * 1e9);
  std::int64_t next_stats_ns = start_ns + interval_ns;
  long frames_at_last_stats = 0;
  std::int64_t last_stats_ns = start_ns;

  auto startEarly = [&] {
    part.report.early_frames = part.report.frames;
    // One thread of its own: the sweep's frames keep the other cores.
    early = std::async(std::launch::async, [&measurer, &early_points, &early_workspace] {
      tbb::task_arena one_thread(1);
      return one_thread.execute([&] { return measurer.measure(early_points, early_workspace); });
    });
  };

  auto runChunk = [&] {
    if (chunk_count == 0) return;
    signal.samplesOf(part.report.part, part_samples);
    const pipeline::RobotTrajectory trajectory(part_samples, signal.robotClockOffsetNs(),
                                               options.pipeline.pose);
    ChunkSource chunk_source(chunk_images, chunk_t, chunk_index, chunk_count);
    const std::size_t chunk_first_point = cloud.size();
    const pipeline::FramePipelineStats stats = frame_pipeline->run(chunk_source, trajectory, cloud);
    part.report.frames_without_pose += stats.framesRejected();
    chunk_count = 0;
    // Room for a quarter more than the cloud so far, or twice the cloud: at the sweep's end the
    // measurement's buffers are mapped already (this grows them during the line's first sweeps).
    if (end_workspace.points.capacity() < cloud.size() + cloud.size() / 4) {
      end_workspace.reserve(2 * cloud.size());
    }
    if (early_at_frames > 0 && line_support && !early.valid() &&
        part.report.frames >= early_at_frames && !cloud.empty()) {
      // The cloud so far, above the line's platform.
      early_points.clear();
      for (const Eigen::Vector3d& p : cloud.points_base_mm) {
        if (line_support->normal_base.dot(p) - line_support->offset_mm >=
            options.support.keep_above_mm) {
          early_points.push_back(p);
        }
      }
      startEarly();
    }
    if (watch_first_sweep && !early.valid() && first_sweep_crop_tests < kMaxFirstSweepCropTests) {
      const std::span<const Eigen::Vector3d> added =
          std::span<const Eigen::Vector3d>(cloud.points_base_mm).subspan(chunk_first_point);
      if (swept.addChunk(added, defaultViewpointBaseMm(added))) {
        // The part is behind the stripe: the cloud so far above its support, if the crop's own
        // test accepts the support (the most points, reaching past the part on every side).
        ++first_sweep_crop_tests;
        early_points.clear();
        for (const Eigen::Vector3d& p : cloud.points_base_mm) {
          if (p.allFinite()) early_points.push_back(p);
        }
        SupportPlaneOptions all_sides = options.support;
        all_sides.min_sides = 4;  // the part is behind the stripe once the support is past it
        const SupportPlaneCrop crop = cropSupportPlane(
            early_points, defaultViewpointBaseMm(early_points), all_sides, end_workspace);
        if (crop.found) startEarly();
      }
    }
  };

  // The finished part to the outputs: its cloud kept, then on_part_cloud and on_part.
  auto hand = [&options](PartReport& r, const pipeline::PointCloud& part_cloud) {
    if (options.keep_cloud) r.cloud_path = options.keep_cloud(r, part_cloud);
    if (options.on_part_cloud) options.on_part_cloud(r, part_cloud);
    if (options.on_part) options.on_part(r);
  };
  // Waits for the part before (rethrows what its completion threw: a full part log).
  auto awaitCompletion = [&] {
    if (completion.valid()) completion.get();
  };
  // The registered part `r` (its cloud in `cloud`) to the completion thread: the per-frame inputs
  // of its covariance are taken here (the robot stream is the line's), the covariance and the
  // hand-over there. The line's cloud gets the buffers of the part before.
  auto startCompletion = [&](PartReport& r) {
    awaitCompletion();
    CompletingPart& c = completing;
    c.report = std::move(r);
    std::swap(c.cloud, cloud);
    c.model = covariance_model;
    c.sigmas = covariance_sigmas;
    signal.samplesOf(c.report.part, part_samples);
    const pipeline::RobotTrajectory trajectory(part_samples, signal.robotClockOffsetNs(),
                                               options.pipeline.pose);
    // Frame indices of the sweep, from its first: the covariance's per-frame arrays.
    c.first_frame = std::numeric_limits<std::uint32_t>::max();
    std::uint32_t last = 0;
    for (const std::uint32_t i : part_frame_index) {
      c.first_frame = std::min(c.first_frame, i);
      last = std::max(last, i);
    }
    const std::size_t span = part_frame_index.empty() ? 0 : last - c.first_frame + 1;
    c.T_base_end.assign(span, Eigen::Isometry3d::Identity());
    c.frame_t_ns.assign(span, 0);
    for (std::size_t k = 0; k < part_frame_index.size(); ++k) {
      const std::size_t f = part_frame_index[k] - c.first_frame;
      c.frame_t_ns[f] = part_frame_t[k];
      const pipeline::InterpolatedPose pose = trajectory.at(part_frame_t[k]);
      if (pose.status == pipeline::PoseQueryStatus::kOk) c.T_base_end[f] = pose.T_base_end;
    }
    completion = std::async(std::launch::async, [&c, &options, &measurer, hand] {
      PartReport& rc = c.report;
      const std::int64_t covariance_start_ns = steadyNs();
      try {
        c.frame.resize(c.cloud.size());
        for (std::size_t i = 0; i < c.cloud.size(); ++i)
          c.frame[i] = c.cloud.frame[i] - c.first_frame;
        PoseUncertaintyInput u;
        u.points_base_mm = c.cloud.points_base_mm;
        u.frame = c.frame;
        u.line = c.cloud.line;
        u.T_base_end_by_frame = c.T_base_end;
        u.frame_t_ns = c.frame_t_ns;
        u.viewpoint_base_mm = defaultViewpointBaseMm(c.cloud.points_base_mm);
        u.sensor = &c.model;
        u.sigmas = c.sigmas;
        u.robot = options.covariance.robot;
        rc.covariance =
            measurementCovariance(measurer, options.covariance.measurement, rc.pose, u);
      } catch (const std::exception& e) {
        rc.covariance = registration::PoseCovariance{};
        rc.covariance->reason = std::string("the covariance failed: ") + e.what();
      }
      rc.pose_steady_ns = steadyNs();
      rc.covariance_ms = static_cast<double>(rc.pose_steady_ns - covariance_start_ns) * 1e-6;
      hand(rc, c.cloud);
      c.cloud.clear();
    });
  };

  auto finishPart = [&] {
    runChunk();
    PartReport& r = part.report;
    r.points = static_cast<long>(cloud.size());
    // The sweep's data is complete when both the robot's end signal and its last frame are in.
    const std::int64_t signal_ns = signal.endArrivalNs(r.part);
    r.sweep_complete = signal_ns >= 0;
    const std::int64_t end_ns = std::max(signal_ns, part.last_frame_arrival_ns);
    std::optional<PoseMeasurement> early_pose;
    // The support plane the line learned from its last full sweep (none yet: found per sweep).
    const SupportPlaneCrop* known = line_support ? &*line_support : nullptr;
    if (early.valid()) {
      const std::int64_t wait_ns = steadyNs();
      early_pose = early.get();  // rethrows what the background measurement threw
      r.early_wait_ms = static_cast<double>(steadyNs() - wait_ns) * 1e-6;
      r.early_global_ms = static_cast<double>(early_pose->global_ns) * 1e-6;
    }
    if (cloud.empty()) {
      r.pose = PoseMeasurement{};
      r.pose.reason = "the sweep gave no points";
    } else if (early_pose && early_pose->registered) {
      r.pose = measurer.measure(cloud.points_base_mm, end_workspace, {}, early_pose->T_base_object,
                                known);
      r.registration = "early";
      if (!r.pose.registered) {
        r.pose = measurer.measure(cloud.points_base_mm, end_workspace, {}, {}, known);
        r.registration = "global_after_early";
      }
    } else {
      r.pose = measurer.measure(cloud.points_base_mm, end_workspace, {}, {}, known);
    }
    if (r.pose.support.found && r.sweep_complete) line_support = r.pose.support;
    if (recent_sweep_frames.size() < kRecentSweeps) {
      recent_sweep_frames.push_back(r.frames);
    } else {
      recent_sweep_frames[next_recent] = r.frames;
    }
    next_recent = (next_recent + 1) % kRecentSweeps;
    const std::int64_t done_ns = steadyNs();
    r.latency_ms = static_cast<double>(done_ns - end_ns) * 1e-6;
    r.pose_steady_ns = done_ns;
    ++summary.parts;
    if (r.pose.registered) ++summary.parts_ok;
    latencies.add(r.latency_ms);
    if (options.covariance.enabled && r.pose.registered) {
      startCompletion(r);
    } else {
      awaitCompletion();  // the parts reach the outputs in their order
      hand(r, cloud);
    }
    part.active = false;
    cloud.clear();
  };

  auto printStats = [&](std::int64_t now) {
    if (options.quiet) return;
    const double dt = static_cast<double>(now - last_stats_ns) * 1e-9;
    std::fprintf(stderr,
                 "lscan run: %.0f s: %.1f frames/s, %ld dropped, %ld parts (%ld ok, %ld not "
                 "registered), latency p50 %.1f ms, p99 %.1f ms\n",
                 static_cast<double>(now - start_ns) * 1e-9,
                 dt > 0 ? static_cast<double>(summary.frames - frames_at_last_stats) / dt : 0.0,
                 source.framesDropped(), summary.parts, summary.parts_ok,
                 summary.parts - summary.parts_ok, latencies.percentile(0.5),
                 latencies.percentile(0.99));
    frames_at_last_stats = summary.frames;
    last_stats_ns = now;
  };

  summary.stopped_by = "end of stream";
  pipeline::FrameSource& frames = source.frames();
  pipeline::Frame frame;
  bool stopping = false;
  bool stop_noted = false;
  while (frames.next(frame)) {
    const std::int64_t arrival_ns = steadyNs();
    ++summary.frames;
    if (options.on_frame) options.on_frame(frame);
    // The robot stream up to this frame decides which scan it belongs to.
    while (!signal.covers(frame.t_ns)) {
      ArrivedRobotSample s;
      if (!source.nextRobotSample(s)) {
        signal.end();
        break;
      }
      signal.add(s.sample, s.arrival_ns);
      if (options.recorder) options.recorder->addRobotSample(s.sample);
    }
    const std::int32_t id = signal.scanAt(frame.t_ns);
    if (part.active && id != part.report.part) finishPart();  // the sweep has ended

    const std::int64_t now = steadyNs();
    if (!stopping && options.stop_requested && options.stop_requested->load()) {
      stopping = true;
      summary.stopped_by = "signal";
    }
    if (!stopping && options.duration_s > 0 &&
        static_cast<double>(now - start_ns) * 1e-9 >= options.duration_s) {
      stopping = true;
      summary.stopped_by = "duration";
    }
    if (stopping && !stop_noted && !options.quiet) {
      if (part.active) {
        std::fprintf(stderr, "lscan run: stop requested (%s): finishing part %d\n",
                     summary.stopped_by.c_str(), part.report.part);
      } else {
        std::fprintf(stderr, "lscan run: stop requested (%s): no part in progress\n",
                     summary.stopped_by.c_str());
      }
      stop_noted = true;
    }
    if (stopping && !part.active) break;

    if (id == calib::kNoScan) await_gap = false;
    if (id != calib::kNoScan && !part.active && !stopping && id != skipped_part && !await_gap &&
        options.before_part) {
      PartDecision decision = options.before_part(id);
      if (decision.model) {
        if (decision.model->camera.width != camera.width ||
            decision.model->camera.height != camera.height) {
          throw std::runtime_error("a new sensor model with another camera size cannot scan");
        }
        frame_pipeline.emplace(*decision.model, options.pipeline);
        covariance_model = *decision.model;
        covariance_sigmas = decision.model_sigmas;
      }
      // A sweep the line did not begin at its first frame is left out whole. A new model came
      // from work between parts (an on-site calibration) that took its time: the frames queued
      // meanwhile may be of later sweeps, whose starts were dropped, so the line waits for the
      // next gap between sweeps.
      if (!decision.scan || decision.model) skipped_part = id;
      if (decision.model) await_gap = true;
    }
    if (id != calib::kNoScan && !part.active && !stopping && id != skipped_part && !await_gap) {
      part.active = true;
      part.report = PartReport{};
      part.report.part = id;
      part.report.t_first_ns = frame.t_ns;
      part_frame_index.clear();
      part_frame_t.clear();
      early_at_frames = 0;
      watch_first_sweep = early_share > 0.0 && options.line.early_registration_first_sweep &&
                          options.support.enabled && recent_sweep_frames.empty();
      swept.reset();
      first_sweep_crop_tests = 0;
      if (early_share > 0.0 && !recent_sweep_frames.empty()) {
        std::vector<long> sorted = recent_sweep_frames;  // once per part, a few entries
        std::nth_element(sorted.begin(), sorted.begin() + static_cast<long>(sorted.size() / 2),
                         sorted.end());
        const long typical = sorted[sorted.size() / 2];
        early_at_frames = std::max(1L, static_cast<long>(std::ceil(early_share * typical)));
      }
    }
    if (part.active) {
      const auto slot = static_cast<std::size_t>(chunk_count);
      GrayImage& image = chunk_images[slot];
      for (int v = 0; v < frame.image.height; ++v) {
        std::memcpy(image.row(v), frame.image.row(v), static_cast<std::size_t>(image.width));
      }
      chunk_t[slot] = frame.t_ns;
      chunk_index[slot] = frame.index;
      ++chunk_count;
      ++part.report.frames;
      part.report.t_last_ns = frame.t_ns;
      part.last_frame_arrival_ns = arrival_ns;
      if (options.covariance.enabled) {
        part_frame_index.push_back(frame.index);
        part_frame_t.push_back(frame.t_ns);
      }
      if (options.recorder) options.recorder->addFrame(frame.image, frame.t_ns);
      if (chunk_count == chunk) runChunk();
    } else {
      signal.forgetBefore(frame.t_ns - 500'000'000);  // keep half a second of robot stream
    }
    if (interval_ns > 0 && now >= next_stats_ns) {
      printStats(now);
      next_stats_ns = now + interval_ns;
    }
  }
  if (part.active) {
    // The camera stream ended during a sweep (a finite recording): the robot stream may still say
    // whether the sweep had ended.
    while (signal.endArrivalNs(part.report.part) < 0 && !signal.ended()) {
      ArrivedRobotSample s;
      if (!source.nextRobotSample(s)) {
        signal.end();
        break;
      }
      signal.add(s.sample, s.arrival_ns);
      if (options.recorder) options.recorder->addRobotSample(s.sample);
    }
    finishPart();
  }
  awaitCompletion();
  source.stop();
  source.rethrowProducerError();
  summary.frames_dropped = source.framesDropped();
  summary.seconds = static_cast<double>(steadyNs() - start_ns) * 1e-9;
  summary.latency_p50_ms = latencies.percentile(0.5);
  summary.latency_p99_ms = latencies.percentile(0.99);
  summary.latency_max_ms = latencies.max();
  printStats(steadyNs());
  return summary;
}

}  // namespace lscan::apps
