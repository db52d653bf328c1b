// The one file of lscan that includes Aravis (GenICam: GigE Vision, USB3 Vision).
#include "apps/line/genicam_source.hpp"

#include <arv.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <mutex>
#include <thread>

#include "apps/line/clock_fit.hpp"

namespace lscan::apps {
namespace {

std::int64_t steadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}

/// Throws CameraError "what: <Aravis' message>" when `error` is set (and frees it).
void check(GError* error, const std::string& what) {
  if (error == nullptr) return;
  const std::string message = what + ": " + error->message;
  g_error_free(error);
  throw CameraError(message);
}

std::string text(const char* s) { return s != nullptr ? s : ""; }

/// The host's steady time of a CLOCK_REALTIME time stamp (Aravis' buffer system time stamps).
std::int64_t realtimeToSteadyNs(std::int64_t realtime_ns) {
  const auto real = std::chrono::duration_cast<std::chrono::nanoseconds>(
                        std::chrono::system_clock::now().time_since_epoch())
                        .count();
  return realtime_ns - real + steadyNs();
}

}  // namespace

std::vector<CameraInfo> listGenicamCameras() {
  arv_update_device_list();
  std::vector<CameraInfo> cameras;
  const unsigned n = arv_get_n_devices();
  for (unsigned i = 0; i < n; ++i) {
    cameras.push_back({text(arv_get_device_id(i)), text(arv_get_device_vendor(i)),
                       text(arv_get_device_model(i)), text(arv_get_device_serial_nbr(i)),
                       text(arv_get_device_address(i)), text(arv_get_device_protocol(i))});
  }
  return cameras;
}

struct GenicamSource::Impl {
  GenicamOptions options;
  Log log;
  GenicamSettings settings;
  OnlineClockFit fit;

  ArvCamera* camera = nullptr;
  ArvStream* stream = nullptr;
  bool acquiring = false;
  std::atomic<bool> stop{false};
  std::atomic<bool> control_lost{false};
  std::int64_t last_frame_ns = 0;
  std::int64_t waited_ns = 0;
  std::int64_t next_trigger_ns = 0;
  int backoff_ms = 0;
  std::uint64_t resent_before = 0, missing_before = 0;  // of the streams closed so far

  mutable std::mutex mutex;
  GenicamStats stats;
  std::unique_ptr<pipeline::LiveSource> live;
  int ring_width = 0, ring_height = 0;  ///< the size of the line's frames, from the first opening

  Impl(const GenicamOptions& o, Log l)
      : options(o), log(std::move(l)), fit(o.fit_window), backoff_ms(o.backoff_initial_ms) {}

  void say(const std::string& line) const {
    if (log) log("camera " + (settings.device_id.empty() ? options.id : settings.device_id) +
                 ": " + line);
  }

  static void onControlLost(ArvDevice*, gpointer self) {
    static_cast<Impl*>(self)->control_lost = true;
  }

