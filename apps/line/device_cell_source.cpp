#include "apps/line/device_cell_source.hpp"

#include <cassert>
#include <chrono>
#include <condition_variable>
#include <mutex>
#include <optional>
#include <thread>

#include "apps/line/genicam_source.hpp"
#include "apps/line/line_stream.hpp"
#include "apps/line/robot_link.hpp"
#include "apps/line/rtde_client.hpp"

namespace lscan::apps {

std::unique_ptr<RobotProtocol> makeRobotProtocol(const RobotConfig& robot) {
  assert(robot.type != RobotType::kTwin);
  if (robot.type == RobotType::kRtde) return std::make_unique<RtdeClient>(robot.rtde);
  return std::make_unique<LineStreamClient>(robot.line);
}

namespace {

/// A stop request the line has not acted on this long (it waits for a device) ends the streams.
constexpr auto kGraceAfterGiveUp = std::chrono::seconds(5);

class DeviceCellSource : public CellSource {
 public:
  DeviceCellSource(const CameraConfig& camera, const RobotConfig& robot, double interval_s,
                   std::function<void(const std::string&)> log, std::function<bool()> give_up)
      : log_(std::move(log)), give_up_(std::move(give_up)),
        camera_(std::make_unique<GenicamSource>(camera.genicam, log_)),
        robot_(std::make_unique<RobotLink>(makeRobotProtocol(robot), robot.link, log_)) {
    // One watcher: the devices' statistics every interval, and the give-up condition (a camera
    // that delivers nothing must not hold the line past a stop request).
    watcher_ = std::thread([this, interval_s] {
      const auto period = std::chrono::duration<double>(interval_s > 0.0 ? interval_s : 1e9);
      auto next_stats = std::chrono::steady_clock::now() + period;
      std::optional<std::chrono::steady_clock::time_point> give_up_since;
      std::unique_lock lock(mutex_);
      while (!cv_.wait_for(lock, std::chrono::milliseconds(100), [&] { return stopped_; })) {
        if (give_up_ && !give_up_since && give_up_()) give_up_since = std::chrono::steady_clock::now();
        if (give_up_since && std::chrono::steady_clock::now() - *give_up_since > kGraceAfterGiveUp) {
          if (log_) log_("the line did not stop within 5 s of the request: ending the devices' streams");
          give_up_since.reset();
          give_up_ = {};
          lock.unlock();
          camera_->stop();
          robot_->stop();
          lock.lock();
        }
        if (log_ && interval_s > 0.0 && std::chrono::steady_clock::now() >= next_stats) {
          next_stats += std::chrono::duration_cast<std::chrono::steady_clock::duration>(period);
          log_(genicamStatsLine(camera_->stats()));
          log_(robotLinkStatsLine(robot_->describe(), robot_->stats()));
        }
      }
    });
  }

  ~DeviceCellSource() override {
    stop();
    watcher_.join();
  }

  pipeline::FrameSource& frames() override { return *camera_; }

  bool nextRobotSample(ArrivedRobotSample& out) override {
    LinkedRobotSample s;
    for (;;) {
      if (robot_->next(s, 100)) break;
      if (robot_->stats().state == LinkState::kStopped) return false;
      if (give_up_ && give_up_()) return false;
    }
    out.sample = s.sample;  // host clock
    out.arrival_ns = s.arrival_ns;
    return true;
  }

  std::int64_t robotClockOffsetNs() const override { return 0; }
  long framesDropped() const override { return camera_->stats().dropped; }

  void stop() override {
    bool first = false;
    {
      std::lock_guard lock(mutex_);
      first = !stopped_;
      stopped_ = true;
    }
    cv_.notify_all();
    camera_->stop();
    robot_->stop();
    // What each device counted over the whole run (faults included), once.
    if (first && log_) {
      log_("at the end: " + genicamStatsLine(camera_->stats()));
      log_("at the end: " + robotLinkStatsLine(robot_->describe(), robot_->stats()));
    }
  }

  void rethrowProducerError() override {}

 private:
  std::function<void(const std::string&)> log_;
  std::function<bool()> give_up_;
  std::unique_ptr<GenicamSource> camera_;
  std::unique_ptr<RobotLink> robot_;
  std::mutex mutex_;
  std::condition_variable cv_;
  bool stopped_ = false;
  std::thread watcher_;
};

}  // namespace

std::unique_ptr<CellSource> makeDeviceCellSource(const CameraConfig& camera,
                                                 const RobotConfig& robot, double stats_interval_s,
                                                 std::function<void(const std::string&)> log,
                                                 std::function<bool()> give_up) {
  return std::make_unique<DeviceCellSource>(camera, robot, stats_interval_s, std::move(log),
                                            std::move(give_up));
}

}  // namespace lscan::apps
