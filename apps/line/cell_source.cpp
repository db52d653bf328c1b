#include "apps/line/cell_source.hpp"

#include <algorithm>
#include <atomic>
#include <cassert>
#include <chrono>
#include <condition_variable>
#include <cstring>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <optional>
#include <thread>


namespace lscan::apps {
namespace {

std::int64_t steadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

/// The camera stream: frame i's time stamp (nullopt: the stream has ended) and its image.
struct FrameProducer {
  std::function<std::optional<std::int64_t>(std::int64_t i)> time_ns;
  std::function<void(std::int64_t i, GrayImage& image)> render;
};
/// Robot sample j; false: the stream has ended.
using RobotProducer = std::function<bool(std::int64_t j, calib::RobotSample& sample)>;

/// Both streams paced on one time line: camera-clock time t is due at wall0 + (t - t0); robot
/// stamps are moved to the camera clock by the offset first. A pipeline::LiveSource carries the
/// frames (its producer thread calls the frame producer), a thread of its own the robot samples.
class PacedCellSource : public CellSource {
 public:
  PacedCellSource(int width, int height, std::int64_t t0_cam_ns, std::int64_t robot_offset_ns,
                  FrameProducer frame, RobotProducer robot, const CellPacing& pacing)
      : pacing_(pacing), t0_ns_(t0_cam_ns), wall0_ns_(steadyNs()), offset_ns_(robot_offset_ns),
        frame_(std::move(frame)), robot_(std::move(robot)) {
    pipeline::LiveSourceOptions options;
    options.rate_hz = 0.0;  // paced here, by the frames' own time stamps
    options.buffer_frames = pacing.buffer_frames;
    options.overflow = pacing.as_fast_as_possible ? pipeline::OverflowPolicy::kBlock
                                                  : pacing.overflow;
    camera_ = std::make_unique<pipeline::LiveSource>(
        width, height,
        [this](std::uint32_t i, GrayImage& image, std::int64_t& t_ns) {
          return captureFrame(i, image, t_ns);
        },
        options);
    robot_thread_ = std::thread([this] { produceRobot(); });
  }

  ~PacedCellSource() override {
    stop();
    camera_.reset();  // joins the camera's producer
    robot_thread_.join();
  }

  pipeline::FrameSource& frames() override { return *camera_; }

  bool nextRobotSample(ArrivedRobotSample& out) override {
    std::unique_lock lock(mutex_);
    robot_ready_.wait(lock, [&] { return !robot_queue_.empty() || robot_done_ || stop_; });
    if (robot_queue_.empty()) return false;
    out = robot_queue_.front();
    robot_queue_.pop_front();
    robot_space_.notify_one();
    return true;
  }

  std::int64_t robotClockOffsetNs() const override { return offset_ns_; }
  long framesDropped() const override { return camera_->dropped(); }

  void stop() override {
    {
      std::lock_guard lock(mutex_);
      stop_ = true;
    }
    robot_ready_.notify_all();
    robot_space_.notify_all();
  }

  void rethrowProducerError() override {
    std::lock_guard lock(mutex_);
    if (error_) std::rethrow_exception(error_);
  }

 private:
  bool stopped() const {
    std::lock_guard lock(mutex_);
    return stop_;
  }

  /// Sleeps until camera-clock time t is due (in slices, so that stop() is seen); false if stopped.
  bool waitUntil(std::int64_t t_cam_ns) const {
    if (pacing_.as_fast_as_possible) return !stopped();
    const std::int64_t due = wall0_ns_ + (t_cam_ns - t0_ns_);
    for (;;) {
      if (stopped()) return false;
      const std::int64_t left = due - steadyNs();
      if (left <= 0) return true;
      std::this_thread::sleep_for(std::chrono::nanoseconds(std::min<std::int64_t>(left, 20'000'000)));
    }
  }

  void keepError() {
    std::lock_guard lock(mutex_);
    if (!error_) error_ = std::current_exception();
  }

