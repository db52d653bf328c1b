#pragma once
/// The robot emulators' pacing (sim/rtde_server.*, sim/line_stream_server.*): the samples of a
/// source are sent in real time, the one with robot time t at steady time
/// epoch_steady_ns + (t - t0_robot_ns); epoch_steady_ns 0: from the first sample, now. A time line
/// that starts later (`deferred_epoch`, 0 until it is set: `lscan simulate cell
/// --start-when-streaming`) is waited for, serving the sockets, and then paced from. When the
/// source has no more samples, `ended` is set and the server keeps serving its sockets.

#include <atomic>
#include <chrono>
#include <cstdint>

namespace lscan::sim {

inline std::int64_t steadyClockNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

/// `source(j, sample)` fills sample j (false past the end); `serve_until(steady_ns)` serves the
/// sockets until then (or `stop`); `send(sample)` sends one. Returns when `stop` is set.
template <class Sample, class Source, class ServeUntil, class Send>
void paceSamples(Source& source, std::int64_t epoch_steady_ns, std::int64_t t0_robot_ns,
                 const std::atomic<bool>& stop, std::atomic<bool>& ended, ServeUntil serve_until,
                 Send send, const std::atomic<std::int64_t>* deferred_epoch = nullptr) {
  if (deferred_epoch != nullptr) {
    while (!stop && deferred_epoch->load() == 0) serve_until(steadyClockNs() + 20'000'000);
    epoch_steady_ns = deferred_epoch->load();
  }
  Sample s;
  std::int64_t j = 0;
  bool have = source(j, s);
  const bool epoch = epoch_steady_ns != 0;
  const std::int64_t wall0 = epoch ? epoch_steady_ns : steadyClockNs();
  const std::int64_t t0 = epoch ? t0_robot_ns : s.t_robot_ns;
  while (!stop) {
    if (!have) {
      ended = true;
      serve_until(steadyClockNs() + 50'000'000);
      continue;
    }
    serve_until(wall0 + (s.t_robot_ns - t0));
    if (stop) break;
    send(s);
    have = source(++j, s);
  }
}

}  // namespace lscan::sim
