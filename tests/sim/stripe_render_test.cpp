// The rendered laser stripe against geometry: per column, the brightness-weighted centre of the
// stripe lies where the laser plane meets the board (intersection line computed analytically,
// projected with cv::projectPoints). Shadows and the band limit are checked too.
#include <gtest/gtest.h>

#include <Eigen/Dense>
#include <cmath>
#include <cstdio>
#include <ctime>

#include "sim/procedure.hpp"
#include "test_support.hpp"

namespace lscan::sim {
namespace {

struct ColumnTruth {
  double v = NAN;
  Eigen::Vector2d xy_target{NAN, NAN};
};

/// For every column, the true stripe row on the board (NaN off the board).
std::vector<ColumnTruth> trueStripe(const Scenario& s, const Eigen::Isometry3d& T_cam_target) {
  const Eigen::Vector3d nL = s.laser.plane.normal_cam, nB = T_cam_target.linear().col(2);
  const double dL = s.laser.plane.distance_mm, dB = nB.dot(T_cam_target.translation());
  const Eigen::Vector3d dir = nL.cross(nB).normalized();
  // The point of both planes closest to the origin: p = a nL + b nB.
  Eigen::Matrix2d A;
  A << 1.0, nL.dot(nB), nL.dot(nB), 1.0;
  const Eigen::Vector2d ab = A.inverse() * Eigen::Vector2d(dL, dB);
  const Eigen::Vector3d p0 = ab[0] * nL + ab[1] * nB;
  std::vector<cv::Point3d> pts;
  std::vector<Eigen::Vector2d> xy;
  const Eigen::Isometry3d T_target_cam = T_cam_target.inverse();
  for (double lambda = -250.0; lambda <= 250.0; lambda += 0.005) {
    const Eigen::Vector3d p = p0 + lambda * dir;
    const Eigen::Vector3d pt = T_target_cam * p;
    const double sq = s.board.square_mm, m = s.board.margin_mm;
    if (pt.x() < -sq - m || pt.x() > (s.board.square_cols - 1) * sq + m || pt.y() < -sq - m ||
        pt.y() > (s.board.square_rows - 1) * sq + m || p.z() <= 0) {
      continue;
    }
    pts.emplace_back(p.x(), p.y(), p.z());
    xy.emplace_back(pt.x(), pt.y());
  }
  const std::vector<cv::Point2d> uv = test::projectCamPointsCv(s, pts);
  std::vector<ColumnTruth> out(s.camera.model.width);
  for (std::size_t k = 1; k < uv.size(); ++k) {
    const double u0 = uv[k - 1].x, u1 = uv[k].x;
    const double lo = std::min(u0, u1), hi = std::max(u0, u1);
    for (int u = static_cast<int>(std::ceil(lo)); u <= hi && u < s.camera.model.width; ++u) {
      if (u < 0 || u1 == u0) continue;
      const double f = (u - u0) / (u1 - u0);
      out[u].v = uv[k - 1].y + f * (uv[k].y - uv[k - 1].y);
      out[u].xy_target = xy[k - 1] + f * (xy[k] - xy[k - 1]);
    }
  }
  return out;
}

/// The board's printed texture at target (x, y), written independently of the renderer:
/// -1 off the board, 0 white margin, 1 black square, 2 white square (cell (0, 0) black).
int textureKey(const Scenario& s, const Eigen::Vector2d& xy) {
  const double sq = s.board.square_mm, m = s.board.margin_mm;
  const double x = xy.x(), y = xy.y();
  if (x < -sq - m || x > (s.board.square_cols - 1) * sq + m || y < -sq - m ||
      y > (s.board.square_rows - 1) * sq + m) {
    return -1;
  }
  if (x < -sq || x >= (s.board.square_cols - 1) * sq || y < -sq ||
      y >= (s.board.square_rows - 1) * sq) {
    return 0;
  }
  const int i = static_cast<int>(std::floor(x / sq)) + 1,
            j = static_cast<int>(std::floor(y / sq)) + 1;
  return (i + j) % 2 == 0 ? 1 : 2;
}

class StripeRender : public ::testing::Test {
 protected:
  static Scenario stripeOnly() {
    Scenario s = defaultScenario();
    s.imaging.noise_free = true;
    s.imaging.scan_ambient_dn = 0.0;  // nothing but the stripe
    return s;
  }
};

TEST_F(StripeRender, ColumnCentresLieOnThePlaneBoardIntersection) {
  const Scenario s = stripeOnly();
  const ImageRenderer renderer(s);
  ProcedurePlan plan = planCalibration(s);
  ASSERT_TRUE(plan.valid);
  int tested = 0;
  double worst = 0.0, sum = 0.0;
  for (int k = 4; k < 10; ++k) {
    const PlannedView& v = plan.views[k];
    const GrayImage image = renderer.render(viewScene(s, plan, v), ImageKind::kLaserScan, 1);
    const std::vector<ColumnTruth> truth = trueStripe(s, v.T_cam_target);
    for (int u = 8; u < image.width - 8; ++u) {
      const ColumnTruth& t = truth[u];
      if (!std::isfinite(t.v) || t.v < 10 || t.v > image.height - 11) continue;
      // Uniform reflectance across the profile (away from grid lines and the board's edges), and
      // not a black square (a ~20 DN peak: 8-bit steps dominate there).
      const Eigen::Vector2d xy = t.xy_target;
      const int key = textureKey(s, xy);
      if (key == 1 || key < 0) continue;
      bool uniform = true;
      for (double dx : {-1.0, 1.0}) {
        for (double dy : {-1.5, 1.5})
          uniform = uniform && textureKey(s, xy + Eigen::Vector2d(dx, dy)) == key;
      }
      if (!uniform) continue;
      const int vt = static_cast<int>(std::lround(t.v));
      double sw = 0.0, swv = 0.0;
      for (int r = vt - 8; r <= vt + 8; ++r) {
        const double w = image.pixels[static_cast<std::size_t>(r) * image.width + u];
        sw += w;
        swv += w * r;
      }
      ASSERT_GT(sw, 100.0) << "view " << v.view << " column " << u;
      const double err = std::abs(swv / sw - t.v);
      worst = std::max(worst, err);
      sum += err;
      ++tested;
      EXPECT_LT(err, 0.05) << "view " << v.view << " column " << u << " target xy "
                           << xy.transpose() << " v " << t.v;
    }
  }
  EXPECT_GT(tested, 1500);
  std::printf("stripe centres: %d columns, mean error %.4f px, worst %.4f px\n", tested,
              sum / std::max(1, tested), worst);
}

TEST_F(StripeRender, NothingOutsideTheBandAndTheBandHoldsTheStripe) {
  const Scenario s = stripeOnly();
  const ImageRenderer renderer(s);
  const ProcedurePlan plan = planCalibration(s);
  const PlannedView& v = plan.views[6];
  RenderStats stats;
  const GrayImage image = renderer.render(viewScene(s, plan, v), ImageKind::kLaserScan, 1, &stats);
  {
    // The render time of each image kind on this thread, reported, not asserted (OpenCV's own
    // threads are off so the CPU time is the whole cost).
    const int cv_threads = cv::getNumThreads();
    cv::setNumThreads(1);
    RenderBuffers buffers;
    GrayImage out;
    const Scenario noisy = defaultScenario();
    const ImageRenderer noisy_renderer(noisy);
    for (ImageKind kind :
         {ImageKind::kLaserScan, ImageKind::kLaserCalibration, ImageKind::kClear}) {
      double best_ms = 1e9;
      for (int rep = 0; rep < 3; ++rep) {
        timespec a, b;
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &a);
        noisy_renderer.renderInto(viewScene(noisy, plan, v), kind, 7, buffers, out);
        clock_gettime(CLOCK_THREAD_CPUTIME_ID, &b);
        best_ms = std::min(best_ms, (b.tv_sec - a.tv_sec) * 1e3 + (b.tv_nsec - a.tv_nsec) * 1e-6);
      }
      std::printf("render %s: %.1f ms CPU (best of 3, one thread)\n",
                  kind == ImageKind::kLaserScan ? "laser-only frame"
                  : kind == ImageKind::kClear   ? "board image"
                                                : "calibration laser image",
                  best_ms);
    }
    cv::setNumThreads(cv_threads);
  }
  ASSERT_LE(stats.band_first_row, stats.band_last_row);
  EXPECT_LT(stats.band_last_row - stats.band_first_row, 200);  // a band, not the image
  long lit = 0;
  for (int r = 0; r < image.height; ++r) {
    for (int u = 0; u < image.width; ++u) {
      if (image.pixels[static_cast<std::size_t>(r) * image.width + u] == 0) continue;
      ++lit;
      EXPECT_GE(r, stats.band_first_row);
      EXPECT_LE(r, stats.band_last_row);
    }
  }
  EXPECT_GT(lit, 5 * image.width);
  for (const ColumnTruth& t : trueStripe(s, v.T_cam_target)) {
    if (std::isfinite(t.v)) {
      EXPECT_GT(t.v, stats.band_first_row + 3);
      EXPECT_LT(t.v, stats.band_last_row - 3);
    }
  }
}

TEST_F(StripeRender, SaturatesOnWhiteAtShortRangeAndFallsOffWithDistance) {
  // A white board face-on at 200 mm, then at 400 mm: the peak clips at 255, then it does not.
  Scenario s = stripeOnly();
  s.board.square_rows = 3;  // small board so the stripe falls on the white margin and squares
  const ImageRenderer renderer(s);
  SceneView scene;
  scene.platform_present = false;
  int peaks[2];
  const double depths[2] = {200.0, 400.0};
  for (int k = 0; k < 2; ++k) {
    // Board centred on the stripe: the stripe at camera y = (d - n_z z) / n_y.
    const auto& L = s.laser.plane;
    const double y = (L.distance_mm - L.normal_cam.z() * depths[k]) / L.normal_cam.y();
    scene.T_cam_target = Eigen::Isometry3d::Identity();
    scene.T_cam_target.translation() = Eigen::Vector3d(-50.0, y - 17.0, depths[k]);  // margin row
    const GrayImage image = renderer.render(scene, ImageKind::kLaserScan, 1);
    peaks[k] = *std::max_element(image.pixels.begin(), image.pixels.end());
  }
  EXPECT_EQ(peaks[0], 255);
  EXPECT_LT(peaks[1], 250);
  EXPECT_GT(peaks[1], 100);
}

TEST_F(StripeRender, BoardCastsAShadowOnThePlatform) {
  // The emitter sits 32 mm to -y of the camera: a board held 60 mm above the platform, its edge
  // crossing the laser sheet, hides a strip of the platform stripe from the laser.
  Scenario s = stripeOnly();
  const ImageRenderer renderer(s);
  const auto& L = s.laser.plane;
  const double z_platform = 320.0, z_board = 260.0;
  SceneView scene;
  scene.T_cam_platform = Eigen::Isometry3d::Identity();
  scene.T_cam_platform.linear() = Eigen::Vector3d(1, -1, -1).asDiagonal();  // z toward camera
  scene.T_cam_platform.translation() = Eigen::Vector3d(0, 0, z_platform);
  scene.board_present = false;
  const GrayImage without = renderer.render(scene, ImageKind::kLaserScan, 1);
  // A board covering x < 0 whose far edge (in y) ends 3 mm past the laser sheet at its depth:
  // it cuts the sheet, but the camera still sees the platform stripe past its edge.
  const double y_sheet = (L.distance_mm - L.normal_cam.z() * z_board) / L.normal_cam.y();
  const double board_top = (s.board.square_rows - 1) * s.board.square_mm + s.board.margin_mm;
  scene.board_present = true;
  scene.T_cam_target = Eigen::Isometry3d::Identity();
  scene.T_cam_target.translation() = Eigen::Vector3d(-130.0, y_sheet + 3.0 - board_top, z_board);
  const GrayImage with = renderer.render(scene, ImageKind::kLaserScan, 1);
  // The platform stripe (below the board's image) is lit without the board and dark with it in
  // the board's columns, where the sheet hits the board instead; right of it, unchanged.
  const auto columnSum = [](const GrayImage& im, int u, int v0, int v1) {
    long sum = 0;
    for (int v = v0; v <= v1; ++v) sum += im.pixels[static_cast<std::size_t>(v) * im.width + u];
    return sum;
  };
  const double y_platform = (L.distance_mm - L.normal_cam.z() * z_platform) / L.normal_cam.y();
  const double v_platform = s.camera.model.cy + s.camera.model.fy * y_platform / z_platform;
  const int v0 = static_cast<int>(v_platform) - 15, v1 = static_cast<int>(v_platform) + 15;
  const int u_shadow = 200, u_lit = 1100;  // x < 0 and x > 0 at the platform's depth
  EXPECT_GT(columnSum(without, u_shadow, v0, v1), 100);
  EXPECT_EQ(columnSum(with, u_shadow, v0, v1), 0);
  EXPECT_EQ(columnSum(with, u_lit, v0, v1), columnSum(without, u_lit, v0, v1));
}

}  // namespace
}  // namespace lscan::sim