  bool captureFrame(std::uint32_t i, GrayImage& image, std::int64_t& t_ns) {
    try {
      if (stopped()) return false;
      // The frame's time stamp, then wait for its exposure, then "read it out".
      const std::optional<std::int64_t> t = frame_.time_ns(i);
      if (!t || !waitUntil(*t)) return false;
      frame_.render(i, image);
      t_ns = *t;
      return true;
    } catch (...) {
      keepError();
      return false;
    }
  }

  void produceRobot() {
    try {
      for (std::int64_t j = 0;; ++j) {
        ArrivedRobotSample item;
        if (!robot_(j, item.sample)) break;
        if (!waitUntil(item.sample.t_ns + offset_ns_)) break;
        item.arrival_ns = steadyNs();
        std::unique_lock lock(mutex_);
        robot_space_.wait(lock, [&] {
          return stop_ ||
                 robot_queue_.size() < static_cast<std::size_t>(pacing_.robot_buffer_samples);
        });
        if (stop_) break;
        robot_queue_.push_back(item);
        robot_ready_.notify_one();
      }
    } catch (...) {
      keepError();
    }
    std::lock_guard lock(mutex_);
    robot_done_ = true;
    robot_ready_.notify_all();
  }

  CellPacing pacing_;
  std::int64_t t0_ns_, wall0_ns_, offset_ns_;
  FrameProducer frame_;
  RobotProducer robot_;
  mutable std::mutex mutex_;
  std::condition_variable robot_ready_, robot_space_;
  std::deque<ArrivedRobotSample> robot_queue_;
  bool robot_done_ = false;
  bool stop_ = false;
  std::exception_ptr error_;
  std::unique_ptr<pipeline::LiveSource> camera_;
  std::thread robot_thread_;
};

}  // namespace

std::unique_ptr<CellSource> makeTwinCellSource(sim::LiveCell& cell, const CellPacing& pacing) {
  const std::int64_t frames = cell.frameCount();
  const std::int64_t samples = cell.robotSampleCount();
  FrameProducer frame;
  frame.time_ns = [&cell, frames](std::int64_t i) -> std::optional<std::int64_t> {
    if (frames >= 0 && i >= frames) return std::nullopt;
    return cell.frameTimeNs(i);
  };
  frame.render = [&cell](std::int64_t i, GrayImage& image) { cell.renderFrame(i, image); };
  RobotProducer robot = [&cell, samples](std::int64_t j, calib::RobotSample& sample) {
    if (samples >= 0 && j >= samples) return false;
    sample = cell.robotSample(j);
    return true;
  };
  const calib::CameraModel& camera = cell.scenario().camera.model;
  return std::make_unique<PacedCellSource>(camera.width, camera.height, cell.startNs(),
                                           cell.robotClockOffsetNs(), std::move(frame),
                                           std::move(robot), pacing);
}

std::unique_ptr<CellSource> makeRecordingCellSource(const calib::ScanRecording& recording,
                                                    const CellPacing& pacing) {
  assert(recording.info.robot_scan_id);  // the caller checks, naming robot.csv
  auto reader = std::make_shared<calib::FrameReader>(recording);
  const std::int64_t frames = recording.info.frame_count;
  FrameProducer frame;
  frame.time_ns = [&recording, frames](std::int64_t i) -> std::optional<std::int64_t> {
    if (i >= frames) return std::nullopt;
    return recording.frame_t_ns[static_cast<std::size_t>(i)];
  };
  frame.render = [reader](std::int64_t i, GrayImage& image) {
    const ImageView view = reader->frame(static_cast<int>(i));
    for (int v = 0; v < view.height; ++v) {
      std::memcpy(image.row(v), view.row(v), static_cast<std::size_t>(view.width));
    }
  };
  RobotProducer robot = [&recording](std::int64_t j, calib::RobotSample& sample) {
    if (j >= static_cast<std::int64_t>(recording.robot.size())) return false;
    sample = recording.robot[static_cast<std::size_t>(j)];
    return true;
  };
  const std::int64_t t0 = recording.frame_t_ns.empty() ? 0 : recording.frame_t_ns.front();
  return std::make_unique<PacedCellSource>(recording.info.width, recording.info.height, t0,
                                           recording.info.robot_clock_offset_ns, std::move(frame),
                                           std::move(robot), pacing);
}

}  // namespace lscan::apps
