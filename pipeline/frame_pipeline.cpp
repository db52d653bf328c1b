// The frame pipeline: the per-frame stages in one function (process), run either by a plain loop
// or by a oneTBB parallel_pipeline. The only file of lscan that touches threads.
#include "pipeline/frame_pipeline.hpp"

#include <tbb/parallel_pipeline.h>
#include <tbb/task_arena.h>

#include <algorithm>
#include <array>
#include <atomic>
#include <cassert>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <mutex>
#include <thread>
#include <vector>

#include "calib/resident.hpp"
#include "pipeline/triangulate_profile.hpp"

namespace lscan::pipeline {

std::int64_t steadyNowNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

namespace {

std::int64_t nowNs() { return steadyNowNs(); }

// Nearest-rank percentile of sorted values.
std::int64_t percentile(const std::vector<std::int64_t>& sorted, double p) {
  if (sorted.empty()) return 0;
  const auto rank = static_cast<std::size_t>(std::ceil(p * static_cast<double>(sorted.size())));
  return sorted[std::clamp<std::size_t>(rank, 1, sorted.size()) - 1];
}

}  // namespace

// ---- RecordingSource ----

RecordingSource::RecordingSource(const calib::ScanRecording& recording)
    : recording_(&recording),
      own_reader_(std::make_unique<calib::FrameReader>(recording)),
      reader_(own_reader_.get()) {}

RecordingSource::RecordingSource(const calib::ScanRecording& recording, calib::FrameReader& reader)
    : recording_(&recording), reader_(&reader) {}

bool RecordingSource::next(Frame& frame) {
  if (next_ >= reader_->frameCount()) {
    reader_->checkIntact();  // frames.raw truncated while it was read: an error, not a cloud
    return false;
  }
  frame.image = reader_->frame(next_);
  frame.t_ns = recording_->frame_t_ns[static_cast<std::size_t>(next_)];
  frame.index = static_cast<std::uint32_t>(next_);
  frame.available_ns = 0;
  ++next_;
  return true;
}

bool RecordingSource::stableViews() const {
  return recording_->info.storage == calib::FrameStorage::kRaw;
}

long RecordingSource::sizeHint() const { return reader_->frameCount(); }

FrameSize RecordingSource::frameSizeHint() const {
  return {recording_->info.width, recording_->info.height};
}

// ---- LiveSource ----

struct LiveSource::Impl {
  struct Queued {
    int slot = 0;
    std::int64_t t_ns = 0;
    std::uint32_t index = 0;
    std::int64_t available_ns = 0;
  };

  CaptureFunction capture;
  LiveSourceOptions options;
  FrameSize size;
  std::vector<GrayImage> images;  // buffer_frames + 2 (one held by the consumer, one filling)
  std::vector<int> free_slots;    // capacity reserved once
  std::vector<Queued> queue;      // ring of buffer_frames entries
  std::size_t head = 0, count = 0;
  int held = -1;  // slot handed out by the last next()
  long dropped = 0, captured = 0;
  bool done = false, stop = false;
  mutable std::mutex mutex;
  std::condition_variable frame_ready, slot_free;
  std::thread producer;