  /// Opens the camera and applies every setting; reads them back into `settings`.
  void open() {
    GError* e = nullptr;
    // Aravis opens by device id (or physical id, address); a serial number is looked up in the
    // device list when that fails.
    const char* name = options.id.empty() ? nullptr : options.id.c_str();
    camera = arv_camera_new(name, &e);
    if (camera == nullptr && name != nullptr) {
      for (const CameraInfo& c : listGenicamCameras()) {
        if (c.serial != options.id) continue;
        g_clear_error(&e);
        camera = arv_camera_new(c.device_id.c_str(), &e);
        break;
      }
    }
    check(e, "cannot open camera '" + (options.id.empty() ? std::string("(first)") : options.id) +
                 "'");
    if (camera == nullptr) throw CameraError("no camera '" + options.id + "' found");
    control_lost = false;
    g_signal_connect(arv_camera_get_device(camera), "control-lost", G_CALLBACK(onControlLost),
                     this);
    GenicamSettings s;
    s.vendor = text(arv_camera_get_vendor_name(camera, nullptr));
    s.model = text(arv_camera_get_model_name(camera, nullptr));
    s.serial = text(arv_camera_get_device_serial_number(camera, nullptr));
    s.device_id = text(arv_camera_get_device_id(camera, nullptr));
    if (ARV_IS_GV_DEVICE(arv_camera_get_device(camera))) {
      GSocketAddress* a =
          arv_gv_device_get_device_address(ARV_GV_DEVICE(arv_camera_get_device(camera)));
      if (a != nullptr && G_IS_INET_SOCKET_ADDRESS(a)) {
        gchar* str = g_inet_address_to_string(
            g_inet_socket_address_get_address(G_INET_SOCKET_ADDRESS(a)));
        s.address = text(str);
        g_free(str);
      }
    }

    // The camera that answers must be the one asked for: GigE Vision's control port is one per
    // address, so another camera bound there first answers in its place (an id given as an
    // address is whatever answers at it).
    const bool id_is_address =
        !options.id.empty() &&
        options.id.find_first_not_of("0123456789.") == std::string::npos;
    const std::string aravis_id = s.vendor + "-" + s.model + "-" + s.serial;  // Aravis' device id
    if (!options.id.empty() && !id_is_address && s.device_id != options.id &&
        s.serial != options.id && aravis_id != options.id) {
      throw CameraError("asked for camera '" + options.id + "', camera '" + aravis_id +
                        "' answered" +
                        (s.address.empty() ? "" : " at " + s.address) +
                        " (another camera holds GigE Vision's control port there?)");
    }

    // PixelFormat: a clear error listing what the camera has.
    const std::string format(toString(options.pixel_format));
    arv_camera_set_pixel_format_from_string(camera, format.c_str(), &e);
    if (e != nullptr) {
      g_error_free(e);
      e = nullptr;
      guint n = 0;
      const char** names = arv_camera_dup_available_pixel_formats_as_strings(camera, &n, nullptr);
      std::string available;
      for (guint i = 0; i < n && names != nullptr; ++i) available += std::string(" ") + names[i];
      g_free(names);
      throw CameraError("PixelFormat " + format + " is not available (the camera has:" +
                        available + ")");
    }
    s.pixel_format = text(arv_camera_get_pixel_format_as_string(camera, nullptr));
    if (s.pixel_format != format) {
      throw CameraError("PixelFormat: set " + format + ", the camera reports " + s.pixel_format);
    }

    // Region of interest.
    gint sensor_w = 0, sensor_h = 0;
    arv_camera_get_sensor_size(camera, &sensor_w, &sensor_h, &e);
    check(e, "SensorWidth/SensorHeight");
    const int w = options.width > 0 ? options.width : sensor_w - options.roi_x;
    const int h = options.height > 0 ? options.height : sensor_h - options.roi_y;
    if (w <= 0 || h <= 0 || options.roi_x + w > sensor_w || options.roi_y + h > sensor_h) {
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "region of interest %dx%d+%d+%d does not fit the sensor (%dx%d)", w, h,
                    options.roi_x, options.roi_y, sensor_w, sensor_h);
      throw CameraError(buf);
    }
    arv_camera_set_region(camera, options.roi_x, options.roi_y, w, h, &e);
    check(e, "region of interest (OffsetX/OffsetY/Width/Height)");
    arv_camera_get_region(camera, &s.roi_x, &s.roi_y, &s.width, &s.height, &e);
    check(e, "region of interest");
    if (s.roi_x != options.roi_x || s.roi_y != options.roi_y || s.width != w || s.height != h) {
      char buf[200];
      std::snprintf(buf, sizeof buf,
                    "region of interest: set %dx%d+%d+%d, the camera gives %dx%d+%d+%d (check the "
                    "sensor's size %dx%d and the increments)",
                    w, h, options.roi_x, options.roi_y, s.width, s.height, s.roi_x, s.roi_y,
                    sensor_w, sensor_h);
      throw CameraError(buf);
    }

    // Exposure and gain.
    const bool has_exposure = arv_camera_is_exposure_time_available(camera, nullptr);
    if (options.exposure_us > 0.0) {
      if (!has_exposure) throw CameraError("the camera has no ExposureTime feature");
      arv_camera_set_exposure_time(camera, options.exposure_us, &e);
      check(e, "ExposureTime " + std::to_string(options.exposure_us) + " us");
    }
    if (has_exposure) s.exposure_us = arv_camera_get_exposure_time(camera, nullptr);
    const bool has_gain = arv_camera_is_gain_available(camera, nullptr);
    if (options.gain >= 0.0) {
      if (!has_gain) throw CameraError("the camera has no Gain feature");
      arv_camera_set_gain(camera, options.gain, &e);
      check(e, "Gain " + std::to_string(options.gain));
    }
    if (has_gain) s.gain = arv_camera_get_gain(camera, nullptr);

