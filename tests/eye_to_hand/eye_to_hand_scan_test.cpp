// A fixed sensor over a part the robot carries (mount: eye_to_hand), through `lscan scan`: the
// twin's scan renderer draws the prism moving past a fixed camera (the relative motion of the
// twin's eye-in-hand sweep), the recording's robot stream is the flange carrying the part, and the
// cloud `lscan scan` writes is in that flange frame (docs/formats.md, "Which frame the cloud is
// in"), checked point by point against the drawn stripe's true surface points.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <string>
#include <vector>

#include "calib/input_error.hpp"
#include "calib/pose.hpp"
#include "calib/scan_recording.hpp"
#include "calib/sensor_model_io.hpp"
#include "sim/part_models.hpp"
#include "sim/scan_generator.hpp"
#include "sim/scan_scene.hpp"
#include "sim/scenario.hpp"
#include "support/temp_dir.hpp"

namespace lscan {
namespace {

namespace fs = std::filesystem;

struct CloudPoint {
  Eigen::Vector3d p;
  std::uint32_t frame;
  std::uint16_t line;
};

/// Reads lscan's binary little-endian PLY (pipeline/point_cloud.hpp's record layout).
std::vector<CloudPoint> readPly(const fs::path& path) {
  std::ifstream in(path, std::ios::binary);
  const std::string data((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  const std::size_t end = data.find("end_header\n");
  EXPECT_NE(end, std::string::npos);
  const std::string header = data.substr(0, end);
  EXPECT_NE(header.find("property float x\nproperty float y\nproperty float z\nproperty uint "
                        "frame\nproperty ushort line\nproperty uchar intensity\nproperty float "
                        "width\n"),
            std::string::npos)
      << header;
  const std::size_t count_at = header.find("element vertex ");
  const std::size_t n = std::stoul(header.substr(count_at + 15));
  constexpr std::size_t kRecord = 4 * 3 + 4 + 2 + 1 + 4;
  const char* p = data.data() + end + 11;
  EXPECT_EQ(data.size() - (end + 11), n * kRecord);
  std::vector<CloudPoint> out(n);
  for (std::size_t i = 0; i < n; ++i, p += kRecord) {
    float xyz[3];
    std::memcpy(xyz, p, 12);
    out[i].p = Eigen::Vector3d(xyz[0], xyz[1], xyz[2]);
    std::memcpy(&out[i].frame, p + 12, 4);
    std::memcpy(&out[i].line, p + 16, 2);
  }
  return out;
}

TEST(EyeToHandScan, AFixedSensorOverAPartTheRobotCarriesGivesTheCloudInTheFlangeFrame) {
  const sim::Scenario s = sim::defaultScenario();
  const sim::ScanSpec spec = s.scan;
  // The twin's eye-in-hand sweep in its scene frame W: the part still, the camera moving.
  const sim::ScanPlan plan = sim::planScan(s, spec, 1, 80);
  ASSERT_TRUE(plan.valid) << plan.reason;
  const sim::SceneLayout layout = sim::layoutScene(s, sim::ScanScene{}, plan.T_base_platform,
                                                   degToRad(spec.platform_angle_deg));
  const sim::Mesh part = sim::partMesh(sim::PartKind::kPrism);
  sim::Mesh part_W = part;  // the part alone (no platform: the robot holds it)
  for (Eigen::Vector3d& v : part_W.vertices_mm) v = layout.T_base_object * v;
  const sim::ScanRenderer renderer(s, spec, part_W, 0.0);
  auto T_W_cam = [&](std::int64_t t_ns) {
    Eigen::Isometry3d T = plan.T_base_cam_start;
    const double dt_s = 1e-9 * static_cast<double>(t_ns - plan.t_start_ns);
    T.translation() += plan.velocity_base_mm_s * dt_s;
    return T;
  };
  // Kinematically the same: the camera fixed at its start pose in the cell, the whole part moving
  // the other way, carried by the flange at a fixed place on it (T_W_end: the flange 150 mm below
  // the part's origin, turned).
  const Eigen::Isometry3d T_base_cam = T_W_cam(plan.t_start_ns);
  const Eigen::Isometry3d T_W_end =
      layout.T_base_object * isometryFromAxisAngle({20.0, -35.0, -150.0}, {0.1, -0.05, 0.7});
  auto T_base_end = [&](std::int64_t t_ns) {
    return T_base_cam * T_W_cam(t_ns).inverse() * T_W_end;
  };

  const fs::path dir = test::freshTempDir("e2h-scan");
  const fs::path rec = dir / "recording";
  calib::SequenceInfo info;
  info.width = s.camera.model.width;
  info.height = s.camera.model.height;
  info.frame_rate_hz = spec.frame_rate_hz;
  {
    calib::ScanRecordingWriter writer(rec, info);
    // The robot stream (exact poses, one clock) spans the frames with a margin.
    const std::int64_t t0 = plan.frame_t_ns.front() - 50'000'000;
    const std::int64_t t1 = plan.frame_t_ns.back() + 50'000'000;
    const std::int64_t step = static_cast<std::int64_t>(1e9 / spec.robot_rate_hz);
    for (std::int64_t t = t0; t <= t1; t += step) writer.addRobotSample({t, T_base_end(t)});
    GrayImage image;
    for (std::size_t i = 0; i < plan.frame_t_ns.size(); ++i) {
      renderer.render(T_W_cam(plan.frame_t_ns[i]), 1000 + i, image);
      writer.addFrame(image.view(), plan.frame_t_ns[i]);
    }
    writer.finish();
  }
  // The true stripe points per frame, in the flange frame: p_end = T_W_end^-1 * T_W_cam * p_cam.
  std::vector<std::vector<Eigen::Vector3d>> truth(plan.frame_t_ns.size());
  for (std::size_t i = 0; i < plan.frame_t_ns.size(); ++i) {
    GrayImage image;
    std::vector<sim::StripeSample> drawn;
    renderer.render(T_W_cam(plan.frame_t_ns[i]), 1000 + i, image, &drawn);
    for (const sim::StripeSample& d : drawn) {
      truth[i].push_back(T_W_end.inverse() * T_W_cam(plan.frame_t_ns[i]) * d.p_cam_mm);
    }
  }
  calib::SensorModel model;
  model.camera = s.camera.model;
  model.laser_plane = s.laser.plane;
  model.mount = calib::Mount::kEyeToHand;
  model.T_base_cam = T_base_cam;
  calib::writeSensorModel(dir / "calib.yaml", model);

  const fs::path cloud_path = dir / "cloud.ply";
  const std::string cmd = std::string(LSCAN_BIN) + " scan " + rec.string() + " --calib " +
                          (dir / "calib.yaml").string() + " --out " + cloud_path.string() +
                          " --json -q > " + (dir / "scan.json").string();
  ASSERT_EQ(std::system(cmd.c_str()), 0) << cmd;
  const std::vector<CloudPoint> cloud = readPly(cloud_path);
  ASSERT_GT(cloud.size(), 1000u);

  // Every point near its frame's true stripe (the nearest true sample: they are ~0.1 mm apart).
  std::vector<double> dist;
  for (const CloudPoint& c : cloud) {
    ASSERT_LT(c.frame, truth.size());
    double best = 1e300;
    for (const Eigen::Vector3d& q : truth[c.frame]) best = std::min(best, (q - c.p).squaredNorm());
    dist.push_back(std::sqrt(best));
  }
  std::sort(dist.begin(), dist.end());
  const double median = dist[dist.size() / 2], p95 = dist[dist.size() * 95 / 100];
  std::printf("[ measured ] eye_to_hand scan: %zu points in the flange frame, distance to the true "
              "surface points median %.4f mm, 95th percentile %.4f mm\n",
              cloud.size(), median, p95);
  EXPECT_LT(median, 0.1);
  EXPECT_LT(p95, 0.5);

  fs::remove_all(dir);
}

// lscan commands that measure only with a sensor on the arm refuse a fixed sensor's model,
// naming the `mount` key; `lscan scan` reads it.
TEST(EyeToHandScan, CommandsForASensorOnTheArmRefuseAFixedSensorsModel) {
  const fs::path dir = test::freshTempDir("e2h-model");
  calib::SensorModel model;
  model.camera = sim::defaultScenario().camera.model;
  model.laser_plane = sim::defaultScenario().laser.plane;
  model.mount = calib::Mount::kEyeToHand;
  model.T_base_cam = isometryFromAxisAngle({400, -200, 900}, {3.1, 0, 0});
  calib::writeSensorModel(dir / "calib.yaml", model);
  try {
    (void)calib::readSensorModel(dir / "calib.yaml");
    FAIL() << "an eye_to_hand model was read as one of a sensor on the arm";
  } catch (const InputError& e) {
    EXPECT_EQ(e.field(), "mount");
    EXPECT_NE(std::string(e.what()).find("eye_to_hand"), std::string::npos) << e.what();
  }
  calib::SensorModelRequirement require;
  require.eye_to_hand = true;
  const calib::LoadedSensorModel loaded = calib::readSensorModel(dir / "calib.yaml", require);
  EXPECT_EQ(loaded.model.mount, calib::Mount::kEyeToHand);
  EXPECT_TRUE(loaded.model.T_base_cam.isApprox(model.T_base_cam, 1e-12));
  fs::remove_all(dir);
}

}  // namespace
}  // namespace lscan
