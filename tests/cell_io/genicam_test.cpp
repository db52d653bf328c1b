// GenicamSource against Aravis' own fake GigE Vision camera on 127.0.0.1 (real GVCP and GVSP over
// loopback): listing, opening by id, serial and address, every setting read back, missing features,
// frame times on the host clock, packet loss with and without resends, and the camera going away
// and coming back.
#include <gtest/gtest.h>

#include <algorithm>
#include <chrono>
#include <thread>

#include "apps/line/genicam_source.hpp"
#include "fake_camera_process.hpp"
#include "sim/fake_camera.hpp"
#include "sim/live_cell.hpp"

namespace lscan::apps {
namespace {

GenicamOptions small(const std::string& id) {
  GenicamOptions o;
  o.id = id;
  o.roi_x = 16;
  o.roi_y = 8;
  o.width = 320;
  o.height = 240;
  o.exposure_us = 2000.0;
  o.gain = 2.0;
  o.frame_rate_hz = 50.0;
  o.timeout_ms = 500;
  o.lost_after_ms = 1000;
  o.backoff_initial_ms = 100;
  o.backoff_max_ms = 400;
  return o;
}

TEST(Genicam, ListsOpensReadsBackAndStreams) {
  const std::string serial = test::uniqueSerial("LS");
  test::FakeCameraProcess fake(serial);
  ASSERT_TRUE(fake.waitUntilVisible());
  const std::vector<CameraInfo> cameras = listGenicamCameras();
  const auto it = std::find_if(cameras.begin(), cameras.end(),
                               [&](const CameraInfo& c) { return c.serial == serial; });
  ASSERT_NE(it, cameras.end());
  EXPECT_EQ(it->address, "127.0.0.1");
  EXPECT_EQ(it->protocol, "GigEVision");
  // By device id, serial and address: the same camera.
  // (The address is this test's camera alone: FakeCameraProcess holds GVCP's port machine-wide.)
  for (const std::string& id : {it->device_id, serial, std::string("127.0.0.1")}) {
    SCOPED_TRACE(id);
    GenicamOptions o = small(id);
    o.clock = CameraClockMode::kRealtime;  // the fake camera stamps with g_get_real_time()
    o.stamp = StampPoint::kExposureMid;
    GenicamSource camera(o);
    const GenicamSettings& s = camera.settings();
    EXPECT_EQ(s.serial, serial);
    EXPECT_EQ(s.pixel_format, "Mono8");
    EXPECT_EQ(s.width, 320);
    EXPECT_EQ(s.height, 240);
    EXPECT_EQ(s.roi_x, 16);
    EXPECT_EQ(s.roi_y, 8);
    EXPECT_NEAR(s.exposure_us, 2000.0, 1.0);
    EXPECT_NEAR(s.gain, 2.0, 1e-6);
    EXPECT_NEAR(s.frame_rate_hz, 50.0, 0.5);
    EXPECT_EQ(s.trigger, "free_run");
    EXPECT_EQ(camera.frameSizeHint().width, 320);
    std::vector<std::int64_t> t;
    pipeline::Frame f;
    for (int i = 0; i < 12; ++i) {
      ASSERT_TRUE(camera.next(f)) << genicamStatsLine(camera.stats());
      EXPECT_EQ(f.image.width, 320);
      EXPECT_EQ(f.image.height, 240);
      // On the host's steady clock, before it was handed over.
      EXPECT_LE(f.t_ns, pipeline::steadyNowNs());
      EXPECT_GT(f.t_ns, pipeline::steadyNowNs() - 1'000'000'000);
      t.push_back(f.t_ns);
    }
    // The camera's own clock: strictly increasing, 20 ms apart in the median (50 fps; the fake
    // camera stamps when its thread wakes, so single periods jitter).
    std::vector<double> dt;
    for (std::size_t i = 1; i < t.size(); ++i) {
      EXPECT_GT(t[i], t[i - 1]);
      dt.push_back(static_cast<double>(t[i] - t[i - 1]));
    }
    std::nth_element(dt.begin(), dt.begin() + static_cast<long>(dt.size() / 2), dt.end());
    EXPECT_NEAR(dt[dt.size() / 2], 20e6, 2e6);
    const GenicamStats st = camera.stats();
    EXPECT_GE(st.frames, 12);
    EXPECT_EQ(st.size_changes + st.reconnects, 0);
    // Loopback UDP may still lose a packet on a loaded machine: such a frame is counted as
    // incomplete and never delivered, and the stream goes on.
    EXPECT_LT(st.incomplete, st.frames);
  }
}

TEST(Genicam, FullSizeFramesArriveWhole) {
  test::FakeCameraProcess fake(test::uniqueSerial("FS"));
  ASSERT_TRUE(fake.waitUntilVisible());
  GenicamOptions o = small("Aravis-Fake-" + fake.serial());
  o.roi_x = o.roi_y = 0;
  o.width = 1280;
  o.height = 1024;
  o.frame_rate_hz = 30.0;
  GenicamSource camera(o);
  pipeline::Frame f;
  for (int i = 0; i < 10; ++i) ASSERT_TRUE(camera.next(f)) << genicamStatsLine(camera.stats());
  EXPECT_EQ(f.image.width, 1280);
  EXPECT_EQ(camera.stats().reconnects, 0) << genicamStatsLine(camera.stats());
}

TEST(Genicam, FitModeMapsStampsOntoTheArrivalsLowerEnvelope) {
  test::FakeCameraProcess fake(test::uniqueSerial("FT"));
  ASSERT_TRUE(fake.waitUntilVisible());
  GenicamOptions o = small("Aravis-Fake-" + fake.serial());
  o.stamp = StampPoint::kExposureStart;
  GenicamSource camera(o);
  pipeline::Frame f;
  std::int64_t last = 0;
  for (int i = 0; i < 30; ++i) {
    ASSERT_TRUE(camera.next(f));
    // Fit of the arrivals, plus half the exposure: never later than 1 ms after the arrival.
    EXPECT_LE(f.t_ns, f.available_ns + 1'000'000 + 1'000'000);
    EXPECT_GT(f.t_ns, last);
    last = f.t_ns;
  }
  EXPECT_GT(camera.stats().fit_residual_us, 0.0);
}

TEST(Genicam, MissingFeaturesAndBadIdsAreClearErrors) {
  test::FakeCameraProcess fake(test::uniqueSerial("MF"));
  ASSERT_TRUE(fake.waitUntilVisible());
  {
    GenicamOptions o = small("no-such-camera");
    try {
      GenicamSource camera(o);
      FAIL() << "opened a camera that does not exist";
    } catch (const CameraError& e) {
      EXPECT_NE(std::string(e.what()).find("cannot open camera 'no-such-camera'"),
                std::string::npos)
          << e.what();
    }
  }
  {
    GenicamOptions o = small("Aravis-Fake-" + fake.serial());
    o.pixel_format = MonoFormat::kMono12Packed;
    try {
      GenicamSource camera(o);
      FAIL() << "the fake camera has no Mono12Packed";
    } catch (const CameraError& e) {
      EXPECT_NE(std::string(e.what()).find("PixelFormat Mono12Packed is not available"),
                std::string::npos)
          << e.what();
      EXPECT_NE(std::string(e.what()).find("Mono8"), std::string::npos) << e.what();
    }
  }
  {
    GenicamOptions o = small("Aravis-Fake-" + fake.serial());
    o.roi_x = 5000;  // beyond the sensor
    try {
      GenicamSource camera(o);
      FAIL() << "a region of interest beyond the sensor";
    } catch (const CameraError& e) {
      EXPECT_NE(std::string(e.what()).find("does not fit the sensor"), std::string::npos)
          << e.what();
    }
  }
}

TEST(Genicam, PacketLossIsCountedAndOnlyCompleteFramesArriveWithResendsOrWithout) {
  // 1 % of the GVSP packets lost. Aravis' fake camera does not answer PACKETRESEND (it does not
  // declare the capability), so the frames a loss hits stay incomplete with resends on or off:
  // they are counted and never delivered.
  test::FakeCameraProcess fake(test::uniqueSerial("PL"), 10);
  ASSERT_TRUE(fake.waitUntilVisible());
  for (const bool resend : {true, false}) {
    SCOPED_TRACE(resend ? "resend" : "no resend");
    GenicamOptions o = small("Aravis-Fake-" + fake.serial());
    o.packet_resend = resend;
    o.lost_after_ms = 3000;
    GenicamSource camera(o);
    pipeline::Frame f;
    for (int i = 0; i < 200 && camera.stats().incomplete < 3; ++i) {
      ASSERT_TRUE(camera.next(f)) << genicamStatsLine(camera.stats());
      EXPECT_EQ(f.image.width, 320);
    }
    const GenicamStats s = camera.stats();
    EXPECT_GE(s.incomplete, 3) << genicamStatsLine(s);
    EXPECT_GT(s.frames, 0) << genicamStatsLine(s);
    EXPECT_GT(s.missing_packets, 0U) << genicamStatsLine(s);
    EXPECT_EQ(s.reconnects, 0) << genicamStatsLine(s);
  }
}

TEST(Genicam, CameraGoingAwayIsReopenedAndTheStreamGoesOn) {
  auto fake = std::make_unique<test::FakeCameraProcess>(test::uniqueSerial("GA"));
  ASSERT_TRUE(fake->waitUntilVisible());
  std::vector<std::string> log;
  std::mutex log_mutex;
  GenicamSource camera(small("Aravis-Fake-" + fake->serial()), [&](const std::string& l) {
    std::lock_guard lock(log_mutex);
    log.push_back(l);
  });
  pipeline::Frame f;
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(camera.next(f));
  const std::int64_t before = f.t_ns;
  fake->stop();
  // While it is away: no frame comes, the state says so.
  for (int i = 0; i < 100 && camera.stats().state != "retrying"; ++i) {
    std::this_thread::sleep_for(std::chrono::milliseconds(30));
  }
  EXPECT_EQ(camera.stats().state, "retrying");
  fake->start();
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(camera.next(f)) << genicamStatsLine(camera.stats());
  EXPECT_GT(f.t_ns, before);
  const GenicamStats s = camera.stats();
  EXPECT_GE(s.reconnects, 1);
  EXPECT_EQ(s.state, "streaming");
  std::lock_guard lock(log_mutex);
  EXPECT_TRUE(std::any_of(log.begin(), log.end(),
                          [](const std::string& l) { return l.find("lost") != std::string::npos; }));
}

TEST(Genicam, AFrameSizeChangedMidStreamIsDroppedCountedAndTheCameraSetUpAgain) {
  // The twin's camera served in process (sim/fake_camera: Aravis' ArvGvFakeCamera on 127.0.0.1),
  // whose Width and Height registers shrink while it streams, as when another client changes
  // the region: the frames of the other size are counted and dropped, never handed on, and the
  // camera is set up again as configured; the stream goes on at the configured size.
  sim::LiveCellSpec spec;
  sim::LiveCell cell(sim::defaultScenario(), spec, 3);
  ASSERT_TRUE(cell.valid()) << cell.reason();
  sim::FakeCameraOptions fake_options;
  fake_options.serial = test::uniqueSerial("SZ");
  test::GvcpLock gvcp;
  sim::TwinFakeCamera fake(cell, pipeline::steadyNowNs(), fake_options);
  std::vector<std::string> log;
  std::mutex log_mutex;
  GenicamOptions o = small(fake.deviceId());
  o.clock = CameraClockMode::kRealtime;
  o.packet_socket = false;  // in process, Aravis' packet socket received none of its packets
  GenicamSource camera(o, [&](const std::string& l) {
    std::lock_guard lock(log_mutex);
    log.push_back(l);
  });
  EXPECT_EQ(camera.settings().serial, fake_options.serial);
  pipeline::Frame f;
  for (int i = 0; i < 5; ++i) {
    ASSERT_TRUE(camera.next(f)) << genicamStatsLine(camera.stats());
    ASSERT_EQ(f.image.width, 320);
  }
  ASSERT_EQ(fake.regionWidth(), 320);
  fake.shrinkRegion(160, 120);
  // Every frame handed on has the configured size, before and after the change.
  long delivered_after = 0;
  for (int i = 0; i < 400 && delivered_after < 10; ++i) {
    ASSERT_TRUE(camera.next(f)) << genicamStatsLine(camera.stats());
    ASSERT_EQ(f.image.width, 320);
    ASSERT_EQ(f.image.height, 240);
    if (camera.stats().reconnects >= 1) ++delivered_after;
  }
  const GenicamStats s = camera.stats();
  EXPECT_GE(s.size_changes, 1) << genicamStatsLine(s);
  EXPECT_GE(s.reconnects, 1) << genicamStatsLine(s);
  EXPECT_EQ(s.open_failures, 0) << genicamStatsLine(s);
  EXPECT_EQ(delivered_after, 10) << genicamStatsLine(s);
  EXPECT_EQ(s.state, "streaming");
  // Set up again: the camera's registers hold the configured region.
  EXPECT_EQ(fake.regionWidth(), 320);
  EXPECT_EQ(fake.regionHeight(), 240);
  EXPECT_NE(genicamStatsLine(s).find(", " + std::to_string(s.size_changes) + " size changes"),
            std::string::npos);
  std::lock_guard lock(log_mutex);
  EXPECT_TRUE(std::any_of(log.begin(), log.end(), [](const std::string& l) {
    return l.find("lost (a frame of 160x120") != std::string::npos &&
           l.find("where 320x240 is set: dropped, setting the camera up again") != std::string::npos;
  })) << (log.empty() ? std::string() : log.back());
}

TEST(Genicam, ShrinkRegionRefusesALargerRegion) {
  sim::LiveCellSpec spec;
  sim::LiveCell cell(sim::defaultScenario(), spec, 3);
  sim::FakeCameraOptions fake_options;
  fake_options.serial = test::uniqueSerial("SR");
  test::GvcpLock gvcp;
  sim::TwinFakeCamera fake(cell, pipeline::steadyNowNs(), fake_options);
  EXPECT_THROW(fake.shrinkRegion(fake.regionWidth() + 1, fake.regionHeight()),
               std::invalid_argument);
  EXPECT_THROW(fake.shrinkRegion(0, 10), std::invalid_argument);
  fake.powerOff();
  EXPECT_THROW(fake.shrinkRegion(10, 10), std::runtime_error);
}

}  // namespace
}  // namespace lscan::apps
