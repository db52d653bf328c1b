// `lscan bench SEQ --calib calib.yaml`: end-to-end throughput and latency of lscan's frame pipeline
// on a scan recording, in the same process, on the same frames and with the same threads as
//   (a) the memory-read bound: one pass summing every byte of each frame (pipeline::sumBytes),
//       timed at every supported instruction set in the same run; the bound is the fastest of
//       them (the machine's read speed, not one instruction set's: on Zen 4 the double-pumped
//       512-bit loads read a cold frame slower than 256-bit ones),
//   (b) a naive OpenCV implementation of the same stages (apps/bench_baseline.hpp),
// all three driven by the same frame loop (pipeline::runFrames). Medians over --repeat runs and
// the medians of the per-run ratios; then the latency of the pipeline fed by a live source at the
// camera's rate.
//
// Every timed run starts with the recording's pages mapped and resident (FrameReader::populate,
// untimed), and counts the page faults it took anyway (getrusage), so that a run that read from
// disk or faulted pages in shows it. The map uses huge pages (see calib/scan_recording.hpp): with
// 4 KiB pages of a just-written file, one sequential stream per frame pays a TLB miss and a page
// walk every 4 KiB with nothing else in flight, and the "bound" came out slower than lscan's
// 8-row blocks.
#include <sys/resource.h>
#include <time.h>

#include <CLI/CLI.hpp>

#include <algorithm>
#include <cstdio>
#include <iostream>
#include <memory>
#include <sstream>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/bench_baseline.hpp"
#include "apps/cli_common.hpp"
#include "apps/config/pipeline_config.hpp"
#include "calib/input_error.hpp"
#include "calib/scan_recording.hpp"
#include "calib/sensor_model_io.hpp"
#include "pipeline/coarse_peak.hpp"
#include "pipeline/frame_pipeline.hpp"
#include "pipeline/point_cloud.hpp"

