#pragma once
/// Where `lscan run` gets its two streams: camera frames (camera clock) and the robot stream with
/// the scan signal (robot clock), each produced on its own thread as a real cell delivers them.
/// Two sources: the live twin cell (sim/live_cell) and a scan recording with the scan_id column
/// (docs/formats.md, "Scan recording"), each replayed at its own rate or as fast as possible.
/// This is the only place where the twin meets the pipeline (a pipeline::LiveSource).

#include <cstdint>
#include <memory>

#include "calib/scan_recording.hpp"
#include "pipeline/frame_pipeline.hpp"
#include "sim/live_cell.hpp"

namespace lscan::apps {

/// One robot sample as it arrived.
struct ArrivedRobotSample {
  calib::RobotSample sample;  ///< robot clock
  std::int64_t arrival_ns = 0;  ///< steady clock when it was delivered
};

class CellSource {
 public:
  virtual ~CellSource() = default;
  /// The camera: next() blocks until a frame arrives; false once the stream has ended.
  virtual pipeline::FrameSource& frames() = 0;
  /// Blocks until the next robot sample; false once the robot stream has ended.
  virtual bool nextRobotSample(ArrivedRobotSample& out) = 0;
  virtual std::int64_t robotClockOffsetNs() const = 0;
  /// Camera frames dropped because the consumer was behind (OverflowPolicy::kDropOldest).
  virtual long framesDropped() const = 0;
  /// Ends both streams soon; next() and nextRobotSample() then return false.
  virtual void stop() = 0;
  /// An error the producers met (e.g. an unreadable PNG frame), rethrown here; call at the end.
  virtual void rethrowProducerError() = 0;
};

struct CellPacing {
  /// false: in real time (the streams' own time stamps, from now); true: as fast as the consumer
  /// takes them (the camera then blocks instead of dropping frames).
  bool as_fast_as_possible = false;
  int buffer_frames = 32;
  pipeline::OverflowPolicy overflow = pipeline::OverflowPolicy::kDropOldest;
  int robot_buffer_samples = 4096;  ///< robot samples waiting at most (the producer then waits)
};

/// The live twin cell; `cell` must outlive the source and is used by its threads only.
std::unique_ptr<CellSource> makeTwinCellSource(sim::LiveCell& cell, const CellPacing& pacing);

/// A recording; precondition: it has the scan_id column. `recording` must outlive the source.
std::unique_ptr<CellSource> makeRecordingCellSource(const calib::ScanRecording& recording,
                                                    const CellPacing& pacing);

}  // namespace lscan::apps
