#pragma once
/// The robot stream as the line has received it so far, and which scan a frame belongs to
/// (docs/formats.md, "The scan signal"): a frame at camera-clock time t belongs to scan k when the
/// robot samples on both sides of t carry k; otherwise to none. Frames are cut into parts by this
/// signal alone, never by their images. Memory stays bounded: old samples are forgotten.

#include <cstdint>
#include <deque>
#include <vector>

#include "calib/scan_recording.hpp"

namespace lscan::apps {

class ScanSignal {
 public:
  explicit ScanSignal(std::int64_t robot_clock_offset_ns) : offset_ns_(robot_clock_offset_ns) {}

  /// Appends a sample (robot clock) that arrived at steady-clock time arrival_ns. Precondition:
  /// times strictly increasing.
  void add(const calib::RobotSample& sample, std::int64_t arrival_ns);
  /// No more samples will come.
  void end() { ended_ = true; }
  bool ended() const { return ended_; }
  /// Whether the scan a frame at t belongs to is decided: a sample at or after t has arrived, or
  /// the stream has ended.
  bool covers(std::int64_t t_cam_ns) const;

  /// The scan of a frame at camera-clock time t: kNoScan unless the samples on both sides of t
  /// carry the same id (a frame exactly on a sample takes that sample and the next).
  std::int32_t scanAt(std::int64_t t_cam_ns) const;

  /// The samples of scan `id` received so far, with one more on each side when present (the
  /// interpolation's neighbours), in order, robot clock. Clears `out` first.
  void samplesOf(std::int32_t id, std::vector<calib::RobotSample>& out) const;

  /// Steady-clock arrival of the first sample after scan `id` that carries another value: when
  /// the robot said the sweep had ended; -1 if it has not arrived.
  std::int64_t endArrivalNs(std::int32_t id) const;

  /// Forgets samples before camera-clock time t (keeping the one just before it).
  void forgetBefore(std::int64_t t_cam_ns);

  std::size_t size() const { return samples_.size(); }
  std::int64_t robotClockOffsetNs() const { return offset_ns_; }

 private:
  struct Entry {
    calib::RobotSample sample;
    std::int64_t t_cam_ns = 0;
    std::int64_t arrival_ns = 0;
  };
  /// Index of the last sample with t_cam <= t, or -1.
  long lastAtOrBefore(std::int64_t t_cam_ns) const;

  std::int64_t offset_ns_ = 0;
  std::deque<Entry> samples_;
  bool ended_ = false;
};

}  // namespace lscan::apps