namespace lscan::apps {
namespace {

struct BenchOptions {
  std::string sequence;
  std::string calib;
  std::string config;
  int threads = 2;
  int repeat = 5;
  double live_fps = 93.0;
  int live_frames = 465;
  bool json = false;
  bool quiet = false;
};

double processCpuSeconds() {
  timespec t{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &t);
  return static_cast<double>(t.tv_sec) + 1e-9 * static_cast<double>(t.tv_nsec);
}

// Page faults of this process so far (minor, major).
struct Faults {
  long minor = 0;
  long major = 0;
};
Faults processFaults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return {u.ru_minflt, u.ru_majflt};
}

// One timed run of one variant.
struct Run {
  double frames_per_s = 0.0;
  double points_per_s = 0.0;
  double p50_ms = 0.0;
  double p99_ms = 0.0;
  double cpu_us_per_frame = 0.0;  // process CPU time (all threads) per frame
  long frames = 0;
  long points = 0;
  double minor_faults = 0;  // during the timed run
  double major_faults = 0;
};

Run makeRun(const pipeline::FrameLoopStats& s, long points, double cpu_s, const Faults& f0) {
  const Faults f1 = processFaults();
  Run r;
  r.minor_faults = static_cast<double>(f1.minor - f0.minor);
  r.major_faults = static_cast<double>(f1.major - f0.major);
  r.frames = s.frames;
  r.points = points;
  r.frames_per_s = s.framesPerSecond();
  r.points_per_s = s.wall_ns > 0 ? points * 1e9 / static_cast<double>(s.wall_ns) : 0.0;
  r.p50_ms = s.latency_p50_ns * 1e-6;
  r.p99_ms = s.latency_p99_ns * 1e-6;
  r.cpu_us_per_frame = s.frames > 0 ? cpu_s * 1e6 / static_cast<double>(s.frames) : 0.0;
  return r;
}

double median(std::vector<double> v) {
  if (v.empty()) return 0.0;
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 == 1 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// Medians of each field over the runs of one variant.
Run medianRun(const std::vector<Run>& runs) {
  const auto field = [&runs](double Run::*f) {
    std::vector<double> v;
    for (const Run& r : runs) v.push_back(r.*f);
    return median(v);
  };
  Run m;
  m.frames_per_s = field(&Run::frames_per_s);
  m.points_per_s = field(&Run::points_per_s);
  m.p50_ms = field(&Run::p50_ms);
  m.p99_ms = field(&Run::p99_ms);
  m.cpu_us_per_frame = field(&Run::cpu_us_per_frame);
  m.minor_faults = field(&Run::minor_faults);
  m.major_faults = field(&Run::major_faults);
  m.frames = runs.empty() ? 0 : runs.front().frames;
  m.points = runs.empty() ? 0 : runs.front().points;
  return m;
}

std::string number(double x, int precision = 4) {
  std::ostringstream s;
  s.precision(precision);
  s << x;
  return s.str();
}

std::string runJson(const Run& r) {
  return "{\"frames_per_s\": " + number(r.frames_per_s, 6) +
         ", \"points_per_s\": " + number(r.points_per_s, 6) +
         ", \"latency_p50_ms\": " + number(r.p50_ms) + ", \"latency_p99_ms\": " + number(r.p99_ms) +
         ", \"cpu_us_per_frame\": " + number(r.cpu_us_per_frame) +
         ", \"minor_faults\": " + number(r.minor_faults, 8) +
         ", \"major_faults\": " + number(r.major_faults, 8) +
         ", \"frames\": " + std::to_string(r.frames) + ", \"points\": " + std::to_string(r.points) +
         "}";
}

void runBench(const BenchOptions& o) {
  const calib::LoadedSensorModel loaded = calib::readSensorModel(o.calib);
  const calib::SensorModel& model = loaded.model;
  const calib::ScanRecording recording = calib::readScanRecording(o.sequence);
  if (model.camera.width != recording.info.width || model.camera.height != recording.info.height) {
    throw InputError(o.calib, 0, "image_width",
                     "the model's camera is " + std::to_string(model.camera.width) + "x" +
                         std::to_string(model.camera.height) + " but the recording's frames are " +
                         std::to_string(recording.info.width) + "x" +
                         std::to_string(recording.info.height));
  }
  if (recording.info.frame_count == 0) {
    throw InputError(o.sequence, 0, "frame_count", "the recording has no frames");
  }
  std::ostream& text = o.json ? std::cerr : std::cout;
  const pipeline::SimdLevel simd = pipeline::detectSimdLevel();

  const PipelineConfig config = o.config.empty() ? PipelineConfig{} : readPipelineConfig(o.config);
  pipeline::FramePipelineOptions options = config.frame;
  options.execution = pipeline::Execution::kTbb;
  options.threads = o.threads;
  const pipeline::FrameLoopOptions loop{options.execution, options.threads,
                                        options.max_frames_in_flight};
  const pipeline::FrameLoopPlan plan = pipeline::planFrameLoop(loop);
  const pipeline::FramePipeline lscan_pipeline(model, options);
  const pipeline::RobotTrajectory trajectory(recording.robot, recording.info.robot_clock_offset_ns,
                                             options.pose);
  NaiveBaselineOptions naive_options;
  naive_options.blur_sigma_px = options.extractor.steger_sigma_px;
  naive_options.min_peak_intensity = options.extractor.min_peak_intensity;
  naive_options.centroid_half_window_px = options.extractor.centroid_half_window_px;
  naive_options.centroid_threshold = options.extractor.centroid_threshold;
  NaiveOpenCvPipeline naive(model, plan.tokens, naive_options);

  // One reader (one memory map) for every run, so that all variants read the same mapped pages.
  calib::FrameReader reader(recording);
  // Untimed, before every timed run: every page mapped and in the page cache ("read from page
  // cache"); the first call reads from disk what is missing.
  const auto populate = [&reader]() {
    const std::int64_t t0 = pipeline::steadyNowNs();
    reader.populate();
    return (pipeline::steadyNowNs() - t0) * 1e-9;
  };
  const double first_populate_s = populate();
  // Per-slot sums on separate cache lines; their total is checked to be the same in every run.
  struct alignas(64) Sum {
    std::uint64_t value = 0;
  };
  std::vector<Sum> sums(static_cast<std::size_t>(plan.tokens));
  std::uint64_t byte_total = 0;
  const auto memoryRun = [&](pipeline::SimdLevel level) {
    pipeline::RecordingSource source(recording, reader);
    for (Sum& s : sums) s.value = 0;
    populate();
    const Faults f0 = processFaults();
    const double c0 = processCpuSeconds();
    const pipeline::FrameLoopStats s = pipeline::runFrames(
        source, loop, [&](const pipeline::Frame& frame, int slot) {
          sums[static_cast<std::size_t>(slot)].value += pipeline::sumBytes(frame.image, level);
        });
    const Run run = makeRun(s, 0, processCpuSeconds() - c0, f0);
    std::uint64_t total = 0;
    for (const Sum& x : sums) total += x.value;
    if (byte_total != 0 && total != byte_total) {
      throw std::runtime_error("bench: the byte sum of the recording changed between runs");
    }
    byte_total = total;
    return run;
  };
  // The scan's cloud, resident before the first run (FramePipeline::run reserves frames x
  // max(width, height) points; every run then appends into the same pages).
  pipeline::PointCloud cloud;
  cloud.reserveResident(static_cast<std::size_t>(recording.info.frame_count) *
                        static_cast<std::size_t>(std::max(model.camera.width, model.camera.height)));
  pipeline::FramePipelineStats lscan_stats;
  const auto lscanRun = [&]() {
    pipeline::RecordingSource source(recording, reader);
    cloud.clear();
    populate();
    const Faults f0 = processFaults();
    const double c0 = processCpuSeconds();
    lscan_stats = lscan_pipeline.run(source, trajectory, cloud);
    pipeline::FrameLoopStats s;
    s.frames = lscan_stats.frames;
    s.wall_ns = lscan_stats.wall_ns;
    s.latency_p50_ns = lscan_stats.latency_p50_ns;
    s.latency_p99_ns = lscan_stats.latency_p99_ns;
    return makeRun(s, static_cast<long>(cloud.size()), processCpuSeconds() - c0, f0);
  };
  std::vector<Eigen::Vector3d> naive_cloud;
  naive_cloud.reserve(static_cast<std::size_t>(recording.info.frame_count) *
                      static_cast<std::size_t>(model.camera.width));
  const auto naiveRun = [&]() {
    pipeline::RecordingSource source(recording, reader);
    naive_cloud.clear();
    populate();
    const Faults f0 = processFaults();
    const double c0 = processCpuSeconds();
    const pipeline::FrameLoopStats s = pipeline::runFrames(
        source, loop,
        [&](const pipeline::Frame& frame, int slot) {
          const pipeline::InterpolatedPose pose = trajectory.at(frame.t_ns);
          if (pose.status != pipeline::PoseQueryStatus::kOk) return;
          naive.process(frame.image, pose.T_base_end, slot);
        },
        [&](const pipeline::Frame& frame, int slot) {
          if (trajectory.at(frame.t_ns).status != pipeline::PoseQueryStatus::kOk) return;
          const std::vector<Eigen::Vector3d>& p = naive.points(slot);
          naive_cloud.insert(naive_cloud.end(), p.begin(), p.end());
        });
    return makeRun(s, static_cast<long>(naive_cloud.size()), processCpuSeconds() - c0, f0);
  };

  // The memory-read pass at every supported vector level (the scalar loop is no bound).
  std::vector<pipeline::SimdLevel> read_levels;
  for (const pipeline::SimdLevel level :
       {pipeline::SimdLevel::kSse2, pipeline::SimdLevel::kAvx2, pipeline::SimdLevel::kAvx512}) {
    if (pipeline::simdLevelSupported(level)) read_levels.push_back(level);
  }
  if (read_levels.empty()) read_levels.push_back(pipeline::SimdLevel::kScalar);
  const auto levels = static_cast<long>(read_levels.size());

  const int repeat = std::max(1, o.repeat);
  const bool live = o.live_fps > 0.0 && o.live_frames > 0;
  ProgressBar bar("bench", 1 + (2L + levels) * repeat + (live ? 1 : 0), o.quiet || o.json);
  long step = 0;
  // Warm-up: one untimed pass of the bound (caches, branch predictors, TBB's threads).
  const Run warm = memoryRun(simd);
  bar.update(++step);
  // memory_by_level[i][r]: the read pass at read_levels[i] in repeat r.
  std::vector<std::vector<Run>> memory_by_level(read_levels.size());
  std::vector<Run> lscan, naive_runs;
  for (int r = 0; r < repeat; ++r) {
    for (std::size_t i = 0; i < read_levels.size(); ++i) {
      memory_by_level[i].push_back(memoryRun(read_levels[i]));
      bar.update(++step);
    }
    lscan.push_back(lscanRun());
    bar.update(++step);
    naive_runs.push_back(naiveRun());
    bar.update(++step);
  }
  // The bound is the level with the highest median frames/s; the ratios are per repeat, against
  // that level's run of the same repeat.
  std::vector<Run> level_median;
  std::size_t fastest = 0;
  for (std::size_t i = 0; i < read_levels.size(); ++i) {
    level_median.push_back(medianRun(memory_by_level[i]));
    if (level_median[i].frames_per_s > level_median[fastest].frames_per_s) fastest = i;
  }
  const pipeline::SimdLevel read_level = read_levels[fastest];
  const std::vector<Run>& memory = memory_by_level[fastest];
  std::vector<double> ratio_memory, ratio_naive;
  for (int r = 0; r < repeat; ++r) {
    const auto k = static_cast<std::size_t>(r);
    ratio_memory.push_back(lscan[k].frames_per_s / memory[k].frames_per_s);
    ratio_naive.push_back(lscan[k].frames_per_s / naive_runs[k].frames_per_s);
  }

  // Latency with a live source at the camera's rate: frames replayed from the recording.
  pipeline::FramePipelineStats live_stats;
  long live_dropped = 0;
  Faults live_faults;
  if (live) {
    const int n = std::min(o.live_frames, recording.info.frame_count);
    calib::FrameReader live_reader(recording);
    pipeline::LiveSourceOptions live_options;
    live_options.rate_hz = o.live_fps;
    // A live source does not know its length: the cloud is sized here, and its pages are made
    // resident (written once) before the producer starts, as a production consumer's buffers are
    // after its first part (`lscan run` reuses them). A first touch costs ~15 us per 4 KiB page on
    // this VM (and the cloud takes ~10 new pages per frame): left to the run, the page faults
    // were most of every frame's latency (append 128 us of a p50 of 0.40 ms). Faults during the
    // run are counted and printed.
    pipeline::PointCloud live_cloud;
    // At most one point per image line and frame (columns or rows, by the extractor's axis).
    live_cloud.reserveResident(static_cast<std::size_t>(n) *
                               static_cast<std::size_t>(
                                   std::max(model.camera.width, model.camera.height)));
    // The producer thread "captures" the recording's first frames at the camera's rate (a copy
    // into the source's ring, as a camera driver would), with their recorded time stamps.
    pipeline::LiveSource source(
        model.camera.width, model.camera.height,
        [&](std::uint32_t index, GrayImage& image, std::int64_t& t_ns) {
          if (static_cast<int>(index) >= n) return false;
          const ImageView in = live_reader.frame(static_cast<int>(index));
          for (int v = 0; v < in.height; ++v) std::copy_n(in.row(v), in.width, image.row(v));
          t_ns = recording.frame_t_ns[index];
          return true;
        },
        live_options);
    const Faults f0 = processFaults();
    live_stats = lscan_pipeline.run(source, trajectory, live_cloud);
    const Faults f1 = processFaults();
    live_faults = {f1.minor - f0.minor, f1.major - f0.major};
    live_dropped = source.dropped();
    bar.update(++step);
  }
  bar.finish();

  const Run m = medianRun(memory), l = medianRun(lscan), v = medianRun(naive_runs);
  const double r_memory = median(ratio_memory), r_naive = median(ratio_naive);
  const long frames = recording.info.frame_count;
  const double per_frame = lscan_stats.frames > 0 ? 1e-3 / lscan_stats.frames : 0.0;
  const pipeline::StageTimes& t = lscan_stats.times;
  if (o.json) {
    std::cout << "{\"sequence\": \"" << jsonEscape(o.sequence) << "\", \"frames\": " << frames
              << ", \"width\": " << recording.info.width << ", \"height\": "
              << recording.info.height << ", \"threads\": " << plan.threads
              << ", \"frames_in_flight\": " << plan.tokens << ", \"repeat\": " << repeat
              << ", \"simd\": \"" << pipeline::toString(simd) << "\""
              << ", \"warm_up_frames_per_s\": " << number(warm.frames_per_s, 6)
              << ", \"first_populate_s\": " << number(first_populate_s)
              << ", \"memory_read_simd\": \"" << pipeline::toString(read_level) << "\""
              << ", \"memory_read\": " << runJson(m) << ", \"memory_read_by_simd\": {";
    for (std::size_t i = 0; i < read_levels.size(); ++i) {
      std::cout << (i == 0 ? "" : ", ") << "\"" << pipeline::toString(read_levels[i])
                << "\": " << runJson(level_median[i]);
    }
    std::cout << "}, \"lscan\": " << runJson(l)
              << ", \"naive_opencv\": " << runJson(v)
              << ", \"ratio_lscan_to_memory_read\": " << number(r_memory)
              << ", \"ratio_lscan_to_naive_opencv\": " << number(r_naive)
              << ", \"lscan_stage_us_per_frame\": {\"source\": " << number(t.source_ns * per_frame)
              << ", \"pose\": " << number(t.pose_ns * per_frame)
              << ", \"extract\": " << number(t.extract_ns * per_frame)
              << ", \"filter\": " << number(t.filter_ns * per_frame)
              << ", \"triangulate\": " << number(t.triangulate_ns * per_frame)
              << ", \"transform\": " << number(t.transform_ns * per_frame)
              << ", \"append\": " << number(t.append_ns * per_frame) << "}";
    if (live) {
      std::cout << ", \"live\": {\"fps\": " << number(o.live_fps)
                << ", \"frames\": " << live_stats.frames << ", \"dropped\": " << live_dropped
                << ", \"latency_p50_ms\": " << number(live_stats.latency_p50_ns * 1e-6)
                << ", \"latency_p99_ms\": " << number(live_stats.latency_p99_ns * 1e-6)
                << ", \"latency_max_ms\": " << number(live_stats.latency_max_ns * 1e-6);
      const pipeline::LatencyParts& q = live_stats.latency_parts;
      std::cout << ", \"parts_ms\": {\"fetch_p50\": " << number(q.fetch_p50_ns * 1e-6)
                << ", \"fetch_p99\": " << number(q.fetch_p99_ns * 1e-6)
                << ", \"queue_p50\": " << number(q.queue_p50_ns * 1e-6)
                << ", \"queue_p99\": " << number(q.queue_p99_ns * 1e-6)
                << ", \"work_p50\": " << number(q.work_p50_ns * 1e-6)
                << ", \"work_p99\": " << number(q.work_p99_ns * 1e-6)
                << ", \"output_p50\": " << number(q.output_p50_ns * 1e-6)
                << ", \"output_p99\": " << number(q.output_p99_ns * 1e-6) << "}"
                << ", \"minor_faults\": " << live_faults.minor
                << ", \"major_faults\": " << live_faults.major << "}";
    }
    std::cout << "}\n";
    return;
  }
  char line[256];
  text << "bench: " << frames << " frames of " << recording.info.width << "x"
       << recording.info.height << ", " << plan.threads << " threads, " << plan.tokens
       << " frames in flight, " << pipeline::toString(simd) << ", medians of " << repeat
       << " runs (warm-up pass " << number(warm.frames_per_s, 5) << " frames/s, not counted)\n";
  if (frames < 2000) {
    text << "bench: note: the recording has fewer than 2000 frames\n";
  }
  text << "bench: the recording's pages were made resident in " << number(first_populate_s, 3)
       << " s before the first run (and again, untimed, before every run)\n";
  std::snprintf(line, sizeof line, "%-14s %12s %14s %10s %10s %12s %14s\n", "variant", "frames/s",
                "points/s", "p50 ms", "p99 ms", "cpu us/fr", "faults min/maj");
  text << line;
  const auto row = [&](const char* name, const Run& r) {
    std::snprintf(line, sizeof line, "%-14s %12.0f %14.0f %10.3f %10.3f %12.1f %8.0f/%.0f\n", name,
                  r.frames_per_s, r.points_per_s, r.p50_ms, r.p99_ms, r.cpu_us_per_frame,
                  r.minor_faults, r.major_faults);
    text << line;
  };
  for (std::size_t i = 0; i < read_levels.size(); ++i) {
    const std::string name = "read-" + std::string(pipeline::toString(read_levels[i]));
    row(name.c_str(), level_median[i]);
  }
  const std::string bound = "memory-read (" + std::string(pipeline::toString(read_level)) + ")";
  text << "memory-read bound: the fastest read above, " << pipeline::toString(read_level) << "\n";
  row("memory-read", m);
  row("lscan", l);
  row("naive-opencv", v);
  text << "lscan / " << bound << ": " << number(r_memory, 3)
       << "   lscan / naive-opencv: " << number(r_naive, 3) << " (medians of per-run ratios)\n";
  text << "points: lscan " << l.points << ", naive-opencv " << v.points << "\n";
  std::snprintf(line, sizeof line,
                "lscan stages, us of thread time per frame (last run): source %.1f, pose %.1f, "
                "extract %.1f, filter %.1f, pose product %.1f, triangulate to base %.1f, append "
                "%.1f\n",
                t.source_ns * per_frame, t.pose_ns * per_frame, t.extract_ns * per_frame,
                t.filter_ns * per_frame, t.transform_ns * per_frame, t.triangulate_ns * per_frame,
                t.append_ns * per_frame);
  text << line;
  if (live) {
    std::snprintf(line, sizeof line,
                  "live at %.0f fps: %ld frames, %ld dropped, latency p50 %.3f ms, p99 %.3f ms, "
                  "max %.3f ms (frame available -> its points in the base frame), page faults "
                  "%ld/%ld\n",
                  o.live_fps, live_stats.frames, live_dropped, live_stats.latency_p50_ns * 1e-6,
                  live_stats.latency_p99_ns * 1e-6, live_stats.latency_max_ns * 1e-6,
                  static_cast<long>(live_faults.minor), static_cast<long>(live_faults.major));
    text << line;
    const pipeline::LatencyParts& q = live_stats.latency_parts;
    std::snprintf(line, sizeof line,
                  "live latency parts p50/p99 ms: fetch (wake-up, copy) %.3f/%.3f, queue "
                  "%.3f/%.3f, work %.3f/%.3f, in-order output %.3f/%.3f\n",
                  q.fetch_p50_ns * 1e-6, q.fetch_p99_ns * 1e-6, q.queue_p50_ns * 1e-6,
                  q.queue_p99_ns * 1e-6, q.work_p50_ns * 1e-6, q.work_p99_ns * 1e-6,
                  q.output_p50_ns * 1e-6, q.output_p99_ns * 1e-6);
    text << line;
  }
}

}  // namespace

void registerBenchCommand(CLI::App& app) {
  auto opts = std::make_shared<BenchOptions>();
  CLI::App* cmd = app.add_subcommand(
      "bench",
      "Measure the frame pipeline on a scan recording: frames/s, points/s and per-frame latency "
      "of lscan (extraction, filtering, triangulation, base-frame points), in the same run and on "
      "the same frames and threads as the memory-read bound (one pass summing every byte, timed "
      "at every supported instruction set: the fastest is the bound) and a "
      "naive OpenCV implementation (GaussianBlur, per-column minMaxLoc, centroid, "
      "undistortPoints). Medians over --repeat runs; then the latency with a live source at "
      "--live-fps. The recording is memory-mapped once and read from the page cache.");
  cmd->add_option("sequence", opts->sequence, "scan recording directory (frames.raw or PNG)")
      ->required();
  cmd->add_option("--calib", opts->calib, "sensor model YAML (lscan calibrate's output)")
      ->required();
  cmd->add_option("--config", opts->config,
                  "pipeline configuration YAML (config/pipeline.yaml); its execution settings are "
                  "replaced by --threads");
  cmd->add_option("--threads", opts->threads, "worker threads of every variant (0: all cores)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--repeat", opts->repeat, "timed runs of each variant (medians are reported)")
      ->check(CLI::PositiveNumber)
      ->capture_default_str();
  cmd->add_option("--live-fps", opts->live_fps, "rate of the live-source latency run (0: skip)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_option("--live-frames", opts->live_frames,
                  "frames of the live run (at most the recording's)")
      ->check(CLI::NonNegativeNumber)
      ->capture_default_str();
  cmd->add_flag("--json", opts->json, "print the results as one JSON object");
  cmd->add_flag("-q,--quiet", opts->quiet, "no progress bar");
  cmd->callback([opts]() { runBench(*opts); });
}

}  // namespace lscan::apps
