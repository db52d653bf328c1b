#pragma once
/// The twin's camera as a GigE Vision device on loopback: Aravis' in-process fake camera
/// (ArvGvFakeCamera: real GVCP and GVSP on 127.0.0.1), whose fill callback renders the live twin
/// cell (sim/live_cell) at the moment each buffer is stamped. The fake camera stamps a buffer with
/// the host's realtime clock as it fills it; the twin is rendered at camera-clock time
///   T = cell.startNs() + (steady(stamp) - epoch_steady_ns) + exposure / 2,
/// i.e. the stamp is the exposure start on the cell's time line that began at epoch_steady_ns
/// (the same epoch the RTDE emulator paces the robot stream by, sim/rtde_server.hpp). A client
/// sets the frame rate, exposure and region as on any GenICam camera; the twin's image (its
/// camera's size) is written from the region's top-left corner, Mono8 or Mono16. Buffers stamped
/// before the epoch are black.

#include <atomic>
#include <cstdint>
#include <memory>
#include <string>

#include "sim/live_cell.hpp"

namespace lscan::sim {

struct FakeCameraOptions {
  std::string serial = "LSCAN-TWIN";  ///< the device id is then "Aravis-Fake-" + serial
  std::string interface_address = "127.0.0.1";
  /// When set, the epoch instead of the constructor's: 0 until the time line starts (buffers are
  /// black until then). Must outlive the camera.
  const std::atomic<std::int64_t>* deferred_epoch = nullptr;
  /// Share of the GVSP packets (leader, data, trailer) the camera does not send, [0, 1]: packet
  /// loss on the wire. Aravis' fake camera does not answer resend requests, so a frame that lost
  /// a packet stays incomplete.
  double gvsp_lost_ratio = 0.0;
};

class TwinFakeCamera {
 public:
  /// Starts serving. `cell` must outlive the camera and is rendered on the camera's thread only.
  /// Throws std::runtime_error when the fake camera cannot start (GVCP port 3956 taken).
  TwinFakeCamera(LiveCell& cell, std::int64_t epoch_steady_ns, const FakeCameraOptions& options);
  ~TwinFakeCamera();
  TwinFakeCamera(const TwinFakeCamera&) = delete;
  TwinFakeCamera& operator=(const TwinFakeCamera&) = delete;

  std::string deviceId() const;
  /// Buffers rendered so far (each one the twin at its own time).
  long framesRendered() const;
  /// Buffers filled so far, black ones included: > 0 once a client has started acquisition.
  long buffersFilled() const;
  /// The camera goes off the network (its GigE Vision device is destroyed: control and stream
  /// stop) and, with powerOn(), comes back as a camera that has just started (its settings at
  /// their defaults) under the same id. A fault for tests. Throws std::runtime_error when it
  /// cannot start again.
  void powerOff();
  void powerOn();
  /// The camera's region shrinks to `width` x `height` while it streams, as when another GenICam
  /// client (or the camera's own web page) writes its Width and Height registers: the next
  /// buffers carry the new size (in the payload the stream was started with). Only a smaller or
  /// equal region (Aravis' fake camera sends a larger one only after its stream restarts); throws
  /// std::invalid_argument otherwise, std::runtime_error while powered off. A fault for tests.
  void shrinkRegion(int width, int height);
  /// The region's size in the camera's registers now.
  int regionWidth() const;
  int regionHeight() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace lscan::sim
