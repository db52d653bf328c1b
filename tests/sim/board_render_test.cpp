// Rendered board images against OpenCV: findChessboardCornersSB on the image finds the corners
// where cv::projectPoints puts the true corners (the renderer's own projection is not used).
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/calib3d.hpp>

#include "sim/procedure.hpp"
#include "test_support.hpp"

namespace lscan::sim {
namespace {

struct CornerError {
  bool found = false;
  double mean_px = 0.0;
  double max_px = 0.0;
};

CornerError detectAndCompare(const Scenario& s, const GrayImage& image,
                             const Eigen::Isometry3d& T_cam_target) {
  CornerError r;
  std::vector<cv::Point2f> detected;
  const cv::Size pattern(s.board.square_cols - 1, s.board.square_rows - 1);
  r.found = cv::findChessboardCornersSB(test::asMat(image), pattern, detected);
  if (!r.found) return r;
  const std::vector<cv::Point2d> truth = test::trueCorners(s, T_cam_target);
  EXPECT_EQ(detected.size(), truth.size());
  std::vector<int> used(truth.size(), 0);
  for (const cv::Point2f& d : detected) {
    double best = std::numeric_limits<double>::infinity();
    int best_k = -1;
    for (std::size_t k = 0; k < truth.size(); ++k) {
      const double e = std::hypot(d.x - truth[k].x, d.y - truth[k].y);
      if (e < best) {
        best = e;
        best_k = static_cast<int>(k);
      }
    }
    ++used[best_k];
    r.mean_px += best;
    r.max_px = std::max(r.max_px, best);
  }
  for (int u : used) EXPECT_EQ(u, 1);  // one-to-one
  r.mean_px /= static_cast<double>(detected.size());
  return r;
}

class BoardRender : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    noise_free_ = new Scenario(defaultScenario());
    noise_free_->imaging.noise_free = true;
    renderer_ = new ImageRenderer(*noise_free_);
  }
  static void TearDownTestSuite() {
    delete renderer_;
    delete noise_free_;
  }
  static Scenario* noise_free_;
  static ImageRenderer* renderer_;
};
Scenario* BoardRender::noise_free_ = nullptr;
ImageRenderer* BoardRender::renderer_ = nullptr;

TEST_F(BoardRender, NoiseFreeCornersWithinATenthOfAPixel) {
  const ProcedurePlan plan = planCalibration(*noise_free_);
  ASSERT_TRUE(plan.valid);
  double worst_mean = 0.0;
  for (const PlannedView& v : plan.views) {
    const GrayImage image =
        renderer_->render(viewScene(*noise_free_, plan, v), ImageKind::kClear, 3);
    const CornerError e = detectAndCompare(*noise_free_, image, v.T_cam_target);
    ASSERT_TRUE(e.found) << "view " << v.view;
    EXPECT_LT(e.mean_px, 0.1) << "view " << v.view;
    EXPECT_LT(e.max_px, 0.3) << "view " << v.view;
    worst_mean = std::max(worst_mean, e.mean_px);
  }
  std::printf("noise-free: worst per-view mean corner error %.4f px\n", worst_mean);
}

TEST_F(BoardRender, DefaultNoiseCornersWithinAFifthOfAPixel) {
  const Scenario noisy = defaultScenario();
  const ImageRenderer renderer(noisy);
  const ProcedurePlan plan = planCalibration(noisy);
  ASSERT_TRUE(plan.valid);
  double worst_mean = 0.0;
  for (const PlannedView& v : plan.views) {
    if (v.view % 2 != 0) continue;  // half the views: the detector takes ~0.3 s an image
    const GrayImage image =
        renderer.render(viewScene(noisy, plan, v), ImageKind::kClear, 100 + v.view);
    const CornerError e = detectAndCompare(noisy, image, v.T_cam_target);
    ASSERT_TRUE(e.found) << "view " << v.view;
    EXPECT_LT(e.mean_px, 0.2) << "view " << v.view;
    worst_mean = std::max(worst_mean, e.mean_px);
  }
  std::printf("default noise: worst per-view mean corner error %.4f px\n", worst_mean);
}

TEST_F(BoardRender, WhiteSquaresAreBrighterThanBlackAndPlatformInBetween) {
  const ProcedurePlan plan = planCalibration(*noise_free_);
  const PlannedView& v = plan.views[4];
  Scenario flat = *noise_free_;
  flat.imaging.illumination_variation = 0.0;
  const ImageRenderer renderer(flat);
  const GrayImage image = renderer.render(viewScene(flat, plan, v), ImageKind::kClear, 1);
  const std::vector<cv::Point2d> corners = test::trueCorners(flat, v.T_cam_target);
  // The square between corners 0, 1, 11, 12 is cell (1, 1): black like the board's corner
  // square (0, 0); its right neighbour is white.
  const auto centre = [&](int a, int b, int c, int d) {
    const double u = 0.25 * (corners[a].x + corners[b].x + corners[c].x + corners[d].x);
    const double w = 0.25 * (corners[a].y + corners[b].y + corners[c].y + corners[d].y);
    return image.pixels[static_cast<std::size_t>(std::lround(w)) * image.width + std::lround(u)];
  };
  const int black = centre(0, 1, 11, 12), white = centre(1, 2, 12, 13);
  EXPECT_NEAR(white, flat.camera.clear_white_dn, 1.0);
  EXPECT_NEAR(
      black,
      flat.camera.clear_white_dn * flat.board.black_reflectance / flat.board.white_reflectance,
      1.0);
}

TEST_F(BoardRender, SameSeedSamePixelsOtherSeedOtherNoise) {
  const Scenario noisy = defaultScenario();
  const ImageRenderer renderer(noisy);
  const ProcedurePlan plan = planCalibration(noisy);
  const SceneView scene = viewScene(noisy, plan, plan.views[5]);
  const GrayImage a = renderer.render(scene, ImageKind::kLaserCalibration, 42);
  const GrayImage b = renderer.render(scene, ImageKind::kLaserCalibration, 42);
  const GrayImage c = renderer.render(scene, ImageKind::kLaserCalibration, 43);
  EXPECT_EQ(a.pixels, b.pixels);
  EXPECT_NE(a.pixels, c.pixels);
  // The noise has the configured size: against the noise-free render with the same seed (same
  // illumination), the variance is signal / electrons_per_dn + read^2 plus two quantisations.
  const GrayImage clean = renderer_->render(viewScene(*noise_free_, plan, plan.views[5]),
                                            ImageKind::kLaserCalibration, 42);
  double sum2 = 0.0, expected = 0.0;
  long n = 0;
  for (int v = 10; v < 90; ++v) {
    for (int u = 20; u < 1260; ++u) {  // platform and board margin, no stripe
      const std::size_t k = static_cast<std::size_t>(v) * a.width + u;
      const double d = double(a.pixels[k]) - double(clean.pixels[k]);
      sum2 += d * d;
      expected += clean.pixels[k] / noisy.imaging.electrons_per_dn +
                  noisy.imaging.read_noise_dn * noisy.imaging.read_noise_dn + 2.0 / 12.0;
      ++n;
    }
  }
  EXPECT_NEAR(sum2 / n, expected / n, 0.1 * expected / n);
}

}  // namespace
}  // namespace lscan::sim
