// The frame pipeline against a synthetic scan with known truth: points on the true surface, the
// parallel clouds bit-identical to the serial reference, frames without a pose rejected and
// counted by reason, and a truncated recording refused.
#include "pipeline/frame_pipeline.hpp"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdlib>
#include <filesystem>
#include <iostream>
#include <thread>

#include "calib/input_error.hpp"
#include "calib/sensor_model_io.hpp"
#include "synthetic_scan.hpp"

namespace lscan::pipeline {
namespace {

namespace fs = std::filesystem;

// One recording for all tests (rendering takes a moment).
struct Fixture {
  test::SyntheticScanSpec spec;
  fs::path dir;
  test::SyntheticScan truth;
  calib::ScanRecording recording;
  Fixture() {
    dir = test::freshTempDir("frame_pipeline");
    truth = test::writeSyntheticScan(dir / "scan", spec);
    recording = calib::readScanRecording(dir / "scan");
  }
  ~Fixture() {
    std::error_code ec;
    fs::remove_all(dir, ec);
  }
};

const Fixture& fixture() {
  static const Fixture f;
  return f;
}

RobotTrajectory trajectoryOf(const calib::ScanRecording& r) {
  return RobotTrajectory(r.robot, r.info.robot_clock_offset_ns);
}

struct PipelineRun {
  PointCloud cloud;
  FramePipelineStats stats;
};

PipelineRun runOn(FrameSource& source, const FramePipelineOptions& options) {
  const Fixture& f = fixture();
  const FramePipeline pipeline(f.truth.model, options);
  PipelineRun r;
  long last_progress = 0;
  r.stats = pipeline.run(source, trajectoryOf(f.recording), r.cloud,
                         [&](long done) {
                           EXPECT_EQ(done, last_progress + 1);
                           last_progress = done;
                         });
  EXPECT_EQ(last_progress, r.stats.frames);
  return r;
}

PipelineRun runRecording(Execution execution, int threads = 0, int tokens = 0) {
  FramePipelineOptions options;
  options.execution = execution;
  options.threads = threads;
  options.max_frames_in_flight = tokens;
  RecordingSource source(fixture().recording);
  return runOn(source, options);
}

void expectIdentical(const PointCloud& a, const PointCloud& b) {
  ASSERT_EQ(a.size(), b.size());
  EXPECT_TRUE(a.points_base_mm == b.points_base_mm);  // bitwise equal doubles
  EXPECT_EQ(a.frame, b.frame);
  EXPECT_EQ(a.line, b.line);
  EXPECT_EQ(a.intensity, b.intensity);
  EXPECT_EQ(a.width_px, b.width_px);
}

// Expected rejections, computed from the samples directly (not through RobotTrajectory).
std::array<long, kPoseQueryStatusCount> expectedRejections(const Fixture& f,
                                                           std::int64_t max_gap_ns) {
  std::array<long, kPoseQueryStatusCount> n{};
  std::vector<std::int64_t> t;
  for (const auto& s : f.truth.robot) t.push_back(s.t_ns + f.truth.robot_clock_offset_ns);
  for (std::int64_t ft : f.truth.frame_t_ns) {
    if (ft < t.front()) {
      ++n[static_cast<int>(PoseQueryStatus::kBeforeStart)];
    } else if (ft > t.back()) {
      ++n[static_cast<int>(PoseQueryStatus::kAfterEnd)];
    } else {
      const auto hi = std::lower_bound(t.begin(), t.end(), ft);
      if (*hi != ft && *hi - *(hi - 1) > max_gap_ns) ++n[static_cast<int>(PoseQueryStatus::kInGap)];
    }
  }
  return n;
}

TEST(FramePipeline, PointsLieOnTheTrueSurface) {
  const Fixture& f = fixture();
  const PipelineRun r = runRecording(Execution::kSerial);
  ASSERT_GT(r.stats.frames_used, 0);
  const int width = f.truth.model.camera.width;
  // Nearly every column of every used frame gives a point (the stripe spans the image).
  EXPECT_GT(r.stats.points, static_cast<long>(0.95 * width * r.stats.frames_used));
  EXPECT_EQ(r.stats.points, static_cast<long>(r.cloud.size()));
  double sum_sq = 0.0, worst = 0.0;
  for (const Eigen::Vector3d& p : r.cloud.points_base_mm) {
    const double e = f.truth.surface_normal_base.dot(p) - f.truth.surface_distance_mm;
    sum_sq += e * e;
    worst = std::max(worst, std::abs(e));
  }
  const double rms = std::sqrt(sum_sq / static_cast<double>(r.cloud.size()));
  std::cout << "surface distance: rms " << rms << " mm, max " << worst << " mm over "
            << r.cloud.size() << " points\n";
  EXPECT_LT(rms, 0.05);
  EXPECT_LT(worst, 0.2);
  // Frame order and quality fields.
  for (std::size_t i = 1; i < r.cloud.size(); ++i) {
    ASSERT_LE(r.cloud.frame[i - 1], r.cloud.frame[i]);
    if (r.cloud.frame[i - 1] == r.cloud.frame[i]) {
      ASSERT_LT(r.cloud.line[i - 1], r.cloud.line[i]);
    }
  }
  for (std::size_t i = 0; i < r.cloud.size(); ++i) {
    ASSERT_GE(r.cloud.intensity[i], 200);  // the rendered peak is 220 at most, >= 200 near it
    ASSERT_NEAR(r.cloud.width_px[i], 2.355 * 1.5, 0.5);
  }
}

TEST(FramePipeline, RejectsFramesWithoutAPoseByReason) {
  const Fixture& f = fixture();
  const PipelineRun r = runRecording(Execution::kTbb, 2);
  const auto expected = expectedRejections(f, PoseInterpolationOptions{}.max_gap_ns);
  EXPECT_EQ(r.stats.frames_rejected, expected);
  EXPECT_GT(expected[static_cast<int>(PoseQueryStatus::kBeforeStart)], 0);
  EXPECT_GT(expected[static_cast<int>(PoseQueryStatus::kAfterEnd)], 0);
  EXPECT_GT(expected[static_cast<int>(PoseQueryStatus::kInGap)], 0);
  EXPECT_EQ(r.stats.frames, f.spec.frame_count);
  EXPECT_EQ(r.stats.frames_used + r.stats.framesRejected(), r.stats.frames);
  // No point of a rejected frame is in the cloud.
  std::vector<char> used(f.spec.frame_count, 0);
  for (std::uint32_t frame : r.cloud.frame) used[frame] = 1;
  long used_frames = 0;
  for (char u : used) used_frames += u;
  EXPECT_EQ(used_frames, r.stats.frames_used);
  // The point counters add up.
  EXPECT_EQ(r.stats.lines, r.stats.frames_used * f.truth.model.camera.width);
  EXPECT_EQ(r.stats.extracted + r.stats.no_peak + r.stats.refine_failed, r.stats.lines);
  EXPECT_EQ(r.stats.triangulation[0], r.stats.points);
}

TEST(FramePipeline, ParallelIsBitIdenticalToSerial) {
  const PipelineRun serial = runRecording(Execution::kSerial);
  ASSERT_GT(serial.cloud.size(), 0u);
  for (int threads : {1, 2, 4}) {
    SCOPED_TRACE(threads);
    const PipelineRun parallel = runRecording(Execution::kTbb, threads);
    EXPECT_EQ(parallel.stats.threads, threads);
    expectIdentical(serial.cloud, parallel.cloud);
    EXPECT_EQ(parallel.stats.points, serial.stats.points);
    EXPECT_EQ(parallel.stats.frames_rejected, serial.stats.frames_rejected);
    EXPECT_EQ(parallel.stats.discontinuous, serial.stats.discontinuous);
    EXPECT_EQ(parallel.stats.triangulation, serial.stats.triangulation);
  }
  // Few tokens (frames in flight) with more threads: slots are reused while others run.
  const PipelineRun tight = runRecording(Execution::kTbb, 4, 2);
  EXPECT_EQ(tight.stats.tokens, 2);
  expectIdentical(serial.cloud, tight.cloud);
}

TEST(FramePipeline, StatsAreConsistent) {
  const PipelineRun r = runRecording(Execution::kTbb, 2);
  EXPECT_GT(r.stats.wall_ns, 0);
  EXPECT_GT(r.stats.times.extract_ns, 0);
  EXPECT_GT(r.stats.latency_p50_ns, 0);
  EXPECT_LE(r.stats.latency_p50_ns, r.stats.latency_p99_ns);
  EXPECT_LE(r.stats.latency_p99_ns, r.stats.latency_max_ns);
  EXPECT_GT(r.stats.framesPerSecond(), 0.0);
}

TEST(FramePipeline, EmptySourceGivesEmptyCloud) {
  class Empty : public FrameSource {
   public:
    bool next(Frame&) override { return false; }
    bool stableViews() const override { return true; }
  } source;
  for (Execution e : {Execution::kSerial, Execution::kTbb}) {
    FramePipelineOptions options;
    options.execution = e;
    const PipelineRun r = runOn(source, options);
    EXPECT_EQ(r.stats.frames, 0);
    EXPECT_TRUE(r.cloud.empty());
    EXPECT_EQ(r.stats.latency_p99_ns, 0);
  }
}

// runFrames, the loop under FramePipeline, with caller work: every frame once, `done` in frame
// order, a slot never shared by two frames in flight, the same results serial and parallel, and
// a reader shared by several sources.
TEST(FrameLoop, RunFramesVisitsEveryFrameOnceInOrder) {
  const Fixture& f = fixture();
  calib::FrameReader reader(f.recording);
  std::vector<std::uint64_t> expected;
  for (int i = 0; i < reader.frameCount(); ++i) {
    expected.push_back(sumBytes(reader.frame(i), SimdLevel::kScalar));
  }
  struct Case {
    Execution execution;
    int threads, tokens;
  };
  for (const Case c : {Case{Execution::kSerial, 0, 0}, Case{Execution::kTbb, 2, 0},
                       Case{Execution::kTbb, 4, 2}}) {
    SCOPED_TRACE(c.threads);
    const FrameLoopOptions options{c.execution, c.threads, c.tokens};
    const FrameLoopPlan plan = planFrameLoop(options);
    std::vector<std::atomic<int>> in_use(static_cast<std::size_t>(plan.tokens));
    std::vector<std::uint64_t> sums(expected.size(), 0);
    std::vector<std::uint64_t> slot_sum(static_cast<std::size_t>(plan.tokens), 0);
    std::vector<std::uint32_t> order;
    std::atomic<int> overlaps{0};
    RecordingSource source(f.recording, reader);
    const FrameLoopStats stats = runFrames(
        source, options,
        [&](const Frame& frame, int slot) {
          if (in_use[static_cast<std::size_t>(slot)].fetch_add(1) != 0) ++overlaps;
          slot_sum[static_cast<std::size_t>(slot)] = sumBytes(frame.image, detectSimdLevel());
        },
        [&](const Frame& frame, int slot) {
          sums[frame.index] = slot_sum[static_cast<std::size_t>(slot)];
          order.push_back(frame.index);
          in_use[static_cast<std::size_t>(slot)].fetch_sub(1);
        });
    EXPECT_EQ(stats.frames, f.spec.frame_count);
    EXPECT_EQ(stats.threads, plan.threads);
    EXPECT_EQ(stats.tokens, plan.tokens);
    EXPECT_EQ(overlaps.load(), 0);
    EXPECT_EQ(sums, expected);
    ASSERT_EQ(order.size(), expected.size());
    for (std::size_t i = 0; i < order.size(); ++i) EXPECT_EQ(order[i], i);
    EXPECT_LE(stats.latency_p50_ns, stats.latency_p99_ns);
  }
}

// Latency starts at Frame::available_ns when the source sets it: frames that became available
// 5 ms before next() returned them have latencies of at least 5 ms.
TEST(FrameLoop, LatencyStartsWhenTheFrameBecameAvailable) {
  class Late : public FrameSource {
   public:
    explicit Late(const calib::ScanRecording& r) : inner_(r) {}
    bool next(Frame& frame) override {
      if (!inner_.next(frame)) return false;
      frame.available_ns = steadyNowNs() - 5'000'000;
      return true;
    }
    bool stableViews() const override { return inner_.stableViews(); }

   private:
    RecordingSource inner_;
  } source(fixture().recording);
  const FrameLoopStats stats = runFrames(source, {}, [](const Frame&, int) {});
  EXPECT_EQ(stats.frames, fixture().spec.frame_count);
  const auto five_ms = std::int64_t{5'000'000};
  EXPECT_GE(stats.latency_p50_ns, five_ms);
  EXPECT_GE(stats.latency_max_ns, stats.latency_p99_ns);
}

TEST(ScanRecording, TruncatedFramesRawIsAnInputError) {
  const fs::path dir = test::freshTempDir("truncated");
  {
    calib::SequenceInfo info;
    info.width = 32;
    info.height = 24;
    info.frame_rate_hz = 100.0;
    calib::ScanRecordingWriter writer(dir, info);
    const GrayImage image(32, 24, 7);
    for (int i = 0; i < 4; ++i) writer.addFrame(image.view(), 1000 + i * 10'000'000);
    writer.addRobotSample({0, Eigen::Isometry3d::Identity()});
    writer.addRobotSample({50'000'000, Eigen::Isometry3d::Identity()});
    writer.finish();
  }
  EXPECT_NO_THROW(calib::readScanRecording(dir));
  fs::resize_file(dir / "frames.raw", 4 * 32 * 24 - 1);
  EXPECT_THROW(calib::readScanRecording(dir), InputError);
  fs::remove_all(dir);
}

// Not a test: writes a full-size (1280 x 1024) recording and its calib.yaml for `lscan scan`
// measurements. PipelineRun with --gtest_also_run_disabled_tests and LSCAN_BENCH_RECORDING=DIR.
TEST(FramePipeline, DISABLED_WriteBenchRecording) {
  const char* out = std::getenv("LSCAN_BENCH_RECORDING");
  if (out == nullptr) GTEST_SKIP() << "set LSCAN_BENCH_RECORDING";
  test::SyntheticScanSpec spec;
  spec.binning = 1;
  spec.frame_count = 300;
  spec.speed_mm_per_s = 60.0;
  spec.robot_start_cam_ns = spec.first_frame_ns - 8'000'000;
  spec.robot_end_cam_ns = spec.first_frame_ns + spec.frame_count * spec.frame_period_ns;
  spec.gap_begin_cam_ns = spec.gap_end_cam_ns = 0;
  const test::SyntheticScan scan = test::writeSyntheticScan(fs::path(out) / "scan", spec);
  calib::writeSensorModel(fs::path(out) / "calib.yaml", scan.model);
}

}  // namespace
}  // namespace lscan::pipeline

