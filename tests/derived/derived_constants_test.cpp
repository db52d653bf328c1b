// The image-dependent constants of calibration follow the image: the chessboard's measured edge
// spread grows with the rendered optical blur (and the pre-smoothing shrinks), the corners stay
// within bounds of the truth (cv::projectPoints) at three blur levels, and Steger's smoothing
// derived from a stripe's width grows with the stripe.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <limits>
#include <opencv2/calib3d.hpp>
#include <vector>

#include "calib/camera_calibration.hpp"
#include "pipeline/stripe_extractor.hpp"
#include "pipeline/stripe_profile.hpp"
#include "sim/image_renderer.hpp"
#include "sim/procedure.hpp"
#include "sim/scenario.hpp"

namespace lscan {
namespace {

calib::BoardSpec boardOf(const sim::Scenario& s) {
  calib::BoardSpec b;
  b.type = calib::BoardType::kChessboard;
  b.cols = s.board.square_cols - 1;
  b.rows = s.board.square_rows - 1;
  b.spacing_mm = s.board.square_mm;
  return b;
}

/// True pixels of the inner corners (row-major, corner 0 at the target origin), by OpenCV.
std::vector<Eigen::Vector2d> trueCorners(const sim::Scenario& s, const Eigen::Isometry3d& T) {
  std::vector<cv::Point3d> pts;
  for (int r = 0; r < s.board.square_rows - 1; ++r) {
    for (int c = 0; c < s.board.square_cols - 1; ++c) {
      const Eigen::Vector3d p = T * Eigen::Vector3d(c * s.board.square_mm, r * s.board.square_mm, 0);
      pts.emplace_back(p.x(), p.y(), p.z());
    }
  }
  const auto& m = s.camera.model;
  const cv::Mat K = (cv::Mat_<double>(3, 3) << m.fx, 0, m.cx, 0, m.fy, m.cy, 0, 0, 1);
  const cv::Mat dist = (cv::Mat_<double>(1, 5) << m.distortion[0], m.distortion[1],
                        m.distortion[2], m.distortion[3], m.distortion[4]);
  std::vector<cv::Point2d> uv;
  cv::projectPoints(pts, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, dist, uv);
  std::vector<Eigen::Vector2d> out;
  for (const cv::Point2d& p : uv) out.emplace_back(p.x, p.y);
  return out;
}

struct BlurResult {
  double edge_sigma_px = 0.0;  // median over the views
  double presmooth_px = 0.0;   // median over the views
  double corner_rms_px = 0.0;  // detected vs true, per axis, over every corner of every view
  int views = 0;
};

/// Renders the paper's step-1 and step-2 board views (default noise) with optical blur `blur`,
/// detects them with the derived settings and compares with the truth.
BlurResult measureAtBlur(double blur) {
  sim::Scenario s = sim::defaultScenario();
  s.imaging.blur_sigma_px = blur;
  const sim::ImageRenderer renderer(s);
  const sim::ProcedurePlan plan = sim::planCalibration(s);
  EXPECT_TRUE(plan.valid) << plan.reason;
  const calib::BoardSpec board = boardOf(s);
  std::vector<double> edges, smooths;
  double sum_sq = 0.0;
  int n = 0;
  BlurResult r;
  for (const sim::PlannedView& v : plan.views) {
    if (v.view % 3 != 0) continue;  // 4 of the 10 views: both steps, CI-sized
    const sim::SceneView scene = sim::viewScene(s, plan, v);
    const GrayImage img = renderer.render(scene, sim::ImageKind::kClear, 50 + v.view);
    const calib::BoardDetection d = calib::detectBoard(img.view(), board);
    EXPECT_TRUE(d.found) << "blur " << blur << " view " << v.view << ": " << d.reason;
    if (!d.found) continue;
    ++r.views;
    edges.push_back(d.edge_sigma_px);
    smooths.push_back(d.presmooth_sigma_px);
    // The numbering is not under test here: each detected corner against its nearest true one.
    const std::vector<Eigen::Vector2d> truth = trueCorners(s, scene.T_cam_target);
    for (const Eigen::Vector2d& p : d.features_px) {
      double best = std::numeric_limits<double>::infinity();
      for (const Eigen::Vector2d& t : truth) best = std::min(best, (p - t).squaredNorm());
      sum_sq += best;
      n += 2;
    }
  }
  std::sort(edges.begin(), edges.end());
  std::sort(smooths.begin(), smooths.end());
  if (!edges.empty()) {
    r.edge_sigma_px = edges[edges.size() / 2];
    r.presmooth_px = smooths[smooths.size() / 2];
  }
  r.corner_rms_px = n ? std::sqrt(sum_sq / n) : 1e9;
  return r;
}

TEST(DerivedConstants, CornerSettingsFollowTheBlur) {
  const double blurs[3] = {0.4, 0.7, 1.3};
  BlurResult r[3];
  for (int k = 0; k < 3; ++k) {
    r[k] = measureAtBlur(blurs[k]);
    // The edge spread is the optics' blur with the pixel's own box (1/12 px^2) in quadrature.
    const double expected = std::sqrt(blurs[k] * blurs[k] + 1.0 / 12.0);
    std::printf("[ measured ] blur %.1f px: edge sigma %.3f px (optics + pixel %.3f), "
                "pre-smoothing %.3f px, corner RMS vs truth %.4f px over %d views\n",
                blurs[k], r[k].edge_sigma_px, expected, r[k].presmooth_px, r[k].corner_rms_px,
                r[k].views);
    EXPECT_EQ(r[k].views, 4);
    EXPECT_NEAR(r[k].edge_sigma_px, expected, 0.15) << "blur " << blurs[k];
    // The pre-smoothing is the band-limit rule applied to what was measured.
    EXPECT_NEAR(r[k].presmooth_px, calib::subpixPresmoothSigmaPx(r[k].edge_sigma_px), 0.1);
    EXPECT_LT(r[k].corner_rms_px, 0.05) << "blur " << blurs[k];
  }
  EXPECT_LT(r[0].edge_sigma_px, r[1].edge_sigma_px);
  EXPECT_LT(r[1].edge_sigma_px, r[2].edge_sigma_px);
  EXPECT_GT(r[0].presmooth_px, r[1].presmooth_px);
  EXPECT_GT(r[1].presmooth_px, r[2].presmooth_px);
}

TEST(DerivedConstants, EdgeSpreadNeedsAGrid) {
  const GrayImage blank(200, 200, 128);
  // A flat image has no edges to measure; a wrong corner count is refused.
  std::vector<Eigen::Vector2d> grid;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) grid.emplace_back(40 + 50 * c, 40 + 50 * r);
  EXPECT_FALSE(calib::measureChessboardEdgeSigmaPx(blank.view(), grid, 3, 3).has_value());
  EXPECT_FALSE(calib::measureChessboardEdgeSigmaPx(blank.view(), grid, 4, 3).has_value());
  // The rule: none for a blurred image, the band limit for a perfectly sharp one.
  EXPECT_DOUBLE_EQ(calib::subpixPresmoothSigmaPx(2.0), 0.0);
  EXPECT_DOUBLE_EQ(calib::subpixPresmoothSigmaPx(0.0),
                   calib::BoardDetectionOptions{}.subpix_band_limit_sigma_px);
}

/// A near-horizontal Gaussian stripe of 1-sigma `sigma` px (pixel-integrated), peak 200 DN.
GrayImage stripeImage(double sigma) {
  GrayImage g(400, 120);
  for (int u = 0; u < g.width; ++u) {
    const double centre = 60.0 + 0.05 * u;
    for (int v = 0; v < g.height; ++v) {
      const double a = (v - 0.5 - centre) / (std::sqrt(2.0) * sigma);
      const double b = (v + 0.5 - centre) / (std::sqrt(2.0) * sigma);
      const double value = 200.0 * sigma * std::sqrt(M_PI / 2.0) * (std::erf(b) - std::erf(a));
      g.pixels[static_cast<std::size_t>(v * g.width + u)] =
          static_cast<std::uint8_t>(std::clamp(std::lround(value), 0L, 255L));
    }
  }
  return g;
}

double derivedStegerSigma(double sigma) {
  const GrayImage img = stripeImage(sigma);
  pipeline::StripeExtractor extractor(img.width, img.height);
  pipeline::StripeProfile profile;
  extractor.extract(img.view(), profile);
  std::vector<double> widths;
  pipeline::appendStripeWidths(profile, widths);
  EXPECT_GT(widths.size(), 300u);
  std::sort(widths.begin(), widths.end());
  return pipeline::stegerSigmaForStripeWidth(widths.empty() ? 0.0 : widths[widths.size() / 2]);
}

TEST(DerivedConstants, StegerSigmaFollowsTheStripeWidth) {
  const double thin = derivedStegerSigma(1.2), wide = derivedStegerSigma(3.0);
  std::printf("[ measured ] derived Steger sigma: %.3f px for a 1.2 px stripe, %.3f px for 3.0 px\n",
              thin, wide);
  // The matched filter: the stripe's own sigma (with the pixel's box in quadrature).
  EXPECT_NEAR(thin, std::sqrt(1.2 * 1.2 + 1.0 / 12.0), 0.15);
  EXPECT_NEAR(wide, std::sqrt(3.0 * 3.0 + 1.0 / 12.0), 0.2);
  EXPECT_DOUBLE_EQ(pipeline::stegerSigmaForStripeWidth(std::nan("")), 1.5);
  EXPECT_DOUBLE_EQ(pipeline::stegerSigmaForStripeWidth(100.0), 6.0);
  EXPECT_DOUBLE_EQ(pipeline::stegerSigmaForStripeWidth(0.5), 1.0);
}

}  // namespace
}  // namespace lscan