    // Trigger and frame rate.
    arv_camera_set_acquisition_mode(camera, ARV_ACQUISITION_MODE_CONTINUOUS, &e);
    check(e, "AcquisitionMode Continuous");
    switch (options.trigger) {
      case TriggerMode::kFreeRun:
        arv_camera_clear_triggers(camera, &e);
        check(e, "TriggerMode Off");
        s.trigger = "free_run";
        if (options.frame_rate_hz > 0.0) {
          if (!arv_camera_is_frame_rate_available(camera, nullptr)) {
            throw CameraError("the camera has no AcquisitionFrameRate feature");
          }
          arv_camera_set_frame_rate(camera, options.frame_rate_hz, &e);
          check(e, "AcquisitionFrameRate " + std::to_string(options.frame_rate_hz));
        }
        if (arv_camera_is_frame_rate_available(camera, nullptr)) {
          s.frame_rate_hz = arv_camera_get_frame_rate(camera, nullptr);
        }
        break;
      case TriggerMode::kSoftware:
        if (!arv_camera_is_software_trigger_supported(camera, nullptr)) {
          throw CameraError("the camera has no TriggerSoftware feature");
        }
        arv_camera_set_trigger(camera, "Software", &e);
        check(e, "TriggerSource Software");
        s.trigger = "software";
        s.frame_rate_hz = options.frame_rate_hz;
        break;
      case TriggerMode::kLine:
        arv_camera_set_trigger(camera, options.trigger_line.c_str(), &e);
        check(e, "TriggerSource " + options.trigger_line);
        s.trigger = options.trigger_line;
        break;
    }

