// A GenICam camera's sustained rate as lscan's line receives it (apps/line/genicam_source.hpp):
// opens the camera, sets the region, exposure and frame rate, reads frames for a while after a
// warm-up and prints one JSON line with what arrived and what did not (bench/camera_rates.sh runs
// it against Aravis' fake GigE Vision camera, with and without injected packet loss).
//   build/bin/genicam_rate --id Aravis-Fake-GV01 --width 1280 --height 1024 --fps 200 --seconds 10
#include <CLI/CLI.hpp>
#include <atomic>
#include <chrono>
#include <cstdio>
#include <string>
#include <thread>

#include "apps/line/genicam_source.hpp"

int main(int argc, char** argv) {
  CLI::App app("GenICam camera rate as lscan's line receives it: one JSON line");
  lscan::apps::GenicamOptions o;
  o.width = 1280;
  o.height = 1024;
  o.exposure_us = 500.0;
  o.frame_rate_hz = 93.0;
  o.clock = lscan::apps::CameraClockMode::kRealtime;
  o.packet_socket = false;
  double seconds = 10.0, warmup_s = 1.0;
  bool no_resend = false;
  app.add_option("--id", o.id, "camera id (device id, serial or address)")->required();
  app.add_option("--width", o.width)->capture_default_str();
  app.add_option("--height", o.height)->capture_default_str();
  app.add_option("--fps", o.frame_rate_hz, "AcquisitionFrameRate")->capture_default_str();
  app.add_option("--exposure-us", o.exposure_us)->capture_default_str();
  app.add_option("--buffers", o.buffers, "Aravis stream buffers")->capture_default_str();
  app.add_option("--seconds", seconds, "measured time, after the warm-up")->capture_default_str();
  app.add_option("--warmup-s", warmup_s)->capture_default_str();
  app.add_flag("--no-resend", no_resend, "no GigE Vision packet resend requests");
  CLI11_PARSE(app, argc, argv);
  o.packet_resend = !no_resend;
  o.lost_after_ms = 5000;
  try {
    lscan::apps::GenicamSource camera(o);
    // The line's side on a thread of its own (next() waits for a complete frame, which may
    // never come under heavy loss); the counts are taken around the measured time.
    std::atomic<long> read{0};
    std::thread reader([&] {
      lscan::pipeline::Frame f;
      while (camera.next(f)) ++read;
    });
    std::this_thread::sleep_for(std::chrono::duration<double>(warmup_s));
    const lscan::apps::GenicamStats s0 = camera.stats();
    const long read0 = read;
    using Clock = std::chrono::steady_clock;
    const Clock::time_point t0 = Clock::now();
    std::this_thread::sleep_for(std::chrono::duration<double>(seconds));
    const double elapsed = std::chrono::duration<double>(Clock::now() - t0).count();
    const long read1 = read;
    const lscan::apps::GenicamStats s1 = camera.stats();
    const long frames = s1.frames - s0.frames;
    const long incomplete = s1.incomplete - s0.incomplete;
    std::printf(
        "{\"id\": \"%s\", \"width\": %d, \"height\": %d, \"fps_set\": %.2f, \"fps_read_back\": "
        "%.2f, \"packet_resend\": %s, \"seconds\": %.2f, \"frames\": %ld, \"frames_per_s\": %.2f, "
        "\"read_per_s\": %.2f, \"incomplete\": %ld, \"incomplete_share\": %.4f, "
        "\"missing_packets\": %llu, \"resent_packets\": %llu, \"timeouts\": %ld, \"dropped\": %ld, "
        "\"size_changes\": %ld, \"reopened\": %ld}\n",
        o.id.c_str(), camera.settings().width, camera.settings().height, o.frame_rate_hz,
        camera.settings().frame_rate_hz, o.packet_resend ? "true" : "false", elapsed, frames,
        static_cast<double>(frames) / elapsed, static_cast<double>(read1 - read0) / elapsed,
        incomplete,
        frames + incomplete > 0 ? static_cast<double>(incomplete) /
                                      static_cast<double>(frames + incomplete)
                                : 0.0,
        static_cast<unsigned long long>(s1.missing_packets - s0.missing_packets),
        static_cast<unsigned long long>(s1.resent_packets - s0.resent_packets),
        s1.timeouts - s0.timeouts, s1.dropped - s0.dropped, s1.size_changes - s0.size_changes,
        s1.reconnects - s0.reconnects);
    camera.stop();
    reader.join();
  } catch (const lscan::apps::CameraError& e) {
    std::fprintf(stderr, "genicam_rate: %s\n", e.what());
    return 1;
  }
  return 0;
}
