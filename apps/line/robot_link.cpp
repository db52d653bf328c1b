#include "apps/line/robot_link.hpp"

#include <algorithm>
#include <chrono>
#include <condition_variable>
#include <cstdio>
#include <deque>
#include <mutex>
#include <thread>

#include "apps/line/clock_fit.hpp"
#include "apps/line/net_socket.hpp"

namespace lscan::apps {
namespace {

std::int64_t steadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

}  // namespace

const char* toString(LinkState state) {
  switch (state) {
    case LinkState::kConnecting:
      return "connecting";
    case LinkState::kConnected:
      return "connected";
    case LinkState::kRetrying:
      return "retrying";
    case LinkState::kStopped:
      return "stopped";
  }
  return "?";
}

struct RobotLink::Impl {
  std::unique_ptr<RobotProtocol> protocol;
  RobotLinkOptions options;
  Log log;
  std::string what;
  OnlineClockFit fit;

  mutable std::mutex mutex;
  std::condition_variable ready;
  std::condition_variable wake;  // stop() during a back-off
  std::deque<LinkedRobotSample> queue;
  RobotLinkStats stats;
  bool stop = false;
  std::thread thread;

  Impl(std::unique_ptr<RobotProtocol> p, const RobotLinkOptions& o, Log l)
      : protocol(std::move(p)),
        options(o),
        log(std::move(l)),
        what(protocol->describe()),
        fit(o.fit_window) {}

  void say(const std::string& line) const {
    if (log) log("robot " + what + ": " + line);
  }

  bool stopping() const {
    std::lock_guard lock(mutex);
    return stop;
  }

  void setState(LinkState s, double retry_in_s = 0.0) {
    std::lock_guard lock(mutex);
    stats.state = s;
    stats.retry_in_s = retry_in_s;
  }

  /// Sleeps for the back-off unless stopped first; false if stopped.
  bool backOff(int ms) {
    std::unique_lock lock(mutex);
    return !wake.wait_for(lock, std::chrono::milliseconds(ms), [&] { return stop; });
  }