    // The stream and its buffers, allocated once per opening.
    if (ARV_IS_GV_DEVICE(arv_camera_get_device(camera)) && !options.packet_socket) {
      arv_gv_device_set_stream_options(ARV_GV_DEVICE(arv_camera_get_device(camera)),
                                       ARV_GV_STREAM_OPTION_PACKET_SOCKET_DISABLED);
    }
    stream = arv_camera_create_stream(camera, nullptr, nullptr, &e);
    check(e, "cannot create the stream");
    if (ARV_IS_GV_STREAM(stream)) {
      // The socket's receive buffer sized to a whole frame (a frame's packets come in a burst).
      g_object_set(stream, "packet-resend",
                   options.packet_resend ? ARV_GV_STREAM_PACKET_RESEND_ALWAYS
                                         : ARV_GV_STREAM_PACKET_RESEND_NEVER,
                   "socket-buffer", ARV_GV_STREAM_SOCKET_BUFFER_AUTO, nullptr);
    }
    s.payload_bytes = arv_camera_get_payload(camera, &e);
    check(e, "PayloadSize");
    for (int i = 0; i < options.buffers; ++i) {
      arv_stream_push_buffer(stream, arv_buffer_new(s.payload_bytes, nullptr));
    }
    s.buffers = options.buffers;
    settings = s;
    acquiring = false;
  }

  void close() {
    if (stream != nullptr && ARV_IS_GV_STREAM(stream)) {
      guint64 resent = 0, missing = 0;
      arv_gv_stream_get_statistics(ARV_GV_STREAM(stream), &resent, &missing);
      resent_before += resent;
      missing_before += missing;
    }
    if (camera != nullptr && acquiring) arv_camera_stop_acquisition(camera, nullptr);
    acquiring = false;
    if (stream != nullptr) g_object_unref(stream);
    stream = nullptr;
    if (camera != nullptr) g_object_unref(camera);
    camera = nullptr;
  }

  void setState(const char* state, const std::string& error = {}) {
    std::lock_guard lock(mutex);
    stats.state = state;
    if (!error.empty()) stats.last_error = error;
  }

  /// Sleeps `ms` in slices; false if stopped.
  bool sleepFor(int ms) {
    const std::int64_t until = steadyNs() + std::int64_t{ms} * 1'000'000;
    while (!stop) {
      const std::int64_t left = until - steadyNs();
      if (left <= 0) return true;
      std::this_thread::sleep_for(std::chrono::nanoseconds(std::min<std::int64_t>(left, 20'000'000)));
    }
    return false;
  }

  /// Reopens after a loss, with back-off; false if stopped.
  bool reopen() {
    while (!stop) {
      setState("retrying");
      say("reopening in " + std::to_string(backoff_ms) + " ms");
      if (!sleepFor(backoff_ms)) return false;
      backoff_ms = std::min(2 * backoff_ms, options.backoff_max_ms);
      try {
        open();
        if (settings.width != ring_width || settings.height != ring_height) {
          // Only where the configured size is the sensor's (width/height 0): the line's frames
          // keep the size they started with.
          char buf[200];
          std::snprintf(buf, sizeof buf,
                        "the camera now gives %dx%d frames, the line started with %dx%d (set "
                        "camera.width and camera.height, or restart lscan)",
                        settings.width, settings.height, ring_width, ring_height);
          throw CameraError(buf);
        }
        {
          std::lock_guard lock(mutex);
          ++stats.reconnects;
        }
        fit.reset();  // a camera that restarted may have restarted its clock
        say("reopened");
        return true;
      } catch (const CameraError& err) {
        close();
        bool new_reason = false;
        {
          std::lock_guard lock(mutex);
          ++stats.open_failures;
          new_reason = stats.last_error != err.what();
          stats.last_error = err.what();
        }
        if (new_reason) say(std::string("cannot open it again: ") + err.what());
      }
    }
    return false;
  }

  /// The stream's packet counters (GigE Vision), over every opening.
  void updatePacketCounters() {
    if (stream == nullptr || !ARV_IS_GV_STREAM(stream)) return;
    guint64 resent = 0, missing = 0;
    arv_gv_stream_get_statistics(ARV_GV_STREAM(stream), &resent, &missing);
    std::lock_guard lock(mutex);
    stats.resent_packets = resent_before + resent;
    stats.missing_packets = missing_before + missing;
  }

  /// A frame of another size than set: dropped and counted, and the camera set up again as
  /// configured (its region was changed behind lscan's back, or it restarted with other
  /// settings), which reads every setting back; a camera that cannot be given the configured
  /// size any more is retried with back-off, the reason in the stats' last error.
  void sizeChanged(const std::string& what) {
    {
      std::lock_guard lock(mutex);
      ++stats.size_changes;
    }
    char set[64];
    std::snprintf(set, sizeof set, "%dx%d", settings.width, settings.height);
    lose(what + " where " + set + " is set: dropped, setting the camera up again");
  }

  void lose(const std::string& why) {
    say("lost (" + why + ")");
    setState("retrying", why);
    close();
  }

  bool capture(GrayImage& image, std::int64_t& t_ns) {
    while (!stop) {
      if (camera == nullptr && !reopen()) return false;
      if (!acquiring) {
        GError* e = nullptr;
        arv_camera_start_acquisition(camera, &e);
        if (e != nullptr) {
          const std::string why = std::string("AcquisitionStart: ") + e->message;
          g_error_free(e);
          lose(why);
          continue;
        }
        acquiring = true;
        last_frame_ns = steadyNs();
        next_trigger_ns = last_frame_ns;
        waited_ns = 0;
        setState("streaming");
      }
      if (options.trigger == TriggerMode::kSoftware && steadyNs() >= next_trigger_ns) {
        arv_camera_software_trigger(camera, nullptr);
        next_trigger_ns += static_cast<std::int64_t>(1e9 / options.frame_rate_hz);
      }
      const int slice_ms = std::min(options.timeout_ms, 50);
      ArvBuffer* buffer = arv_stream_timeout_pop_buffer(stream, static_cast<guint64>(slice_ms) * 1000);
      const std::int64_t arrival = steadyNs();
      if (control_lost) {
        if (buffer != nullptr) arv_stream_push_buffer(stream, buffer);
        lose("control connection lost");
        continue;
      }
      if (buffer == nullptr) {
        waited_ns += std::int64_t{slice_ms} * 1'000'000;
        if (waited_ns >= std::int64_t{options.timeout_ms} * 1'000'000) {
          waited_ns = 0;
          std::lock_guard lock(mutex);
          ++stats.timeouts;
        }
        if (arrival - last_frame_ns >= std::int64_t{options.lost_after_ms} * 1'000'000) {
          lose("no frame for " + std::to_string(options.lost_after_ms) + " ms");
        }
        continue;
      }
      waited_ns = 0;
      updatePacketCounters();
      const ArvBufferStatus status = arv_buffer_get_status(buffer);
      if (status == ARV_BUFFER_STATUS_SIZE_MISMATCH) {
        // A frame larger than the buffers (the camera's region grew behind lscan's back).
        arv_stream_push_buffer(stream, buffer);
        sizeChanged("a frame larger than the payload of " +
                    std::to_string(settings.payload_bytes) + " bytes");
        continue;
      }
      if (status != ARV_BUFFER_STATUS_SUCCESS) {
        arv_stream_push_buffer(stream, buffer);
        std::lock_guard lock(mutex);
        ++stats.incomplete;
        continue;
      }
      last_frame_ns = arrival;
      const int w = static_cast<int>(arv_buffer_get_image_width(buffer));
      const int h = static_cast<int>(arv_buffer_get_image_height(buffer));
      size_t size = 0;
      const auto* data = static_cast<const std::uint8_t*>(arv_buffer_get_image_data(buffer, &size));
      const std::size_t row = monoRowBytes(options.pixel_format, w);
      if (w != image.width || h != image.height || data == nullptr ||
          size < row * static_cast<std::size_t>(h)) {
        arv_stream_push_buffer(stream, buffer);
        sizeChanged("a frame of " + std::to_string(w) + "x" + std::to_string(h) + " (" +
                    std::to_string(size) + " bytes)");
        continue;
      }
      backoff_ms = options.backoff_initial_ms;
      monoTo8Bit(data, row, options.pixel_format, w, h, image);
      std::int64_t stamp = static_cast<std::int64_t>(arv_buffer_get_timestamp(buffer));
      if (stamp == 0) stamp = realtimeToSteadyNs(static_cast<std::int64_t>(arv_buffer_get_system_timestamp(buffer)));
      arv_stream_push_buffer(stream, buffer);

      std::int64_t host = 0;
      if (options.clock == CameraClockMode::kFit) {
        fit.add(stamp, arrival);
        host = fit.toHostNs(stamp) - std::llround(options.latency_us * 1e3);
      } else if (options.clock == CameraClockMode::kOffset) {
        host = stamp + options.clock_offset_ns;
      } else {
        host = realtimeToSteadyNs(stamp + options.clock_offset_ns);
      }
      const double half_exposure_ns = settings.exposure_us * 500.0;
      if (options.stamp == StampPoint::kExposureStart) host += std::llround(half_exposure_ns);
      if (options.stamp == StampPoint::kExposureEnd) host -= std::llround(half_exposure_ns);
      t_ns = host;
      std::lock_guard lock(mutex);
      ++stats.frames;
      stats.fit_residual_us = fit.residualRmsNs() * 1e-3;
      stats.drift_ppm = fit.driftPpm();
      return true;
    }
    return false;
  }
};