  void produce() {
    using Clock = std::chrono::steady_clock;
    const auto start = Clock::now();
    for (std::uint32_t i = 0;; ++i) {
      if (options.rate_hz > 0.0) {
        std::this_thread::sleep_until(
            start + std::chrono::nanoseconds(static_cast<std::int64_t>(i * 1e9 / options.rate_hz)));
      }
      const std::size_t capacity = queue.size();
      int slot = -1;
      {
        // Slots: buffer_frames waiting + one held by the consumer + this one, so a free slot
        // exists once fewer than buffer_frames wait (always, when dropping).
        std::unique_lock lock(mutex);
        slot_free.wait(lock, [&] {
          return stop || options.overflow == OverflowPolicy::kDropOldest || count < capacity;
        });
        if (stop) break;
        assert(!free_slots.empty());
        slot = free_slots.back();
        free_slots.pop_back();
      }
      std::int64_t t_ns = 0;
      const bool more = capture(i, images[static_cast<std::size_t>(slot)], t_ns);
      std::lock_guard lock(mutex);
      if (!more) {
        free_slots.push_back(slot);
        break;
      }
      if (count >= capacity) {  // kDropOldest: the oldest waiting frame goes
        free_slots.push_back(queue[head].slot);
        head = (head + 1) % capacity;
        --count;
        ++dropped;
      }
      queue[(head + count) % capacity] = {slot, t_ns, i, steadyNowNs()};
      ++count;
      ++captured;
      frame_ready.notify_one();
    }
    std::lock_guard lock(mutex);
    done = true;
    frame_ready.notify_all();
  }
};

LiveSource::LiveSource(int width, int height, CaptureFunction capture,
                       const LiveSourceOptions& options)
    : impl_(std::make_unique<Impl>()) {
  assert(options.buffer_frames >= 1);
  Impl& m = *impl_;
  m.capture = std::move(capture);
  m.options = options;
  const int slots = options.buffer_frames + 2;
  m.images.assign(static_cast<std::size_t>(slots), GrayImage(width, height));
  m.free_slots.reserve(static_cast<std::size_t>(slots));
  for (int i = slots - 1; i >= 0; --i) m.free_slots.push_back(i);
  m.queue.resize(static_cast<std::size_t>(options.buffer_frames));
  m.size = {width, height};
}

LiveSource::~LiveSource() {
  if (!impl_->producer.joinable()) return;  // never started
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stop = true;
  }
  impl_->slot_free.notify_all();
  impl_->producer.join();
}

FrameSize LiveSource::frameSizeHint() const { return impl_->size; }

bool LiveSource::next(Frame& frame) {
  Impl& m = *impl_;
  // next() runs on one thread at a time: the first call starts the stream.
  if (!m.producer.joinable()) m.producer = std::thread([&m] { m.produce(); });
  std::unique_lock lock(m.mutex);
  if (m.held >= 0) {
    m.free_slots.push_back(m.held);
    m.held = -1;
  }
  m.frame_ready.wait(lock, [&] { return m.count > 0 || m.done; });
  if (m.count == 0) return false;
  const Impl::Queued q = m.queue[m.head];
  m.head = (m.head + 1) % m.queue.size();
  --m.count;
  m.slot_free.notify_one();
  m.held = q.slot;
  frame.image = m.images[static_cast<std::size_t>(q.slot)].view();
  frame.t_ns = q.t_ns;
  frame.index = q.index;
  frame.available_ns = q.available_ns;
  return true;
}

long LiveSource::dropped() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->dropped;
}

long LiveSource::captured() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->captured;
}

// ---- the frame loop ----

