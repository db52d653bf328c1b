// The twin served through Aravis' in-process GigE Vision fake camera.
#include "sim/fake_camera.hpp"

#include <arv.h>

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstring>
#include <stdexcept>

namespace lscan::sim {
namespace {

std::int64_t steadyNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::steady_clock::now().time_since_epoch())
      .count();
}
std::int64_t realtimeNs() {
  return std::chrono::duration_cast<std::chrono::nanoseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

}  // namespace

struct TwinFakeCamera::Impl {
  LiveCell* cell = nullptr;
  std::int64_t epoch_steady_ns = 0;
  std::string serial, interface_address;
  ArvGvFakeCamera* gv = nullptr;
  ArvFakeCamera* fake = nullptr;
  GrayImage image;
  const std::atomic<std::int64_t>* deferred_epoch = nullptr;
  double lost_ratio = 0.0;
  std::atomic<long> rendered{0}, filled{0};

  static void fill(ArvBuffer* buffer, void* data, guint32 exposure_time_us, guint32 /*gain*/,
                   ArvPixelFormat pixel_format) {
    static_cast<Impl*>(data)->render(buffer, exposure_time_us, pixel_format);
  }

  void render(ArvBuffer* buffer, guint32 exposure_time_us, ArvPixelFormat pixel_format) {
    // The buffer holds the camera's payload (its data size is set after this callback).
    ++filled;
    auto* out = static_cast<std::uint8_t*>(const_cast<void*>(arv_buffer_get_data(buffer, nullptr)));
    if (out == nullptr) return;
    const std::size_t size = arv_fake_camera_get_payload(fake);
    std::memset(out, 0, size);
    // The region the client set (the fake camera's registers; the buffer's own image fields are
    // set up around this callback).
    guint32 w_reg = 0, h_reg = 0;
    arv_fake_camera_read_register(fake, ARV_FAKE_CAMERA_REGISTER_WIDTH, &w_reg);
    arv_fake_camera_read_register(fake, ARV_FAKE_CAMERA_REGISTER_HEIGHT, &h_reg);
    const int w = static_cast<int>(w_reg), h = static_cast<int>(h_reg);
    auto stamp_realtime = static_cast<std::int64_t>(arv_buffer_get_timestamp(buffer));
    if (stamp_realtime == 0) stamp_realtime = realtimeNs();  // stamped right after the fill
    const std::int64_t stamp_steady = stamp_realtime - realtimeNs() + steadyNs();
    const std::int64_t epoch =
        deferred_epoch != nullptr ? deferred_epoch->load() : epoch_steady_ns;
    if (epoch == 0) return;  // the time line has not started: black
    const std::int64_t t_cam = cell->startNs() + (stamp_steady - epoch) +
                               static_cast<std::int64_t>(exposure_time_us) * 500;
    if (t_cam < cell->startNs()) return;  // before the cell's time line: black
    cell->renderAt(t_cam, static_cast<std::uint64_t>(t_cam), image);
    ++rendered;
    const int cw = std::min(w, image.width), ch = std::min(h, image.height);
    const bool mono16 = pixel_format == ARV_PIXEL_FORMAT_MONO_16;
    const std::size_t bytes_per_pixel = mono16 ? 2 : 1;
    if (static_cast<std::size_t>(w) * static_cast<std::size_t>(h) * bytes_per_pixel > size) return;
    for (int v = 0; v < ch; ++v) {
      std::uint8_t* row =
          out + static_cast<std::size_t>(v) * static_cast<std::size_t>(w) * bytes_per_pixel;
      const std::uint8_t* src = image.row(v);
      if (!mono16) {
        std::memcpy(row, src, static_cast<std::size_t>(cw));
      } else {
        for (int u = 0; u < cw; ++u) {
          row[2 * u] = 0;
          row[2 * u + 1] = src[u];  // little-endian, the 8 bits as the most significant
        }
      }
    }
  }
};

TwinFakeCamera::TwinFakeCamera(LiveCell& cell, std::int64_t epoch_steady_ns,
                               const FakeCameraOptions& options)
    : impl_(std::make_unique<Impl>()) {
  impl_->cell = &cell;
  impl_->epoch_steady_ns = epoch_steady_ns;
  impl_->serial = options.serial;
  impl_->interface_address = options.interface_address;
  impl_->deferred_epoch = options.deferred_epoch;
  impl_->lost_ratio = options.gvsp_lost_ratio;
  const calib::CameraModel& camera = cell.scenario().camera.model;
  impl_->image = GrayImage(camera.width, camera.height);
  powerOn();
}

TwinFakeCamera::~TwinFakeCamera() { powerOff(); }

void TwinFakeCamera::powerOn() {
  if (impl_->gv != nullptr) return;
  impl_->gv = arv_gv_fake_camera_new(impl_->interface_address.c_str(), impl_->serial.c_str());
  if (impl_->gv == nullptr || !arv_gv_fake_camera_is_running(impl_->gv)) {
    if (impl_->gv != nullptr) g_object_unref(impl_->gv);
    impl_->gv = nullptr;
    throw std::runtime_error("the fake GigE Vision camera cannot start on " +
                             impl_->interface_address +
                             " (is another one running there? GVCP port 3956)");
  }
  if (impl_->lost_ratio > 0.0) g_object_set(impl_->gv, "gvsp-lost-ratio", impl_->lost_ratio, nullptr);
  impl_->fake = arv_gv_fake_camera_get_fake_camera(impl_->gv);
  arv_fake_camera_set_fill_pattern(impl_->fake, &Impl::fill, impl_.get());
}

void TwinFakeCamera::powerOff() {
  if (impl_->gv == nullptr) return;
  g_object_unref(impl_->gv);  // joins its GVCP and GVSP threads
  impl_->gv = nullptr;
  impl_->fake = nullptr;
}

void TwinFakeCamera::shrinkRegion(int width, int height) {
  if (impl_->fake == nullptr) throw std::runtime_error("the fake camera is powered off");
  const int w = regionWidth(), h = regionHeight();
  if (width <= 0 || height <= 0 || width > w || height > h) {
    throw std::invalid_argument("shrinkRegion: " + std::to_string(width) + "x" +
                                std::to_string(height) + " is not within the region " +
                                std::to_string(w) + "x" + std::to_string(h));
  }
  // Height first: between the two writes a buffer is at most the old width by the new height,
  // which fits the payload the fill was checked against (the fill runs on the camera's thread).
  arv_fake_camera_write_register(impl_->fake, ARV_FAKE_CAMERA_REGISTER_HEIGHT,
                                 static_cast<guint32>(height));
  arv_fake_camera_write_register(impl_->fake, ARV_FAKE_CAMERA_REGISTER_WIDTH,
                                 static_cast<guint32>(width));
}

int TwinFakeCamera::regionWidth() const {
  guint32 v = 0;
  if (impl_->fake != nullptr) {
    arv_fake_camera_read_register(impl_->fake, ARV_FAKE_CAMERA_REGISTER_WIDTH, &v);
  }
  return static_cast<int>(v);
}

int TwinFakeCamera::regionHeight() const {
  guint32 v = 0;
  if (impl_->fake != nullptr) {
    arv_fake_camera_read_register(impl_->fake, ARV_FAKE_CAMERA_REGISTER_HEIGHT, &v);
  }
  return static_cast<int>(v);
}

std::string TwinFakeCamera::deviceId() const { return "Aravis-Fake-" + impl_->serial; }

long TwinFakeCamera::framesRendered() const { return impl_->rendered; }

long TwinFakeCamera::buffersFilled() const { return impl_->filled; }

}  // namespace lscan::sim