GenicamSource::GenicamSource(const GenicamOptions& options, Log log)
    : impl_(std::make_unique<Impl>(options, std::move(log))) {
  try {
    impl_->open();
  } catch (...) {
    impl_->close();
    throw;
  }
  impl_->say("opened: " + genicamSettingsLine(impl_->settings));
  impl_->ring_width = impl_->settings.width;
  impl_->ring_height = impl_->settings.height;
  pipeline::LiveSourceOptions live;
  live.rate_hz = 0.0;  // the camera's pace
  live.buffer_frames = options.ring_frames;
  live.overflow = options.overflow;
  Impl* impl = impl_.get();
  impl_->live = std::make_unique<pipeline::LiveSource>(
      impl_->settings.width, impl_->settings.height,
      [impl](std::uint32_t, GrayImage& image, std::int64_t& t_ns) {
        return impl->capture(image, t_ns);
      },
      live);
}

GenicamSource::~GenicamSource() {
  stop();
  impl_->live.reset();  // joins the capture thread
  impl_->close();
}

bool GenicamSource::next(pipeline::Frame& frame) { return impl_->live->next(frame); }

pipeline::FrameSize GenicamSource::frameSizeHint() const {
  return {impl_->settings.width, impl_->settings.height};
}

void GenicamSource::stop() { impl_->stop = true; }

const GenicamSettings& GenicamSource::settings() const { return impl_->settings; }

GenicamStats GenicamSource::stats() const {
  GenicamStats s;
  {
    std::lock_guard lock(impl_->mutex);
    s = impl_->stats;
  }
  s.dropped = impl_->live->dropped();
  return s;
}

std::string genicamSettingsLine(const GenicamSettings& s) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "%s %s serial %s%s%s: %s %dx%d+%d+%d, exposure %.1f us, gain %.2f, %s at %.2f "
                "fps, %d buffers of %zu bytes",
                s.vendor.c_str(), s.model.c_str(), s.serial.c_str(),
                s.address.empty() ? "" : " at ", s.address.c_str(), s.pixel_format.c_str(),
                s.width, s.height, s.roi_x, s.roi_y, s.exposure_us, s.gain, s.trigger.c_str(),
                s.frame_rate_hz, s.buffers, s.payload_bytes);
  return buf;
}

std::string genicamStatsLine(const GenicamStats& s) {
  char buf[512];
  std::snprintf(buf, sizeof buf,
                "camera: %s, %ld frames, %ld incomplete, %llu resent packets, %llu missing "
                "packets, %ld timeouts, %ld dropped, %ld size changes, %ld reopened, clock fit "
                "residual %.1f us",
                s.state.c_str(), s.frames, s.incomplete,
                static_cast<unsigned long long>(s.resent_packets),
                static_cast<unsigned long long>(s.missing_packets), s.timeouts, s.dropped,
                s.size_changes, s.reconnects, s.fit_residual_us);
  return buf;
}

}  // namespace lscan::apps