namespace {

// One frame in flight as the loop sees it.
struct LoopSlot {
  Frame frame;
  GrayImage copy;              // used when the source's views do not stay valid
  std::int64_t source_ns = 0;  // next() and the copy
  std::int64_t start_ns = 0;   // latency start
  std::int64_t fetched_ns = 0, work_start_ns = 0, work_end_ns = 0;  // latency parts
  std::atomic<bool> busy{false};  // checks that the pool is never over-subscribed
  std::atomic<int> stage{0};      // 1: read, 2: worked (release/acquire hand-offs, see frameLoop)
};

// Reads the next frame into the slot, copying the image when the source reuses its buffer.
bool fetchFrame(FrameSource& source, LoopSlot& slot, bool copy_images) {
  const std::int64_t t0 = nowNs();
  if (!source.next(slot.frame)) return false;
  const std::int64_t t_next = nowNs();
  if (copy_images) {
    const ImageView& in = slot.frame.image;
    if (slot.copy.width != in.width || slot.copy.height != in.height) {
      slot.copy = GrayImage(in.width, in.height);  // first frame only (sources keep one size)
    }
    for (int v = 0; v < in.height; ++v) {
      std::memcpy(slot.copy.row(v), in.row(v), static_cast<std::size_t>(in.width));
    }
    slot.frame.image = slot.copy.view();
  }
  slot.start_ns = slot.frame.available_ns > 0 ? slot.frame.available_ns : t_next;
  slot.fetched_ns = nowNs();
  slot.source_ns = slot.fetched_ns - t0;
  return true;
}

// The loop every execution shares: fetched(k, slot) serial and in order right after frame k of the
// pool was read, work(k) in parallel, done(k) serial and in order; latency ends after done.
template <class Fetched, class Work, class Done>
FrameLoopStats frameLoop(FrameSource& source, const FrameLoopOptions& options,
                         const Fetched& fetched, const Work& work, const Done& done) {
  const std::int64_t start = nowNs();
  const FrameLoopPlan plan = planFrameLoop(options);
  FrameLoopStats stats;
  stats.threads = plan.threads;
  stats.tokens = plan.tokens;
  // Latency and its parts per frame; reserved once (a live source of unknown length may grow them).
  // Resident before the first frame: a first touch of a page costs a page fault (resident.hpp).
  std::array<std::vector<std::int64_t>, 5> latencies;  // total, fetch, queue, work, output
  for (auto& v : latencies) {
    reserveResident(v, static_cast<std::size_t>(std::max(4096L, source.sizeHint())),
                    std::int64_t{0});
  }
  const bool copy = !source.stableViews();
  std::vector<LoopSlot> pool(static_cast<std::size_t>(plan.tokens));
  // The image copies too, when the source tells the frames' size before the first one.
  if (const FrameSize size = source.frameSizeHint(); copy && size.width > 0 && size.height > 0) {
    for (LoopSlot& slot : pool) slot.copy = GrayImage(size.width, size.height);
  }
  const auto doWork = [&](int k) {
    LoopSlot& slot = pool[static_cast<std::size_t>(k)];
    slot.work_start_ns = nowNs();
    work(k);
    slot.work_end_ns = nowNs();
  };
  const auto finishFrame = [&](int k) {
    done(k);
    const LoopSlot& slot = pool[static_cast<std::size_t>(k)];
    const std::int64_t end = nowNs();
    latencies[0].push_back(end - slot.start_ns);
    latencies[1].push_back(slot.fetched_ns - slot.start_ns);
    latencies[2].push_back(slot.work_start_ns - slot.fetched_ns);
    latencies[3].push_back(slot.work_end_ns - slot.work_start_ns);
    latencies[4].push_back(end - slot.work_end_ns);
    ++stats.frames;
  };

  if (options.execution == Execution::kSerial) {
    while (fetchFrame(source, pool[0], copy)) {
      fetched(0, pool[0]);
      doWork(0);
      finishFrame(0);
    }
  } else {
    std::unique_ptr<tbb::task_arena> arena;
    if (options.threads > 0) arena = std::make_unique<tbb::task_arena>(options.threads);
    // TBB orders successive calls of a serial filter and a frame's passage from filter to filter,
    // but inside libtbb, which the thread sanitizer does not see. These release/acquire atomics
    // state the same edges where it can see them (a few uncontended operations per frame): the
    // input's sequence number, the output's turn, and each slot's stage.
    std::atomic<std::size_t> sequence{0};
    std::atomic<long> output_turn{0};
    // With at most `tokens` frames alive and an in-order output, frame k - tokens has left the
    // pipeline before frame k is read, so slot k % tokens is free.
    auto body = [&]() {
      tbb::parallel_pipeline(
          static_cast<std::size_t>(plan.tokens),
          tbb::make_filter<void, int>(
              tbb::filter_mode::serial_in_order,
              [&](tbb::flow_control& fc) -> int {
                const std::size_t n = sequence.load(std::memory_order_acquire);
                const int k = static_cast<int>(n % pool.size());
                LoopSlot& slot = pool[static_cast<std::size_t>(k)];
                [[maybe_unused]] const bool was_busy = slot.busy.exchange(true);
                assert(!was_busy);
                if (!fetchFrame(source, slot, copy)) {
                  slot.busy = false;
                  sequence.store(n, std::memory_order_release);
                  fc.stop();
                  return -1;
                }
                fetched(k, slot);
                slot.stage.store(1, std::memory_order_release);
                sequence.store(n + 1, std::memory_order_release);
                return k;
              }) &
              tbb::make_filter<int, int>(tbb::filter_mode::parallel,
                                         [&](int k) -> int {
                                           LoopSlot& slot = pool[static_cast<std::size_t>(k)];
                                           [[maybe_unused]] const int stage =
                                               slot.stage.load(std::memory_order_acquire);
                                           assert(stage == 1);
                                           doWork(k);
                                           slot.stage.store(2, std::memory_order_release);
                                           return k;
                                         }) &
              tbb::make_filter<int, void>(tbb::filter_mode::serial_in_order, [&](int k) {
                const long turn = output_turn.load(std::memory_order_acquire);
                LoopSlot& slot = pool[static_cast<std::size_t>(k)];
                [[maybe_unused]] const int stage = slot.stage.load(std::memory_order_acquire);
                assert(stage == 2);
                finishFrame(k);
                slot.stage.store(0, std::memory_order_relaxed);
                slot.busy = false;
                output_turn.store(turn + 1, std::memory_order_release);
              }));
    };
    if (arena) {
      arena->execute(body);
    } else {
      body();
    }
    // Everything the filters wrote happens before this thread reads the results.
    static_cast<void>(sequence.load(std::memory_order_acquire));
    static_cast<void>(output_turn.load(std::memory_order_acquire));
  }
  stats.wall_ns = nowNs() - start;
  for (auto& v : latencies) std::sort(v.begin(), v.end());
  stats.latency_p50_ns = percentile(latencies[0], 0.50);
  stats.latency_p99_ns = percentile(latencies[0], 0.99);
  stats.latency_max_ns = latencies[0].empty() ? 0 : latencies[0].back();
  LatencyParts& p = stats.parts;
  p.fetch_p50_ns = percentile(latencies[1], 0.50);
  p.fetch_p99_ns = percentile(latencies[1], 0.99);
  p.queue_p50_ns = percentile(latencies[2], 0.50);
  p.queue_p99_ns = percentile(latencies[2], 0.99);
  p.work_p50_ns = percentile(latencies[3], 0.50);
  p.work_p99_ns = percentile(latencies[3], 0.99);
  p.output_p50_ns = percentile(latencies[4], 0.50);
  p.output_p99_ns = percentile(latencies[4], 0.99);
  return stats;
}

}  // namespace

