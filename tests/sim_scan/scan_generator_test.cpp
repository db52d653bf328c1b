// The twin's scan: recordings read back, the stripe lands on the analytic projection of the true
// laser/surface intersection, hidden surface is never drawn, and the output is deterministic.
#include "sim/scan_generator.hpp"

#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <iterator>
#include <random>

#include "calib/camera_model.hpp"
#include "calib/input_error.hpp"
#include "calib/scan_recording.hpp"
#include "support/temp_dir.hpp"

namespace lscan::sim {
namespace {

Scenario noiseFree() {
  Scenario s = defaultScenario();
  s.imaging.noise_free = true;
  return s;
}

/// The platform point (camera frame) on the laser plane that projects to column u, by bisection
/// along the line where the laser plane meets the platform plane.
std::optional<Eigen::Vector2d> platformStripePixel(const Scenario& s, const ScanPlan& plan,
                                                   const Eigen::Isometry3d& T_base_cam, double u,
                                                   Eigen::Vector3d* p_cam = nullptr) {
  const Eigen::Isometry3d T_cam_platform = T_base_cam.inverse() * plan.T_base_platform;
  const Eigen::Vector3d np = T_cam_platform.linear().col(2);
  const double dp = np.dot(T_cam_platform.translation());
  const Eigen::Vector3d nl = s.laser.plane.normal_cam;
  const double dl = s.laser.plane.distance_mm;
  const Eigen::Vector3d dir = nl.cross(np).normalized();
  // A point on both planes: least-norm solution of [nl; np] x = [dl; dp].
  Eigen::Matrix<double, 2, 3> A;
  A.row(0) = nl.transpose();
  A.row(1) = np.transpose();
  const Eigen::Vector3d x0 =
      A.transpose() * (A * A.transpose()).inverse() * Eigen::Vector2d(dl, dp);
  double lo = -500, hi = 500;
  auto uAt = [&](double t) { return calib::project(s.camera.model, x0 + t * dir)->x(); };
  const bool increasing = uAt(hi) > uAt(lo);
  for (int i = 0; i < 100; ++i) {
    const double mid = 0.5 * (lo + hi);
    ((uAt(mid) < u) == increasing ? lo : hi) = mid;
  }
  const Eigen::Vector3d p = x0 + 0.5 * (lo + hi) * dir;
  if (p_cam) *p_cam = p;
  return calib::project(s.camera.model, p);
}

/// Brightness-weighted centre of column u in a window of +-8 rows around its peak, ambient
/// subtracted; nullopt when the column has no stripe.
std::optional<double> columnCentre(const GrayImage& img, int u, double ambient, int* peak_row) {
  int best = 0;
  for (int v = 1; v < img.height; ++v) {
    if (img.pixels[v * img.width + u] > img.pixels[best * img.width + u]) best = v;
  }
  if (img.pixels[best * img.width + u] < ambient + 30) return std::nullopt;
  double sw = 0, swv = 0;
  for (int v = std::max(0, best - 8); v <= std::min(img.height - 1, best + 8); ++v) {
    const double w = std::max(0.0, img.pixels[v * img.width + u] - ambient);
    sw += w;
    swv += w * v;
  }
  if (peak_row) *peak_row = best;
  return swv / sw;
}

TEST(ScanGenerator, ScenarioScanKeys) {
  const Scenario s = parseScenario("scan:\n  sweep_speed_mm_s: 80\n  platform_angle_deg: -15\n");
  EXPECT_DOUBLE_EQ(s.scan.sweep_speed_mm_s, 80.0);
  EXPECT_DOUBLE_EQ(s.scan.platform_angle_deg, -15.0);
  EXPECT_DOUBLE_EQ(s.scan.robot_rate_hz, 125.0);
  EXPECT_THROW(parseScenario("scan:\n  sweep_speed: 80\n"), InputError);
  EXPECT_THROW(parseScenario("scan:\n  sweep_speed_mm_s: 0\n"), InputError);
  // The shipped paper scenario holds the defaults.
  const Scenario paper =
      readScenario(std::filesystem::path(LSCAN_SOURCE_DIR) / "config/scenario-paper.yaml");
  const ScanSpec d;
  EXPECT_EQ(paper.scan.robot_clock_offset_ns, d.robot_clock_offset_ns);
  EXPECT_DOUBLE_EQ(paper.scan.frame_rate_hz, d.frame_rate_hz);
  EXPECT_DOUBLE_EQ(paper.scan.spurious_rate, d.spurious_rate);
  EXPECT_DOUBLE_EQ(paper.scan.platform_angle_deg, d.platform_angle_deg);
}

TEST(ScanGenerator, SmallNoiseFreeScanReadsBack) {
  const auto dir = test::freshTempPath("scan");
  const Scenario s = noiseFree();
  ScanSpec spec;
  ScanOptions o;
  o.directory = dir;
  o.max_frames = 20;
  const ScanSummary sum = generateScanRecording(s, spec, o);
  ASSERT_TRUE(sum.valid) << sum.reason;
  EXPECT_EQ(sum.frames, 20);
  const calib::ScanRecording rec = calib::readScanRecording(dir);
  EXPECT_EQ(rec.info.frame_count, 20);
  EXPECT_EQ(rec.info.width, 1280);
  EXPECT_EQ(rec.info.height, 1024);
  EXPECT_DOUBLE_EQ(rec.info.frame_rate_hz, 93.0);
  EXPECT_EQ(rec.info.robot_clock_offset_ns, spec.robot_clock_offset_ns);
  EXPECT_EQ(static_cast<int>(rec.robot.size()), sum.robot_samples);
  const ScanPlan plan = planScan(s, spec, o.seed, 20);
  ASSERT_EQ(rec.frame_t_ns, plan.frame_t_ns);
  // Robot samples at 125 Hz cover every frame, and noise-free they are the true poses.
  EXPECT_LT(rec.robot.front().t_ns + spec.robot_clock_offset_ns, rec.frame_t_ns.front());
  EXPECT_GT(rec.robot.back().t_ns + spec.robot_clock_offset_ns, rec.frame_t_ns.back());
  EXPECT_EQ(rec.robot[1].t_ns - rec.robot[0].t_ns, 8'000'000);
  for (const auto& r : rec.robot) {
    const Eigen::Isometry3d T = plan.trueTBaseEnd(r.t_ns + spec.robot_clock_offset_ns, s);
    EXPECT_LT((r.T_base_end.translation() - T.translation()).norm(), 1e-6);
  }
  calib::FrameReader reader(rec);
  const ImageView f = reader.frame(10);
  int bright = 0;
  for (int i = 0; i < f.width * f.height; ++i) bright += f.data[i] > 60;
  EXPECT_GT(bright, 1000);  // a stripe is there
  EXPECT_TRUE(std::filesystem::exists(dir / "truth.yaml"));
  std::filesystem::remove_all(dir);
}

TEST(ScanGenerator, StripeCentreMatchesAnalyticProjection) {
  const Scenario s = noiseFree();
  const ScanSpec spec;
  const ScanPlan plan = planScan(s, spec, 1);
  ASSERT_TRUE(plan.valid) << plan.reason;
  const ScanRenderer r(s, spec, prismTargetMesh(), plan.T_base_object, plan.T_base_platform);
  GrayImage img;
  int checked = 0;
  for (std::size_t i : {std::size_t{0}, plan.frame_t_ns.size() / 3}) {
    const Eigen::Isometry3d T_base_cam = plan.trueTBaseEnd(plan.frame_t_ns[i], s) * s.T_end_cam;
    r.render(T_base_cam, 7, img);
    for (int u = 20; u < 1260; u += 20) {
      const auto expected = platformStripePixel(s, plan, T_base_cam, u);
      ASSERT_TRUE(expected);
      int peak = 0;
      const auto centre = columnCentre(img, u, s.imaging.scan_ambient_dn, &peak);
      // Columns where the platform stripe is visible (not hidden by the prism).
      if (!centre || std::abs(peak - expected->y()) > 3) continue;
      EXPECT_NEAR(*centre, expected->y(), 0.05) << "frame " << i << " column " << u;
      ++checked;
    }
  }
  EXPECT_GT(checked, 60);
}

TEST(ScanGenerator, HiddenPlatformUnderThePrismIsNeverDrawn) {
  const Scenario s = noiseFree();
  const ScanSpec spec;
  const ScanPlan plan = planScan(s, spec, 1);
  ASSERT_TRUE(plan.valid);
  const ScanRenderer r(s, spec, prismTargetMesh(), plan.T_base_object, plan.T_base_platform);
  GrayImage img;
  std::vector<StripeSample> drawn;
  int hidden = 0;
  const std::size_t n = plan.frame_t_ns.size();
  for (std::size_t i = n / 3; i < 2 * n / 3; i += n / 12) {
    const Eigen::Isometry3d T_base_cam = plan.trueTBaseEnd(plan.frame_t_ns[i], s) * s.T_end_cam;
    r.render(T_base_cam, 3, img, &drawn);
    for (int u = 0; u < 1280; u += 4) {
      Eigen::Vector3d p_cam;
      const auto px = platformStripePixel(s, plan, T_base_cam, u, &p_cam);
      // The platform point (and the block's bottom face there) well inside the base's footprint.
      const Eigen::Vector3d p_obj = plan.T_base_object.inverse() * (T_base_cam * p_cam);
      if (std::abs(p_obj.x()) > 25 || std::abs(p_obj.y()) > 15) continue;
      const int v = static_cast<int>(std::lround(px->y()));
      ASSERT_GE(v, 0);
      ASSERT_LT(v, 1024);
      EXPECT_LE(img.pixels[v * 1280 + u], s.imaging.scan_ambient_dn + 1) << "column " << u;
      for (const StripeSample& d : drawn) {
        EXPECT_FALSE(std::abs(d.u - u) < 0.5 && std::abs(d.v - px->y()) < 2.0);
      }
      ++hidden;
    }
    // The stripe on the prism itself is drawn in this frame.
    int on_object = 0;
    for (const StripeSample& d : drawn) on_object += d.material != SurfaceMaterial::kPlatform;
    EXPECT_GT(on_object, 50);
  }
  EXPECT_GT(hidden, 100);
}

TEST(ScanGenerator, DeterministicForASeed) {
  Scenario s = defaultScenario();  // with noise, speckle, spurious peaks
  const ScanSpec spec;
  const auto a = test::freshTempPath("scan-a"), b = test::freshTempPath("scan-b");
  ScanOptions o;
  o.max_frames = 24;
  o.seed = 42;
  o.directory = a;
  ASSERT_TRUE(generateScanRecording(s, spec, o).valid);
  o.directory = b;
  ASSERT_TRUE(generateScanRecording(s, spec, o).valid);
  auto slurp = [](const std::filesystem::path& p) {
    std::ifstream in(p, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  };
  for (const char* f : {"frames.raw", "frames.csv", "robot.csv", "truth.yaml"}) {
    EXPECT_EQ(slurp(a / f), slurp(b / f)) << f;
  }
  // Another seed changes the noise; the noisy robot stream is not the true pose.
  const calib::ScanRecording rec = calib::readScanRecording(a);
  const ScanPlan plan = planScan(s, spec, 42, 24);
  double max_err = 0;
  for (const auto& r : rec.robot) {
    const Eigen::Isometry3d T = plan.trueTBaseEnd(r.t_ns + spec.robot_clock_offset_ns, s);
    max_err = std::max(max_err, (r.T_base_end.translation() - T.translation()).norm());
  }
  EXPECT_GT(max_err, 0.005);
  EXPECT_LT(max_err, 0.2);
  const ScanRenderer r(s, spec, prismTargetMesh(), plan.T_base_object, plan.T_base_platform);
  GrayImage x, y;
  const Eigen::Isometry3d T_base_cam = plan.trueTBaseEnd(plan.frame_t_ns[0], s) * s.T_end_cam;
  r.render(T_base_cam, 1, x);
  r.render(T_base_cam, 2, y);
  EXPECT_NE(x.pixels, y.pixels);
  std::filesystem::remove_all(a);
  std::filesystem::remove_all(b);
}

}  // namespace
}  // namespace lscan::sim