  void run() {
    int backoff_ms = options.backoff_initial_ms;
    bool have_last = false;
    std::int64_t last_robot_ns = 0, last_host_ns = 0;
    std::int64_t last_arrival_ns = 0;  // of the last sample taken
    std::int64_t last_step_ns = 0;     // robot time between the last two samples taken
    bool have_behind = false;          // the last sample was dropped as behind the one before
    std::int64_t behind_robot_ns = 0;
    while (!stopping()) {
      setState(LinkState::kConnecting);
      try {
        protocol->open(options.connect_timeout_ms);
      } catch (const std::exception& e) {
        {
          std::lock_guard lock(mutex);
          ++stats.connect_failures;
          stats.last_error = e.what();
        }
        setState(LinkState::kRetrying, backoff_ms * 1e-3);
        say(std::string("cannot connect (") + e.what() + "), retrying in " +
            std::to_string(backoff_ms) + " ms");
        if (!backOff(backoff_ms)) break;
        backoff_ms = std::min(2 * backoff_ms, options.backoff_max_ms);
        continue;
      }
      {
        std::lock_guard lock(mutex);
        ++stats.connects;
      }
      setState(LinkState::kConnected);
      say("connected");
      bool first_of_connection = true;
      std::int64_t last_sample_ns = steadyNs();
      bool in_stall = false;
      std::string lost_reason;
      while (!stopping()) {
        DeviceRobotSample d;
        ProtocolRead r;
        try {
          r = protocol->read(d, std::max(1, std::min(options.stall_ms, 50)));
        } catch (const std::exception& e) {
          lost_reason = e.what();
          break;
        }
        const std::int64_t now = steadyNs();
        if (r.status == ReadStatus::kClosed) {
          lost_reason = "closed by the robot";
          break;
        }
        if (r.status == ReadStatus::kTimeout) {
          if (!in_stall && now - last_sample_ns >= std::int64_t{options.stall_ms} * 1'000'000) {
            in_stall = true;
            long n;
            {
              std::lock_guard lock(mutex);
              n = ++stats.stalls;
            }
            say("stalled: no sample for " + std::to_string(options.stall_ms) + " ms (stall " +
                std::to_string(n) + ")");
          }
          continue;
        }
        if (r.status == ReadStatus::kMalformed) {
          long n;
          {
            std::lock_guard lock(mutex);
            n = ++stats.malformed;
          }
          if (n <= options.log_malformed) say("malformed sample: " + r.reason);
          continue;
        }
        last_sample_ns = now;
        if (in_stall) say("stream resumed");
        in_stall = false;
        // A robot clock stepped back while connected (set by hand, by NTP): a sample behind the
        // last one is dropped as out of order, but when the next one goes on from it (a step of
        // at most a few sample periods) the clock has jumped: the fit starts again from these.
        bool jumped_back = false;
        if (have_last && d.t_robot_ns <= last_robot_ns && !first_of_connection && have_behind &&
            d.t_robot_ns > behind_robot_ns &&
            d.t_robot_ns - behind_robot_ns <= 4 * std::max<std::int64_t>(last_step_ns, 1'000'000)) {
          jumped_back = true;
        }
        if (have_last && d.t_robot_ns <= last_robot_ns && !jumped_back) {
          if (first_of_connection) {
            // A reconnected robot whose clock started again (a restarted controller).
            fit.reset();
            have_last = false;
            std::lock_guard lock(mutex);
            ++stats.clock_restarts;
          } else {
            long n;
            {
              std::lock_guard lock(mutex);
              n = ++stats.backwards;
            }
            if (n <= options.log_malformed) {
              say("time going backwards: " + std::to_string(d.t_robot_ns) + " ns after " +
                  std::to_string(last_robot_ns) + " ns (sample dropped)");
            }
            have_behind = true;
            behind_robot_ns = d.t_robot_ns;
            continue;
          }
        }
        // A robot clock stepped forward: its time advanced by more than the host's clock did
        // since the last sample, beyond what a delay explains (samples that queued in transit
        // arrive closer together, never further apart than their own times; a stall of the
        // stream advances both). Four sample periods, and the fit's jitter, are allowed; the
        // period is the last step between two samples (none yet: no jump is told).
        const bool jumped_forward =
            have_last && !first_of_connection && last_step_ns > 0 && d.t_robot_ns > last_robot_ns &&
            (d.t_robot_ns - last_robot_ns) - (now - last_arrival_ns) >
                std::max<std::int64_t>(4 * std::max<std::int64_t>(last_step_ns, 1'000'000),
                                       static_cast<std::int64_t>(8.0 * fit.residualRmsNs()));
        if (jumped_back || jumped_forward) {
          // The robot time it shows minus the one it would show without the jump.
          const std::int64_t jump_ns = d.t_robot_ns - last_robot_ns - (now - last_arrival_ns);
          fit.reset();
          long n;
          {
            std::lock_guard lock(mutex);
            n = ++stats.clock_jumps;
          }
          char by[32];
          std::snprintf(by, sizeof by, "%+.1f s", static_cast<double>(jump_ns) * 1e-9);
          say(std::string("the robot's clock jumped by ") + by + " (jump " + std::to_string(n) +
              "): its clock fit starts again");
        } else if (have_last && d.t_robot_ns > last_robot_ns) {
          last_step_ns = d.t_robot_ns - last_robot_ns;
        }
        have_behind = false;
        last_arrival_ns = now;
        first_of_connection = false;
        backoff_ms = options.backoff_initial_ms;
        LinkedRobotSample s;
        s.t_robot_ns = d.t_robot_ns;
        s.arrival_ns = now;
        s.sample.T_base_end = d.T_base_end;
        s.sample.scan_id = d.scan_id;
        if (options.clock == RobotClockMode::kFit) {
          fit.add(d.t_robot_ns, now);
          s.sample.t_ns = fit.toHostNs(d.t_robot_ns);
        } else {
          s.sample.t_ns = d.t_robot_ns + options.clock_offset_ns;
        }
        // A refit may move the mapping back by less than the delay's jitter: the host times the
        // line sees stay strictly increasing.
        if (have_last && s.sample.t_ns <= last_host_ns) s.sample.t_ns = last_host_ns + 1;
        have_last = true;
        last_robot_ns = d.t_robot_ns;
        last_host_ns = s.sample.t_ns;
        {
          std::lock_guard lock(mutex);
          if (queue.size() >= static_cast<std::size_t>(options.queue_samples)) {
            queue.pop_front();
            ++stats.queue_dropped;
          }
          queue.push_back(s);
          ++stats.samples;
          stats.fit_residual_us = fit.residualRmsNs() * 1e-3;
          stats.drift_ppm = fit.driftPpm();
          stats.clock_offset_ns = s.sample.t_ns - d.t_robot_ns;
        }
        ready.notify_one();
      }
      protocol->close();
      if (stopping()) break;
      {
        std::lock_guard lock(mutex);
        ++stats.lost;
        stats.last_error = lost_reason;
      }
      setState(LinkState::kRetrying, backoff_ms * 1e-3);
      say("connection lost (" + lost_reason + "), reconnecting in " + std::to_string(backoff_ms) +
          " ms");
      if (!backOff(backoff_ms)) break;
      backoff_ms = std::min(2 * backoff_ms, options.backoff_max_ms);
    }
    protocol->close();
    setState(LinkState::kStopped);
    ready.notify_all();
  }
};

RobotLink::RobotLink(std::unique_ptr<RobotProtocol> protocol, const RobotLinkOptions& options,
                     Log log)
    : impl_(std::make_unique<Impl>(std::move(protocol), options, std::move(log))) {
  impl_->thread = std::thread([this] { impl_->run(); });
}

RobotLink::~RobotLink() {
  stop();
  impl_->thread.join();
}

bool RobotLink::next(LinkedRobotSample& out) {
  std::unique_lock lock(impl_->mutex);
  impl_->ready.wait(lock, [&] { return !impl_->queue.empty() || impl_->stop; });
  if (impl_->stop) return false;
  out = impl_->queue.front();
  impl_->queue.pop_front();
  return true;
}

bool RobotLink::next(LinkedRobotSample& out, int timeout_ms) {
  std::unique_lock lock(impl_->mutex);
  if (!impl_->ready.wait_for(lock, std::chrono::milliseconds(timeout_ms),
                             [&] { return !impl_->queue.empty() || impl_->stop; })) {
    return false;
  }
  if (impl_->stop) return false;
  out = impl_->queue.front();
  impl_->queue.pop_front();
  return true;
}

void RobotLink::stop() {
  {
    std::lock_guard lock(impl_->mutex);
    impl_->stop = true;
  }
  impl_->ready.notify_all();
  impl_->wake.notify_all();
}

RobotLinkStats RobotLink::stats() const {
  std::lock_guard lock(impl_->mutex);
  return impl_->stats;
}

std::string RobotLink::describe() const { return impl_->what; }

std::string robotLinkStatsLine(const std::string& what, const RobotLinkStats& s) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "robot %s: %s, %ld samples, %ld connects (%ld failed, %ld lost), %ld stalls, "
                "%ld backwards, %ld clock jumps, %ld malformed, %ld dropped, clock fit residual "
                "%.1f us, drift %.2f ppm",
                what.c_str(), toString(s.state), s.samples, s.connects, s.connect_failures, s.lost,
                s.stalls, s.backwards, s.clock_jumps, s.malformed, s.queue_dropped,
                s.fit_residual_us, s.drift_ppm);
  return buf;
}

}  // namespace lscan::apps