FrameLoopPlan planFrameLoop(const FrameLoopOptions& options) {
  FrameLoopPlan plan;
  if (options.execution == Execution::kSerial) return plan;
  plan.threads = options.threads > 0 ? options.threads : tbb::this_task_arena::max_concurrency();
  plan.tokens = options.max_frames_in_flight > 0 ? options.max_frames_in_flight
                                                 : std::max(2, 2 * plan.threads);
  return plan;
}

FrameLoopStats runFrames(FrameSource& source, const FrameLoopOptions& options,
                         const FrameWork& work, const FrameDone& done) {
  std::vector<const Frame*> frames(static_cast<std::size_t>(planFrameLoop(options).tokens));
  return frameLoop(
      source, options,
      [&](int k, const LoopSlot& slot) { frames[static_cast<std::size_t>(k)] = &slot.frame; },
      [&](int k) { work(*frames[static_cast<std::size_t>(k)], k); },
      [&](int k) {
        if (done) done(*frames[static_cast<std::size_t>(k)], k);
      });
}

long FramePipelineStats::framesRejected() const {
  long n = 0;
  for (long r : frames_rejected) n += r;
  return n;
}

// ---- per-frame state ----

// Everything one frame in flight needs besides its image, allocated once per run.
struct FramePipeline::Slot {
  Slot(const calib::CameraModel& camera, const StripeExtractorOptions& options)
      : extractor(camera.width, camera.height, options) {
    const int lines = options.axis == ScanAxis::kPerColumn ? camera.width : camera.height;
    profile.reset(options.axis, lines, extractor.slotsPerLine());
    points.reserve(lines);
  }