namespace lscan::pipeline {
namespace {

// A live source replaying the fixture's recording from its producer thread.
CaptureFunction replay(const calib::ScanRecording& r, calib::FrameReader& reader) {
  return [&r, &reader](std::uint32_t index, GrayImage& image, std::int64_t& t_ns) {
    if (static_cast<int>(index) >= reader.frameCount()) return false;
    const ImageView in = reader.frame(static_cast<int>(index));
    for (int v = 0; v < in.height; ++v) std::copy_n(in.row(v), in.width, image.row(v));
    t_ns = r.frame_t_ns[index];
    return true;
  };
}

TEST(LiveSource, BlockingPolicyLosesNoFrame) {
  const Fixture& f = fixture();
  const PipelineRun serial = runRecording(Execution::kSerial);
  calib::FrameReader reader(f.recording);
  LiveSourceOptions live;
  live.rate_hz = 2000.0;
  live.buffer_frames = 2;
  LiveSource source(f.recording.info.width, f.recording.info.height, replay(f.recording, reader),
                    live);
  FramePipelineOptions options;
  options.threads = 2;
  const PipelineRun parallel = runOn(source, options);
  EXPECT_EQ(source.dropped(), 0);
  EXPECT_EQ(source.captured(), f.spec.frame_count);
  EXPECT_EQ(parallel.stats.frames, f.spec.frame_count);
  EXPECT_EQ(parallel.stats.frames_rejected, serial.stats.frames_rejected);
  expectIdentical(serial.cloud, parallel.cloud);
}

// The stream starts at the first next(): before it nothing is captured (so a pipeline's set-up
// delays no frame), and a source never read stops cleanly. The size is known up front.
TEST(LiveSource, StreamStartsAtTheFirstNext) {
  std::atomic<int> calls{0};
  const auto capture = [&calls](std::uint32_t index, GrayImage& image, std::int64_t& t_ns) {
    ++calls;
    image.pixels[0] = static_cast<std::uint8_t>(index);
    t_ns = 1'000'000 * static_cast<std::int64_t>(index + 1);
    return index < 3;
  };
  LiveSourceOptions live;
  live.rate_hz = 0.0;  // as fast as it can, once started
  {
    LiveSource unread(64, 48, capture, live);
    EXPECT_EQ(unread.frameSizeHint().width, 64);
    EXPECT_EQ(unread.frameSizeHint().height, 48);
  }
  LiveSource source(64, 48, capture, live);
  std::this_thread::sleep_for(std::chrono::milliseconds(20));
  EXPECT_EQ(calls.load(), 0);
  EXPECT_EQ(source.captured(), 0);
  Frame frame;
  std::vector<std::uint32_t> indices;
  while (source.next(frame)) {
    EXPECT_EQ(frame.image.data[0], frame.index);
    indices.push_back(frame.index);
  }
  EXPECT_EQ(indices, (std::vector<std::uint32_t>{0, 1, 2}));
  EXPECT_EQ(source.captured(), 3);
}

TEST(LiveSource, DropOldestPolicyCountsEveryLostFrame) {
  const Fixture& f = fixture();
  calib::FrameReader reader(f.recording);
  LiveSourceOptions live;
  live.rate_hz = 0.0;  // as fast as possible: the consumer below is slower
  live.buffer_frames = 1;
  live.overflow = OverflowPolicy::kDropOldest;
  LiveSource source(f.recording.info.width, f.recording.info.height, replay(f.recording, reader),
                    live);
  Frame frame;
  long delivered = 0;
  long previous = -1;
  std::uint64_t checksum = 0;
  while (source.next(frame)) {
    ASSERT_GT(static_cast<long>(frame.index), previous);  // order kept, frames only skipped
    previous = frame.index;
    EXPECT_EQ(frame.t_ns, f.recording.frame_t_ns[frame.index]);
    for (int v = 0; v < frame.image.height; v += 7) checksum += frame.image.row(v)[v % 64];
    ++delivered;
  }
  EXPECT_EQ(previous, f.spec.frame_count - 1);  // the newest frame always survives
  EXPECT_EQ(source.captured(), f.spec.frame_count);
  EXPECT_EQ(delivered + source.dropped(), source.captured());
  std::cout << "delivered " << delivered << ", dropped " << source.dropped() << " (checksum "
            << checksum << ")\n";
}

}  // namespace
}  // namespace lscan::pipeline
