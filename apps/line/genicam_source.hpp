#pragma once
/// A GenICam camera (GigE Vision or USB3 Vision) through Aravis 0.8 as a pipeline::FrameSource:
/// the only file pair of lscan that includes arv.h. It opens the camera by id (Aravis' device id
/// vendor-model-serial, the serial number or the IP address; empty: the first camera), sets
/// PixelFormat, the region of interest, exposure, gain, frame rate and trigger mode, reads every
/// setting back (settings()), and streams into a pool of buffers allocated once (Aravis' buffers
/// are pushed back after each frame is converted into the live source's ring). A setting the
/// camera lacks is a CameraError naming the feature.
///
/// Frame times (docs/formats.md, "Device clocks"): the camera's time stamp of each buffer (GigE
/// Vision ticks, converted by Aravis with GevTimestampTickFrequency; the buffer's system time
/// stamp where the device gives none) is mapped onto the host's steady clock, by an online fit of
/// offset and drift against the frames' arrivals (apps/line/clock_fit.hpp) minus the configured
/// latency the fit cannot see, or by a configured offset; Frame::t_ns is then the exposure
/// mid-time: + exposure / 2 when the camera stamps the exposure start.
///
/// Faults are counted, never fatal: incomplete buffers (missing packets, after resends), resent
/// packets, timeouts, frames of another size than the one set (dropped, and the camera set up
/// again as configured), frames dropped because the line was behind; a camera that stops delivering for lost_after_ms or whose control
/// connection is lost is closed and opened again with exponential back-off, and the stream goes on.

#include <cstdint>
#include <functional>
#include <memory>
#include <stdexcept>
#include <string>
#include <vector>

#include "apps/line/mono_pixels.hpp"
#include "pipeline/frame_pipeline.hpp"

namespace lscan::apps {

/// A camera that cannot be opened or set up as configured (message names the feature).
struct CameraError : std::runtime_error {
  using std::runtime_error::runtime_error;
};

enum class TriggerMode : std::uint8_t {
  kFreeRun,   ///< the camera's own frame rate (AcquisitionFrameRate)
  kSoftware,  ///< lscan sends TriggerSoftware at frame_rate_hz
  kLine,      ///< a hardware line (trigger_line, e.g. "Line1"), e.g. the robot's or an encoder's
};

enum class CameraClockMode : std::uint8_t {
  kFit,     ///< host = fit of (stamp, arrival) - latency_us
  kOffset,  ///< host = stamp + offset_ns (a camera stamping with the host's steady clock)
  /// The camera stamps on the host's realtime clock (+ offset_ns): a PTP-synchronised camera
  /// (TAI: offset -37 s) with the host's clock disciplined to the same master, or Aravis' fake
  /// camera (g_get_real_time). Converted to the steady clock at the frame's arrival.
  kRealtime,
};

/// Where in the exposure the camera's time stamp is.
enum class StampPoint : std::uint8_t { kExposureStart, kExposureMid, kExposureEnd };

struct GenicamOptions {
  std::string id;  ///< empty: the first camera Aravis finds
  MonoFormat pixel_format = MonoFormat::kMono8;
  int roi_x = 0, roi_y = 0;
  int width = 0, height = 0;  ///< 0: the sensor's size minus the offsets
  double exposure_us = 0.0;   ///< 0: as the camera is set
  double gain = -1.0;         ///< < 0: as the camera is set (the camera's unit, usually dB)
  double frame_rate_hz = 0.0; ///< free run: AcquisitionFrameRate (0: as set); software: trigger rate
  TriggerMode trigger = TriggerMode::kFreeRun;
  std::string trigger_line = "Line1";
  int buffers = 16;              ///< Aravis stream buffers
  int ring_frames = 32;          ///< converted frames waiting for the line at most
  pipeline::OverflowPolicy overflow = pipeline::OverflowPolicy::kDropOldest;
  int timeout_ms = 1000;         ///< waiting for one buffer
  int lost_after_ms = 3000;      ///< no frame for this long: reopen the camera
  int backoff_initial_ms = 200;
  int backoff_max_ms = 5000;
  bool packet_resend = true;     ///< GigE Vision: ask for missing packets again
  /// GigE Vision: let Aravis read the stream from a packet socket (AF_PACKET, needs CAP_NET_RAW)
  /// instead of a UDP socket, where it can.
  bool packet_socket = true;
  CameraClockMode clock = CameraClockMode::kFit;
  std::int64_t clock_offset_ns = 0;  ///< kOffset, kRealtime
  double latency_us = 0.0;           ///< kFit: stamp -> arrival of the fastest frames
  StampPoint stamp = StampPoint::kExposureStart;
  int fit_window = 2000;
};

/// What the camera reports after set-up (read back, not what was asked).
struct GenicamSettings {
  std::string vendor, model, serial, device_id, address;
  std::string pixel_format;
  int roi_x = 0, roi_y = 0, width = 0, height = 0;
  double exposure_us = 0.0;  ///< 0: not available
  double gain = 0.0;
  double frame_rate_hz = 0.0;
  std::string trigger;  ///< "free_run", "software" or the line
  int buffers = 0;
  std::size_t payload_bytes = 0;
};

struct GenicamStats {
  std::string state = "connecting";  ///< connecting, streaming, retrying
  long frames = 0;       ///< complete frames delivered to the ring
  long incomplete = 0;   ///< buffers that stayed incomplete (missing packets, aborted)
  long timeouts = 0;     ///< waits of timeout_ms without a buffer
  long size_changes = 0; ///< frames of another size than set (dropped)
  long dropped = 0;      ///< frames dropped because the line was behind
  long reconnects = 0;   ///< camera opened again after a loss
  long open_failures = 0;
  std::uint64_t resent_packets = 0, missing_packets = 0;
  double fit_residual_us = 0.0;
  double drift_ppm = 0.0;
  std::string last_error;
};

/// One camera Aravis can see.
struct CameraInfo {
  std::string device_id, vendor, model, serial, address, protocol;
};
/// Every camera on every interface (GigE Vision discovery, USB3 Vision).
std::vector<CameraInfo> listGenicamCameras();

class GenicamSource : public pipeline::FrameSource {
 public:
  using Log = std::function<void(const std::string& line)>;
  /// Opens and sets up the camera now (throws CameraError when it cannot: wrong id, a missing
  /// feature, a value the camera refuses); acquisition starts at the first next().
  explicit GenicamSource(const GenicamOptions& options, Log log = {});
  ~GenicamSource() override;
  GenicamSource(const GenicamSource&) = delete;
  GenicamSource& operator=(const GenicamSource&) = delete;

  bool next(pipeline::Frame& frame) override;
  bool stableViews() const override { return false; }
  pipeline::FrameSize frameSizeHint() const override;

  /// Ends the stream: next() returns false soon.
  void stop();
  const GenicamSettings& settings() const;
  GenicamStats stats() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

/// "camera Aravis-Fake-GV01 (127.0.0.1): Mono8 1280x1024+0+0, exposure 500 us, ..." on one line.
std::string genicamSettingsLine(const GenicamSettings& s);
std::string genicamStatsLine(const GenicamStats& s);

}  // namespace lscan::apps