  Frame frame;
  StripeExtractor extractor;
  StripeProfile profile;
  ProfilePoints points;
  InterpolatedPose pose;
  // Results of this frame.
  int no_peak = 0, refine_failed = 0, extracted = 0;
  ProfileFilterStats filter;
  ProfileTriangulationStats triangulation;
  StageTimes times;
};

FramePipeline::FramePipeline(const calib::SensorModel& model, const FramePipelineOptions& options)
    : model_(model), options_(options), rays_(std::make_unique<calib::RayTable>(model.camera)) {}

FramePipeline::~FramePipeline() = default;

namespace {

// Slot 0's extraction verdicts of every line, one compare per verdict and line (no branch).
void countVerdicts(const StripeProfile& profile, int& valid, int& no_peak, int& refine_failed) {
  for (int l = 0; l < profile.line_count; ++l) {
    const PointStatus v = profile.status[static_cast<std::size_t>(profile.index(l))];
    valid += v == PointStatus::kValid;
    no_peak += v == PointStatus::kNoPeak;
    refine_failed += v == PointStatus::kRefineFailed;
  }
}

}  // namespace

void FramePipeline::process(Slot& s) const {
  s.no_peak = s.refine_failed = s.extracted = 0;
  s.filter = {};
  s.triangulation = {};
  s.points.count = 0;
  if (s.pose.status != PoseQueryStatus::kOk) return;
  assert(s.frame.image.width == model_.camera.width &&
         s.frame.image.height == model_.camera.height);

  std::int64_t t0 = nowNs();
  s.extractor.extract(s.frame.image, s.profile);
  countVerdicts(s.profile, s.extracted, s.no_peak, s.refine_failed);
  std::int64_t t1 = nowNs();
  s.times.extract_ns = t1 - t0;

  s.filter = filterProfile(s.profile, options_.filter);
  t0 = nowNs();
  s.times.filter_ns = t0 - t1;

  // Eq. (2): p_base = T_base_end(t) * T_end_cam * p_cam, applied as each point is triangulated.
  // A fixed sensor (eye_to_hand) over a part the robot carries: the cloud is in the flange frame
  // the part is fixed to, p_end = T_base_end(t)^-1 * T_base_cam * p_cam.
  const Eigen::Isometry3d T_base_cam = model_.mount == calib::Mount::kEyeToHand
                                           ? s.pose.T_base_end.inverse() * model_.T_base_cam
                                           : s.pose.T_base_end * model_.T_end_cam;
  t1 = nowNs();
  s.times.transform_ns = t1 - t0;
  s.triangulation = triangulateProfileToBase(s.profile, *rays_, model_.laser_plane, T_base_cam,
                                             s.points, options_.triangulation,
                                             options_.extractor.simd);
  s.times.triangulate_ns = nowNs() - t1;
}

namespace {

// Adds the slot's counters and points to the run's; serial, in frame order.
void append(FramePipeline::Slot& s, PointCloud& cloud, FramePipelineStats& stats) {
  const std::int64_t t0 = nowNs();
  ++stats.frames;
  if (s.pose.status != PoseQueryStatus::kOk) {
    ++stats.frames_rejected[static_cast<int>(s.pose.status)];
  } else {
    ++stats.frames_used;
    stats.lines += s.profile.line_count;
    stats.no_peak += s.no_peak;
    stats.refine_failed += s.refine_failed;
    stats.extracted += s.extracted;
    stats.low_intensity += s.filter.low_intensity;
    stats.saturated += s.filter.saturated;
    stats.bad_width += s.filter.bad_width;
    stats.discontinuous += s.filter.discontinuous;
    stats.rescued += s.filter.rescued;
    stats.isolated += s.filter.isolated;
    stats.outside_table += s.triangulation.outside_table;
    for (int k = 0; k < calib::kTriangulationStatusCount; ++k) {
      stats.triangulation[k] += s.triangulation.by_status[k];
    }
    // Bulk copies of the records process() prepared.
    const ProfilePoints& p = s.points;
    const auto n = static_cast<std::ptrdiff_t>(p.count);
    // Plain copies: non-temporal stores for the points measured no faster here (the cloud's
    // writes miss the cache either way).
    cloud.points_base_mm.insert(cloud.points_base_mm.end(), p.points_mm.begin(),
                                p.points_mm.begin() + n);
    cloud.frame.insert(cloud.frame.end(), static_cast<std::size_t>(n), s.frame.index);
    cloud.line.insert(cloud.line.end(), p.line.begin(), p.line.begin() + n);
    cloud.intensity.insert(cloud.intensity.end(), p.intensity.begin(), p.intensity.begin() + n);
    cloud.width_px.insert(cloud.width_px.end(), p.width_px.begin(), p.width_px.begin() + n);
    stats.points += s.points.count;
  }
  StageTimes& t = stats.times;
  t.source_ns += s.times.source_ns;
  t.pose_ns += s.times.pose_ns;
  t.extract_ns += s.times.extract_ns;
  t.filter_ns += s.times.filter_ns;
  t.triangulate_ns += s.times.triangulate_ns;
  t.transform_ns += s.times.transform_ns;
  t.append_ns += nowNs() - t0;
}

}  // namespace

FramePipelineStats FramePipeline::run(FrameSource& source, const RobotTrajectory& trajectory,
                                      PointCloud& cloud, const FrameProgress& progress) const {
  const FrameLoopOptions loop{options_.execution, options_.threads, options_.max_frames_in_flight};
  const FrameLoopPlan plan = planFrameLoop(loop);
  std::vector<std::unique_ptr<Slot>> pool;
  pool.reserve(static_cast<std::size_t>(plan.tokens));
  for (int i = 0; i < plan.tokens; ++i) {
    pool.push_back(std::make_unique<Slot>(model_.camera, options_.extractor));
  }
  const long n = source.sizeHint();
  if (n > 0) {
    cloud.reserve(cloud.size() +
                  static_cast<std::size_t>(n) *
                      static_cast<std::size_t>(std::max(model_.camera.width, model_.camera.height)));
  }
  FramePipelineStats stats;
  // The cursor makes in-order pose queries O(1); it runs in the serial input stage.
  RobotTrajectory::Cursor cursor(trajectory);
  const FrameLoopStats loop_stats = frameLoop(
      source, loop,
      [&](int k, const LoopSlot& in) {
        Slot& s = *pool[static_cast<std::size_t>(k)];
        s.frame = in.frame;
        const std::int64_t t0 = nowNs();
        s.pose = cursor.at(s.frame.t_ns);
        s.times = {};
        s.times.source_ns = in.source_ns;
        s.times.pose_ns = nowNs() - t0;
      },
      [&](int k) { process(*pool[static_cast<std::size_t>(k)]); },
      [&](int k) {
        append(*pool[static_cast<std::size_t>(k)], cloud, stats);
        if (progress) progress(stats.frames);
      });
  stats.wall_ns = loop_stats.wall_ns;
  stats.latency_p50_ns = loop_stats.latency_p50_ns;
  stats.latency_p99_ns = loop_stats.latency_p99_ns;
  stats.latency_max_ns = loop_stats.latency_max_ns;
  stats.latency_parts = loop_stats.parts;
  stats.threads = loop_stats.threads;
  stats.tokens = loop_stats.tokens;
  return stats;
}

}  // namespace lscan::pipeline
