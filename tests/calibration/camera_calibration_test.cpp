// Camera calibration (paper III-B): chessboard views rendered here from a known camera (the
// paper's intrinsics, k1 = -0.08, k2 = 0.12) and known board poses are detected and calibrated
// back; the canonical numbering survives a half-turned image; blank images are skipped; the
// half-turn consistency rule makes ambiguous boards agree with the robot motion.
#include "calib/camera_calibration.hpp"

#include <gtest/gtest.h>

#include <cmath>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgproc.hpp>
#include <random>
#include <vector>

namespace lscan::calib {
namespace {

constexpr int kWidth = 1280;
constexpr int kHeight = 1024;
constexpr double kFx = 2545.694, kFy = 2545.396, kCx = 637.162, kCy = 509.826;
constexpr double kK1 = -0.08, kK2 = 0.12;

BoardSpec chessboard() {
  BoardSpec b;
  b.type = BoardType::kChessboard;
  b.cols = 11;
  b.rows = 8;
  b.spacing_mm = 10.0;
  return b;
}

cv::Mat trueK() { return (cv::Mat_<double>(3, 3) << kFx, 0, kCx, 0, kFy, kCy, 0, 0, 1); }
cv::Mat trueDist() { return (cv::Mat_<double>(1, 5) << kK1, kK2, 0, 0, 0); }

/// Undistorted normalised coordinates at the pixel corners (u - 0.5, v - 0.5), (W+1) x (H+1),
/// computed once with OpenCV; sub-pixel samples interpolate bilinearly inside a pixel.
const std::vector<cv::Point2d>& cornerRays() {
  static const std::vector<cv::Point2d> rays = [] {
    std::vector<cv::Point2d> px;
    px.reserve(static_cast<std::size_t>((kWidth + 1) * (kHeight + 1)));
    for (int v = 0; v <= kHeight; ++v)
      for (int u = 0; u <= kWidth; ++u) px.emplace_back(u - 0.5, v - 0.5);
    std::vector<cv::Point2d> out;
    cv::undistortPoints(
        px, out, trueK(), trueDist(), cv::noArray(), cv::noArray(),
        cv::TermCriteria(cv::TermCriteria::COUNT + cv::TermCriteria::EPS, 50, 1e-14));
    return out;
  }();
  return rays;
}

/// Renders the chessboard (square (0,0) = [0,10] x [0,10] mm dark, 12 x 9 squares, a 10 mm white
/// margin, grey background) seen with T_cam_target: per pixel 4 x 4 samples, each an undistorted
/// ray cut with the board plane (eq. 10), then a light blur and fixed-seed noise.
cv::Mat render(const Eigen::Isometry3d& T_cam_target, std::uint64_t seed) {
  const std::vector<cv::Point2d>& rays = cornerRays();
  const BoardSpec b = chessboard();
  const double s = b.spacing_mm;
  const Eigen::Matrix3d R_target_cam = T_cam_target.linear().transpose();
  const Eigen::Vector3d a = T_cam_target.linear().col(2);
  const double a_dot_t = a.dot(T_cam_target.translation());
  const Eigen::Vector3d t = T_cam_target.translation();
  cv::Mat img(kHeight, kWidth, CV_8UC1);
  constexpr int kSub = 4;
  for (int v = 0; v < kHeight; ++v) {
    for (int u = 0; u < kWidth; ++u) {
      const auto ray = [&](int du, int dv) {
        return rays[static_cast<std::size_t>((v + dv) * (kWidth + 1) + (u + du))];
      };
      const cv::Point2d r00 = ray(0, 0), r10 = ray(1, 0), r01 = ray(0, 1), r11 = ray(1, 1);
      double sum = 0.0;
      for (int sy = 0; sy < kSub; ++sy) {
        for (int sx = 0; sx < kSub; ++sx) {
          const double fx = (sx + 0.5) / kSub, fy = (sy + 0.5) / kSub;
          const cv::Point2d xy =
              (1 - fy) * ((1 - fx) * r00 + fx * r10) + fy * ((1 - fx) * r01 + fx * r11);
          const Eigen::Vector3d r(xy.x, xy.y, 1.0);
          const double ar = a.dot(r);
          double value = 110.0;  // background
          if (ar > 1e-9 && a_dot_t / ar > 0.0) {
            const Eigen::Vector3d p = R_target_cam * (r * (a_dot_t / ar) - t);
            const double X = p.x(), Y = p.y();
            if (X >= -2 * s && X <= (b.cols + 1) * s && Y >= -2 * s && Y <= (b.rows + 1) * s) {
              value = 225.0;  // white margin
              if (X >= -s && X < b.cols * s && Y >= -s && Y < b.rows * s) {
                const long k =
                    static_cast<long>(std::floor(X / s)) + static_cast<long>(std::floor(Y / s));
                value = (k % 2 == 0) ? 30.0 : 225.0;
              }
            }
          }
          sum += value;
        }
      }
      img.at<std::uint8_t>(v, u) = cv::saturate_cast<std::uint8_t>(sum / (kSub * kSub));
    }
  }
  cv::GaussianBlur(img, img, cv::Size(5, 5), 0.7);
  cv::Mat noise(img.size(), CV_16SC1);
  cv::theRNG().state = seed;
  cv::randn(noise, 0.0, 2.0);
  cv::Mat img16;
  img.convertTo(img16, CV_16SC1);
  img16 += noise;
  img16.convertTo(img, CV_8UC1);
  return img;
}

/// Board pose: centre of the inner-corner grid at (ox, oy, depth) in the camera frame, board
/// rotated by Rx(ax) Ry(ay) Rz(az) (degrees); z stays away from the camera for |ax|, |ay| < 90.
Eigen::Isometry3d boardPose(double ax, double ay, double az, double depth, double ox = 0.0,
                            double oy = 0.0) {
  const double d = M_PI / 180.0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(ax * d, Eigen::Vector3d::UnitX()) *
                Eigen::AngleAxisd(ay * d, Eigen::Vector3d::UnitY()) *
                Eigen::AngleAxisd(az * d, Eigen::Vector3d::UnitZ()))
                   .toRotationMatrix();
  const Eigen::Vector3d centre_board(50.0, 35.0, 0.0);
  T.translation() = Eigen::Vector3d(ox, oy, depth) - T.linear() * centre_board;
  return T;
}

/// Whether the whole board (squares and part of the margin) projects inside the image.
bool boardVisible(const Eigen::Isometry3d& T_cam_target) {
  std::vector<cv::Point3d> corners = {{-15, -15, 0}, {125, -15, 0}, {125, 95, 0}, {-15, 95, 0}};
  cv::Mat R(3, 3, CV_64F), rvec, tvec(3, 1, CV_64F);
  for (int i = 0; i < 3; ++i) {
    for (int j = 0; j < 3; ++j) R.at<double>(i, j) = T_cam_target.linear()(i, j);
    tvec.at<double>(i) = T_cam_target.translation()(i);
  }
  cv::Rodrigues(R, rvec);
  std::vector<cv::Point2d> uv;
  cv::projectPoints(corners, rvec, tvec, trueK(), trueDist(), uv);
  for (const cv::Point2d& p : uv)
    if (p.x < 5 || p.y < 5 || p.x > kWidth - 6 || p.y > kHeight - 6) return false;
  return true;
}

/// The 120 x 90 mm board does not fit the 126 x 101 mm field of view at 250 mm once tilted, so
/// the views stand at 330-395 mm; tilts up to 28 degrees, one half-turned board. Every board is
/// turned a few degrees in-plane: edges aligned with the pixel grid would quantise the 4 x 4 box
/// filter's edge positions to 1/4 px and bias the detected corners by up to ~0.1 px.
std::vector<Eigen::Isometry3d> viewPoses() {
  return {boardPose(0, 0, 7, 345),     boardPose(20, 0, 3, 330),   boardPose(-20, 0, -3, 330),
          boardPose(0, 20, -6, 330),   boardPose(0, -20, 4, 330),  boardPose(15, 15, 8, 365),
          boardPose(-15, 15, -6, 365), boardPose(15, -15, 5, 365), boardPose(-15, -15, 5, 365),
          boardPose(8, -10, 186, 355), boardPose(28, 0, 4, 395),   boardPose(0, -28, -5, 395)};
}

ImageView viewOf(const cv::Mat& m) {
  return {m.ptr<std::uint8_t>(0), m.cols, m.rows, static_cast<std::ptrdiff_t>(m.step[0])};
}

struct Rendered {
  std::vector<Eigen::Isometry3d> poses;
  std::vector<cv::Mat> images;
};

const Rendered& renderedViews() {
  static const Rendered r = [] {
    Rendered out;
    out.poses = viewPoses();
    for (std::size_t k = 0; k < out.poses.size(); ++k)
      out.images.push_back(render(out.poses[k], 1000 + k));
    return out;
  }();
  return r;
}

TEST(CameraCalibration, BoardPointsLayout) {
  const std::vector<Eigen::Vector3d> p = boardPointsTargetMm(chessboard());
  ASSERT_EQ(p.size(), 88u);
  EXPECT_EQ(p[1], Eigen::Vector3d(10, 0, 0));
  EXPECT_EQ(p[11], Eigen::Vector3d(0, 10, 0));
  BoardSpec asym;
  asym.type = BoardType::kAsymmetricCircles;
  asym.cols = 4;
  asym.rows = 11;
  asym.spacing_mm = 5.0;
  const std::vector<Eigen::Vector3d> q = boardPointsTargetMm(asym);
  EXPECT_EQ(q[4], Eigen::Vector3d(5, 5, 0));  // row 1 is offset by one spacing
}

TEST(CameraCalibration, SyntheticViewsRecoverTheCamera) {
  const Rendered& r = renderedViews();
  for (std::size_t k = 0; k < r.poses.size(); ++k)
    ASSERT_TRUE(boardVisible(r.poses[k])) << "view " << k;
  const cv::Mat blank(kHeight, kWidth, CV_8UC1, cv::Scalar(128));
  std::vector<CalibrationImage> images;
  for (std::size_t k = 0; k < r.images.size(); ++k)
    images.push_back({viewOf(r.images[k]), static_cast<int>(k), 0, std::nullopt});
  images.push_back({viewOf(blank), 99, 0, std::nullopt});

  const CameraCalibrationResult res = calibrateCamera(images, chessboard());
  ASSERT_TRUE(res.valid) << res.reason;
  ASSERT_EQ(res.skipped.size(), 1u);
  EXPECT_EQ(res.skipped[0].view, 99);
  EXPECT_NE(res.skipped[0].reason.find("not found"), std::string::npos);
  ASSERT_EQ(res.views.size(), r.images.size());

  const CameraModel& c = res.camera;
  EXPECT_EQ(c.width, kWidth);
  EXPECT_EQ(c.height, kHeight);
  EXPECT_NEAR(c.fx / kFx, 1.0, 1e-3);
  EXPECT_NEAR(c.fy / kFy, 1.0, 1e-3);
  EXPECT_NEAR(c.cx, kCx, 1.0);
  EXPECT_NEAR(c.cy, kCy, 1.0);
  EXPECT_NEAR(c.distortion[0], kK1, 0.02);
  EXPECT_LT(res.rms_px, 0.1);
  EXPECT_GT(res.fx_sigma_px, 0.0);
  EXPECT_LT(res.fx_sigma_px, 0.001 * kFx);
  std::printf(
      "[ measured ] fx %.3f (%.4f %%) fy %.3f (%.4f %%) cx %.3f cy %.3f k1 %.4f k2 %.4f "
      "rms %.4f px, sigma fx %.3f cx %.3f cy %.3f px\n",
      c.fx, 100 * (c.fx / kFx - 1), c.fy, 100 * (c.fy / kFy - 1), c.cx, c.cy, c.distortion[0],
      c.distortion[1], res.rms_px, res.fx_sigma_px, res.cx_sigma_px, res.cy_sigma_px);

  // The canonical numbering reproduces the rendered board frame in every view (including the
  // half-turned board of view 9): T_cam_target matches the truth.
  for (const CalibratedView& v : res.views) {
    const Eigen::Isometry3d& truth = r.poses[static_cast<std::size_t>(v.view)];
    const double angle =
        Eigen::AngleAxisd(truth.rotation().transpose() * v.T_cam_target.rotation()).angle();
    EXPECT_LT(angle, 0.005) << "view " << v.view;
    EXPECT_LT((truth.translation() - v.T_cam_target.translation()).norm(), 1.0)
        << "view " << v.view;
    EXPECT_LT(v.rms_px, 0.15);
    EXPECT_FALSE(v.half_turned);
    EXPECT_GT(v.T_cam_target.linear()(2, 2), 0.0);  // z into the board, away from the camera
  }
}

/// RMS distance (px) of the detected corners from the true projections, over every rendered view.
double cornerRmsAgainstTruth(const BoardDetectionOptions& options) {
  const Rendered& r = renderedViews();
  const std::vector<Eigen::Vector3d> board = boardPointsTargetMm(chessboard());
  std::vector<cv::Point3d> object;
  for (const Eigen::Vector3d& p : board) object.emplace_back(p.x(), p.y(), p.z());
  double sum_sq = 0.0;
  int n = 0;
  for (std::size_t k = 0; k < r.poses.size(); ++k) {
    const BoardDetection d = detectBoard(viewOf(r.images[k]), chessboard(), options);
    EXPECT_TRUE(d.found) << "view " << k;
    if (!d.found) continue;
    cv::Mat R(3, 3, CV_64F), rvec, tvec(3, 1, CV_64F);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) R.at<double>(i, j) = r.poses[k].linear()(i, j);
      tvec.at<double>(i) = r.poses[k].translation()(i);
    }
    cv::Rodrigues(R, rvec);
    std::vector<cv::Point2d> uv;
    cv::projectPoints(object, rvec, tvec, trueK(), trueDist(), uv);
    for (std::size_t i = 0; i < uv.size(); ++i) {
      sum_sq += (d.features_px[i] - Eigen::Vector2d(uv[i].x, uv[i].y)).squaredNorm();
      ++n;
    }
  }
  return n ? std::sqrt(sum_sq / n) : 1e9;
}

// cornerSubPix on a smoothed copy (BoardDetectionOptions::subpix_presmooth_sigma_px, derived from
// the image's edge spread by default) is closer to
// the true corners than on the sharp image, whose finite-difference gradients of interpolated
// samples depend on the corner's sub-pixel phase.
TEST(CameraCalibration, PresmoothingMakesCornersMoreAccurate) {
  BoardDetectionOptions sharp;
  sharp.subpix_presmooth_sigma_px = 0.0;
  const double rms_sharp = cornerRmsAgainstTruth(sharp);
  const double rms_smoothed = cornerRmsAgainstTruth(BoardDetectionOptions{});
  std::printf("[ measured ] corner RMS vs truth: sharp %.4f px, smoothed (derived sigma) %.4f px\n",
              rms_sharp, rms_smoothed);
  EXPECT_LT(rms_smoothed, rms_sharp);
  EXPECT_LT(rms_smoothed, 0.05);
}

TEST(CameraCalibration, HalfTurnedImageKeepsTheNumbering) {
  const Rendered& r = renderedViews();
  cv::Mat turned;
  cv::rotate(r.images[3], turned, cv::ROTATE_180);
  const BoardDetection a = detectBoard(viewOf(r.images[3]), chessboard());
  const BoardDetection b = detectBoard(viewOf(turned), chessboard());
  ASSERT_TRUE(a.found) << a.reason;
  ASSERT_TRUE(b.found) << b.reason;
  EXPECT_FALSE(a.ambiguous_180);  // 11 + 8 is odd: the colours decide
  EXPECT_FALSE(b.ambiguous_180);
  ASSERT_EQ(a.features_px.size(), b.features_px.size());
  double worst = 0.0;
  for (std::size_t k = 0; k < a.features_px.size(); ++k) {
    // Pixel centres: u -> W - 1 - u, v -> H - 1 - v under a half turn.
    const Eigen::Vector2d expected(kWidth - 1 - a.features_px[k].x(),
                                   kHeight - 1 - a.features_px[k].y());
    worst = std::max(worst, (b.features_px[k] - expected).norm());
  }
  EXPECT_LT(worst, 0.25);  // detector noise; a wrong numbering is off by >= 1 square (75 px)
  // Both use the classic detector as well (fallback path) with the same numbering.
  BoardDetectionOptions classic;
  classic.use_sector_based = false;
  const BoardDetection c = detectBoard(viewOf(turned), chessboard(), classic);
  ASSERT_TRUE(c.found) << c.reason;
  for (std::size_t k = 0; k < c.features_px.size(); ++k)
    EXPECT_LT((c.features_px[k] - b.features_px[k]).norm(), 0.3) << k;
}

TEST(CameraCalibration, BadInputsAreReported) {
  const cv::Mat blank(kHeight, kWidth, CV_8UC1, cv::Scalar(0));
  const BoardDetection d = detectBoard(viewOf(blank), chessboard());
  EXPECT_FALSE(d.found);
  EXPECT_FALSE(d.reason.empty());
  // Too few views: valid = false with a reason.
  std::vector<CalibrationImage> two = {{viewOf(renderedViews().images[0]), 0, 0, std::nullopt},
                                       {viewOf(blank), 1, 0, std::nullopt}};
  const CameraCalibrationResult res = calibrateCamera(two, chessboard());
  EXPECT_FALSE(res.valid);
  EXPECT_NE(res.reason.find("only 1"), std::string::npos) << res.reason;
  EXPECT_EQ(res.skipped.size(), 1u);
}

/// Circles drawn nearly fronto-parallel (board x -> +u, y -> +v, ~6 px per mm): the canonical
/// numbering is then the drawn layout itself.
cv::Mat drawCircles(const BoardSpec& board, bool inverted, std::vector<Eigen::Vector2d>& drawn) {
  const std::uint8_t bg = inverted ? 20 : 235, fg = inverted ? 235 : 20;
  cv::Mat img(700, 900, CV_8UC1, cv::Scalar(bg));
  drawn.clear();
  constexpr int kShift = 4;  // sub-pixel circle centres
  // A slightly rotated, anisotropic view (handedness kept), so that no lattice direction of the
  // asymmetric grid is exactly as long as another.
  const Eigen::Matrix2d M =
      6.0 * Eigen::Rotation2Dd(0.08).toRotationMatrix() * Eigen::Vector2d(1.0, 1.1).asDiagonal();
  for (const Eigen::Vector3d& p : boardPointsTargetMm(board)) {
    const Eigen::Vector2d uv = Eigen::Vector2d(150.0, 110.0) + M * p.head<2>();
    drawn.push_back(uv);
    cv::circle(img,
               cv::Point(static_cast<int>(std::lround(uv.x() * 16)),
                         static_cast<int>(std::lround(uv.y() * 16))),
               static_cast<int>(std::lround(0.3 * board.spacing_mm * 6.0 * 16)), cv::Scalar(fg),
               cv::FILLED, cv::LINE_AA, kShift);
  }
  cv::GaussianBlur(img, img, cv::Size(3, 3), 0.8);
  return img;
}

TEST(CameraCalibration, CircleGridsNumberedCanonically) {
  BoardSpec asym;
  asym.type = BoardType::kAsymmetricCircles;
  asym.cols = 4;
  asym.rows = 11;  // odd rows: no symmetry survives the handedness rule
  asym.spacing_mm = 8.0;
  BoardSpec sym;
  sym.type = BoardType::kCircles;
  sym.cols = 7;
  sym.rows = 5;
  sym.spacing_mm = 12.0;
  for (const BoardSpec& base : {asym, sym}) {
    for (bool inverted : {false, true}) {
      BoardSpec board = base;
      board.inverted = inverted;
      std::vector<Eigen::Vector2d> drawn;
      const cv::Mat img = drawCircles(board, inverted, drawn);
      const cv::Mat copy = img.clone();
      const BoardDetection d = detectBoard(viewOf(img), board);
      EXPECT_EQ(cv::norm(img, copy, cv::NORM_INF), 0.0);  // the input is left untouched
      ASSERT_TRUE(d.found) << d.reason << " type " << static_cast<int>(board.type) << " inv "
                           << inverted;
      EXPECT_EQ(d.ambiguous_180, board.type == BoardType::kCircles);
      double worst = 0.0;
      for (std::size_t k = 0; k < drawn.size(); ++k)
        worst = std::max(worst, (d.features_px[k] - drawn[k]).norm());
      EXPECT_LT(worst, 0.2) << "type " << static_cast<int>(board.type) << " inv " << inverted;

      // Half-turned image: the asymmetric grid keeps its physical numbering; the symmetric grid
      // is renumbered by the image rule (+x to the right), i.e. again the drawn layout order.
      cv::Mat turned;
      cv::rotate(img, turned, cv::ROTATE_180);
      const BoardDetection t = detectBoard(viewOf(turned), board);
      ASSERT_TRUE(t.found) << t.reason << " type " << static_cast<int>(board.type) << " inv "
                           << inverted;
      worst = 0.0;
      for (std::size_t k = 0; k < drawn.size(); ++k) {
        const Eigen::Vector2d expected =
            board.type == BoardType::kAsymmetricCircles
                ? Eigen::Vector2d(img.cols - 1 - drawn[k].x(), img.rows - 1 - drawn[k].y())
                : Eigen::Vector2d(img.cols - 1 - drawn[drawn.size() - 1 - k].x(),
                                  img.rows - 1 - drawn[drawn.size() - 1 - k].y());
        worst = std::max(worst, (t.features_px[k] - expected).norm());
      }
      EXPECT_LT(worst, 0.2) << "turned, type " << static_cast<int>(board.type) << " inv "
                            << inverted;
    }
  }
}

/// Projected (not rendered) features of a colour-symmetric board (10 x 8: cols + rows even) for
/// views of one placement taken from 6 robot poses, some numbered from the other end.
struct AmbiguousScene {
  BoardSpec board;
  std::vector<ViewFeatures> views;
  std::vector<Eigen::Isometry3d> T_cam_target_truth;
};

AmbiguousScene ambiguousScene(bool with_poses) {
  AmbiguousScene s;
  s.board = chessboard();
  s.board.cols = 10;
  const std::vector<Eigen::Vector3d> layout = boardPointsTargetMm(s.board);
  Eigen::Isometry3d T_end_cam = Eigen::Isometry3d::Identity();
  T_end_cam.linear() =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T_end_cam.translation() = Eigen::Vector3d(30, -20, 80);
  const std::vector<Eigen::Isometry3d> T_cam_target = {
      boardPose(0, 0, 10, 320, -5, 0), boardPose(20, 5, 30, 330, 5, 2),
      boardPose(-15, 10, 60, 330),     boardPose(5, -20, 95, 340, 3, -4),
      boardPose(18, 18, 120, 340),     boardPose(-10, -15, 150, 335)};
  const Eigen::Isometry3d T_base_target = Eigen::Isometry3d(Eigen::Translation3d(600, 0, 0));
  const std::vector<int> turned = {0, 1, 0, 1, 1, 0};
  for (std::size_t k = 0; k < T_cam_target.size(); ++k) {
    ViewFeatures v;
    v.view = static_cast<int>(k);
    v.target = 0;
    if (with_poses) v.T_base_end = T_base_target * (T_end_cam * T_cam_target[k]).inverse();
    cv::Mat R(3, 3, CV_64F), rvec, tvec(3, 1, CV_64F);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) R.at<double>(i, j) = T_cam_target[k].linear()(i, j);
      tvec.at<double>(i) = T_cam_target[k].translation()(i);
    }
    cv::Rodrigues(R, rvec);
    std::vector<cv::Point3d> obj;
    for (const Eigen::Vector3d& p : layout) obj.emplace_back(p.x(), p.y(), p.z());
    std::vector<cv::Point2d> uv;
    cv::projectPoints(obj, rvec, tvec, trueK(), trueDist(), uv);
    for (const cv::Point2d& p : uv) v.features_px.emplace_back(p.x, p.y);
    if (turned[k]) std::reverse(v.features_px.begin(), v.features_px.end());  // a half turn
    v.ambiguous_180 = true;
    s.views.push_back(std::move(v));
  }
  s.T_cam_target_truth = T_cam_target;
  return s;
}

/// Exact projections of the board in every view pose of viewPoses(), plus N(0, noise) per axis.
std::vector<ViewFeatures> projectedViews(double noise_px, std::uint64_t seed) {
  const std::vector<Eigen::Vector3d> board = boardPointsTargetMm(chessboard());
  std::vector<cv::Point3d> object;
  for (const Eigen::Vector3d& p : board) object.emplace_back(p.x(), p.y(), p.z());
  std::mt19937_64 rng(seed);
  std::normal_distribution<double> n(0.0, noise_px);
  std::vector<ViewFeatures> views;
  const std::vector<Eigen::Isometry3d> poses = viewPoses();
  for (std::size_t k = 0; k < poses.size(); ++k) {
    cv::Mat R(3, 3, CV_64F), rvec, tvec(3, 1, CV_64F);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) R.at<double>(i, j) = poses[k].linear()(i, j);
      tvec.at<double>(i) = poses[k].translation()(i);
    }
    cv::Rodrigues(R, rvec);
    std::vector<cv::Point2d> uv;
    cv::projectPoints(object, rvec, tvec, trueK(), trueDist(), uv);
    ViewFeatures v;
    v.view = static_cast<int>(k);
    for (const cv::Point2d& p : uv) v.features_px.emplace_back(p.x + n(rng), p.y + n(rng));
    views.push_back(std::move(v));
  }
  return views;
}

CameraModel trueCamera() {
  CameraModel c;
  c.width = kWidth;
  c.height = kHeight;
  c.fx = kFx;
  c.fy = kFy;
  c.cx = kCx;
  c.cy = kCy;
  c.distortion[0] = kK1;
  c.distortion[1] = kK2;
  return c;
}

// Too few usable views: the reason lists every view with the kind of its problem.
TEST(CameraCalibration, TooFewViewsListsEveryViewWithItsProblem) {
  std::vector<ViewFeatures> views = projectedViews(0.05, 3);
  views.resize(4);
  views[1].features_px.pop_back();  // wrong count
  for (std::size_t k = 0; k < views[2].features_px.size(); ++k) {  // all on one line: edge-on
    views[2].features_px[k] = Eigen::Vector2d(300.0 + 2.0 * k, 400.0 + 1.0 * k);
  }
  views[3].features_px[5] = views[3].features_px[6];  // two features coincide
  CameraCalibrationOptions o;
  o.min_views = 3;
  const CameraCalibrationResult res =
      calibrateCameraFromDetections(views, chessboard(), kWidth, kHeight, o);
  EXPECT_FALSE(res.valid);
  EXPECT_TRUE(res.too_few_views);
  ASSERT_EQ(res.skipped.size(), 3u);
  EXPECT_EQ(res.skipped[0].problem, ViewProblem::kWrongCount);
  EXPECT_EQ(res.skipped[1].problem, ViewProblem::kDegenerate);
  EXPECT_EQ(res.skipped[2].problem, ViewProblem::kDegenerate);
  EXPECT_NE(res.reason.find("only 1 of 4 views usable (need 3)"), std::string::npos) << res.reason;
  EXPECT_NE(res.reason.find("view 1: wrong count: 87 features, the board has 88"),
            std::string::npos)
      << res.reason;
  EXPECT_NE(res.reason.find("view 2: degenerate: the features lie on a line"), std::string::npos)
      << res.reason;
  EXPECT_NE(res.reason.find("view 3: degenerate: features 5 and 6"), std::string::npos)
      << res.reason;

  // From images: a blank image is "not found", named in the reason with its label.
  const cv::Mat blank(kHeight, kWidth, CV_8UC1, cv::Scalar(90));
  std::vector<CalibrationImage> images = {{viewOf(renderedViews().images[0]), 0, 0, std::nullopt},
                                          {viewOf(blank), 1, 0, std::nullopt}};
  const CameraCalibrationResult r2 = calibrateCamera(images, chessboard(), o);
  EXPECT_FALSE(r2.valid);
  EXPECT_NE(r2.reason.find("only 1 of 2 views usable (need 3):\n  view 1: not found: no 11 x 8 "
                           "chessboard in the image"),
            std::string::npos)
      << r2.reason;
  const std::string labelled =
      tooFewViewsReason(r2, 2, [](int v) { return "img" + std::to_string(v) + ".png"; });
  EXPECT_NE(labelled.find("  view 1 (img1.png): not found"), std::string::npos) << labelled;
}

// Known intrinsics: no Zhang; the camera is the given one and each pose comes from PnP.
TEST(CameraCalibration, KnownIntrinsicsGivePosesWithThatCamera) {
  const std::vector<ViewFeatures> views = projectedViews(0.05, 5);
  CameraCalibrationOptions o;
  o.fixed_camera = trueCamera();
  const CameraCalibrationResult res =
      calibrateCameraFromDetections(views, chessboard(), kWidth, kHeight, o);
  ASSERT_TRUE(res.valid) << res.reason;
  EXPECT_TRUE(res.intrinsics_fixed);
  EXPECT_EQ(res.camera.fx, kFx);
  EXPECT_EQ(res.camera.distortion[1], kK2);
  EXPECT_EQ(res.fx_sigma_px, 0.0);
  EXPECT_LT(res.rms_px, 0.1);
  const std::vector<Eigen::Isometry3d> poses = viewPoses();
  ASSERT_EQ(res.views.size(), poses.size());
  for (const CalibratedView& v : res.views) {
    const Eigen::Isometry3d& truth = poses[static_cast<std::size_t>(v.view)];
    EXPECT_LT((truth.translation() - v.T_cam_target.translation()).norm(), 0.1) << v.view;
    EXPECT_LT(Eigen::AngleAxisd(truth.rotation().transpose() * v.T_cam_target.rotation()).angle(),
              1e-3)
        << v.view;
  }
  // One view is enough with known intrinsics.
  const std::vector<ViewFeatures> one(views.begin(), views.begin() + 1);
  EXPECT_TRUE(calibrateCameraFromDetections(one, chessboard(), kWidth, kHeight, o).valid);
  // A camera of another image size is refused.
  o.fixed_camera->width = 640;
  const CameraCalibrationResult bad =
      calibrateCameraFromDetections(views, chessboard(), kWidth, kHeight, o);
  EXPECT_FALSE(bad.valid);
  EXPECT_NE(bad.reason.find("640x1024"), std::string::npos) << bad.reason;
}

// A prior pulls each parameter with a sigma toward the prior's value by inverse-variance
// weighting; fixed terms keep the prior's values.
TEST(CameraCalibration, PriorCombinesWithZhangAndFixedTermsKeepItsValues) {
  const std::vector<ViewFeatures> views = projectedViews(0.3, 9);
  CameraPrior prior;
  prior.camera = trueCamera();
  prior.camera.fx = kFx + 5.0;  // a prior off by 5 px
  CameraCalibrationOptions o;
  o.prior = prior;              // no sigma yet: Zhang's estimate from the prior's start
  o.fix_distortion[1] = true;   // k2 held at the prior's value
  const CameraCalibrationResult zhang =
      calibrateCameraFromDetections(views, chessboard(), kWidth, kHeight, o);
  ASSERT_TRUE(zhang.valid) << zhang.reason;
  ASSERT_GT(zhang.fx_sigma_px, 0.0);
  EXPECT_EQ(zhang.camera.distortion[1], kK2);
  EXPECT_EQ(zhang.distortion_sigma[1], 0.0);
  EXPECT_LT(std::abs(zhang.camera.fx - kFx), 4 * zhang.fx_sigma_px + 0.5);

  // With a sigma equal to Zhang's own, fx is the mean of the two, sigma / sqrt(2).
  o.prior->fx_sigma_px = zhang.fx_sigma_px;
  const CameraCalibrationResult res =
      calibrateCameraFromDetections(views, chessboard(), kWidth, kHeight, o);
  ASSERT_TRUE(res.valid) << res.reason;
  EXPECT_NEAR(res.camera.fx, 0.5 * (zhang.camera.fx + prior.camera.fx), 1e-6);
  EXPECT_NEAR(res.fx_sigma_px, zhang.fx_sigma_px / std::sqrt(2.0), 1e-9);
  EXPECT_EQ(res.camera.distortion[1], kK2);
  // Parameters without a prior sigma stay Zhang's.
  EXPECT_EQ(res.camera.cy, zhang.camera.cy);
  EXPECT_EQ(res.camera.fy, zhang.camera.fy);
  // The poses were re-solved with the combined fx: the reprojection error grew a little.
  EXPECT_GE(res.rms_px, zhang.rms_px - 1e-9);
}

/// A square 8 x 8 chessboard seen from six poses (robot poses when `with_poses`), each view's
/// features numbered from another corner (quarter turns 0, 1, 2, 3, 1, 2) as a detector might:
/// flagged ambiguous_90, as detectBoard flags a square board with an even number of corners.
/// `tilted_view` >= 0: that view's robot pose is tilted by 90 degrees (no numbering fits it).
AmbiguousScene quarterTurnScene(bool with_poses, int tilted_view = -1) {
  AmbiguousScene s;
  s.board = chessboard();
  s.board.cols = s.board.rows = 8;
  const int n = 8;
  const std::vector<Eigen::Vector3d> layout = boardPointsTargetMm(s.board);
  Eigen::Isometry3d T_end_cam = Eigen::Isometry3d::Identity();
  T_end_cam.linear() =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  T_end_cam.translation() = Eigen::Vector3d(30, -20, 80);
  const std::vector<Eigen::Isometry3d> T_cam_target = {
      boardPose(0, 0, 10, 320, -5, 0), boardPose(20, 5, 30, 330, 5, 2),
      boardPose(-15, 10, 60, 330),     boardPose(5, -20, 95, 340, 3, -4),
      boardPose(18, 18, 120, 340),     boardPose(-10, -15, 150, 335)};
  const Eigen::Isometry3d T_base_target = Eigen::Isometry3d(Eigen::Translation3d(600, 0, 0));
  const std::vector<int> turns = {0, 1, 2, 3, 1, 2};
  for (std::size_t k = 0; k < T_cam_target.size(); ++k) {
    ViewFeatures v;
    v.view = static_cast<int>(k);
    if (with_poses) {
      v.T_base_end = T_base_target * (T_end_cam * T_cam_target[k]).inverse();
      if (static_cast<int>(k) == tilted_view) {
        v.T_base_end = *v.T_base_end * Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitX());
      }
    }
    cv::Mat R(3, 3, CV_64F), rvec, tvec(3, 1, CV_64F);
    for (int i = 0; i < 3; ++i) {
      for (int j = 0; j < 3; ++j) R.at<double>(i, j) = T_cam_target[k].linear()(i, j);
      tvec.at<double>(i) = T_cam_target[k].translation()(i);
    }
    cv::Rodrigues(R, rvec);
    std::vector<cv::Point3d> obj;
    for (const Eigen::Vector3d& p : layout) obj.emplace_back(p.x(), p.y(), p.z());
    std::vector<cv::Point2d> uv;
    cv::projectPoints(obj, rvec, tvec, trueK(), trueDist(), uv);
    std::vector<Eigen::Vector2d> f;
    for (const cv::Point2d& p : uv) f.emplace_back(p.x, p.y);
    for (int q = 0; q < turns[k]; ++q) {  // one quarter turn: new (c, r) = old (n-1-r, c)
      std::vector<Eigen::Vector2d> g(f.size());
      for (int r = 0; r < n; ++r)
        for (int c = 0; c < n; ++c) g[r * n + c] = f[(c)*n + (n - 1 - r)];
      f = g;
    }
    v.features_px = f;
    v.ambiguous_180 = v.ambiguous_90 = true;
    s.views.push_back(std::move(v));
  }
  s.T_cam_target_truth = T_cam_target;
  return s;
}

// Square grids: the quarter-turn ambiguity resolved from the robot motion (closed-form hand-eye,
// iterated), and without poses from the views' rotations; the renumbered views are reported.
TEST(CameraCalibration, QuarterTurnsResolvedFromRobotMotion) {
  for (bool with_poses : {true, false}) {
    const AmbiguousScene s = quarterTurnScene(with_poses);
    const CameraCalibrationResult res =
        calibrateCameraFromDetections(s.views, s.board, kWidth, kHeight, {});
    ASSERT_TRUE(res.valid) << res.reason;
    ASSERT_EQ(res.views.size(), 6u);
    int renumbered = 0;
    for (std::size_t k = 0; k < res.views.size(); ++k) {
      const Eigen::Isometry3d& truth = s.T_cam_target_truth[k];
      const double angle =
          Eigen::AngleAxisd(truth.rotation().transpose() * res.views[k].T_cam_target.rotation())
              .angle();
      EXPECT_LT(angle, 1e-3) << "view " << k << (with_poses ? " (poses)" : " (no poses)");
      EXPECT_LT((truth.translation() - res.views[k].T_cam_target.translation()).norm(), 0.5)
          << "view " << k;
      renumbered += res.views[k].quarter_turns != 0;
    }
    EXPECT_EQ(renumbered, 5);
    // Feature 0 of every view is the same physical corner: it reprojects onto the truth's.
    EXPECT_LT(res.rms_px, 1e-3);
  }
}

// A placement whose views no numbering makes consistent is an error naming the view.
TEST(CameraCalibration, InconsistentSquareGridNamesTheView) {
  const AmbiguousScene s = quarterTurnScene(true, /*tilted_view=*/3);
  const CameraCalibrationResult res =
      calibrateCameraFromDetections(s.views, s.board, kWidth, kHeight, {});
  EXPECT_FALSE(res.valid);
  EXPECT_TRUE(res.numbering_inconsistent);
  EXPECT_NE(res.reason.find("no consistent numbering"), std::string::npos) << res.reason;
  EXPECT_NE(res.reason.find("view 3 ("), std::string::npos) << res.reason;
  EXPECT_EQ(res.reason.find("view 2 ("), std::string::npos) << res.reason;
  std::printf("[ message  ] %s\n", res.reason.c_str());
}

// detectBoard numbers a square chessboard right-handed, flags the quarter-turn ambiguity when the
// side has an even number of corners, and only the half turn when it is odd (colour decides).
TEST(CameraCalibration, SquareChessboardsAreDetectedAndFlagged) {
  for (int n : {7, 8}) {
    BoardSpec b = chessboard();
    b.cols = b.rows = n;
    // Render the 11 x 8 board's view, detect its top-left n x n part? The renderer draws 12 x 9
    // squares, so detect a square board drawn with OpenCV instead: n + 1 squares a side.
    const int sq = 60, m = 80;
    cv::Mat img((n + 1) * sq + 2 * m, (n + 1) * sq + 2 * m + 40, CV_8UC1, cv::Scalar(235));
    for (int r = 0; r <= n; ++r)
      for (int c = 0; c <= n; ++c)
        if ((r + c) % 2 == 0)
          cv::rectangle(img, cv::Rect(m + c * sq, m + r * sq, sq, sq), cv::Scalar(20), cv::FILLED);
    cv::GaussianBlur(img, img, cv::Size(), 1.0);
    const BoardDetection d = detectBoard(viewOf(img), b);
    ASSERT_TRUE(d.found) << n << ": " << d.reason;
    EXPECT_TRUE(d.ambiguous_180) << n;
    EXPECT_EQ(d.ambiguous_90, n % 2 == 0) << n;
    // Canonical: +x to the right, +y down (right-handed with z into the image).
    const Eigen::Vector2d x = d.features_px[1] - d.features_px[0];
    const Eigen::Vector2d y = d.features_px[static_cast<std::size_t>(n)] - d.features_px[0];
    EXPECT_GT(x.x(), 50.0) << n;
    EXPECT_GT(y.y(), 50.0) << n;
    // Odd side: the first square is dark (the colour rule).
    if (n % 2 == 1) {
      const Eigen::Vector2d centre = 0.25 * (d.features_px[0] + d.features_px[1] +
                                             d.features_px[static_cast<std::size_t>(n)] +
                                             d.features_px[static_cast<std::size_t>(n + 1)]);
      EXPECT_LT(img.at<std::uint8_t>(static_cast<int>(centre.y()), static_cast<int>(centre.x())),
                100)
          << n;
    }
  }
}

TEST(CameraCalibration, HalfTurnsMadeConsistentWithRobotMotion) {
  for (bool with_poses : {true, false}) {
    const AmbiguousScene s = ambiguousScene(with_poses);
    CameraCalibrationOptions o;
    o.min_views = 3;
    const CameraCalibrationResult res =
        calibrateCameraFromDetections(s.views, s.board, kWidth, kHeight, o);
    ASSERT_TRUE(res.valid) << res.reason;
    ASSERT_EQ(res.views.size(), 6u);
    EXPECT_LT(res.rms_px, 1e-3);
    // View 0 (not turned) is the reference: every view must now match the true board frame.
    for (std::size_t k = 0; k < res.views.size(); ++k) {
      const Eigen::Isometry3d& truth = s.T_cam_target_truth[k];
      const double angle =
          Eigen::AngleAxisd(truth.rotation().transpose() * res.views[k].T_cam_target.rotation())
              .angle();
      EXPECT_LT(angle, 1e-4) << "view " << k << (with_poses ? " (poses)" : " (no poses)");
      EXPECT_LT((truth.translation() - res.views[k].T_cam_target.translation()).norm(), 0.05);
      EXPECT_EQ(res.views[k].half_turned, k == 1 || k == 3 || k == 4) << k;
    }
  }
}

}  // namespace
}  // namespace lscan::calib

namespace lscan::calib {
namespace {

// ChArUco: a board drawn by OpenCV itself (cv::aruco::CharucoBoard::draw, an implementation of
// the layout independent of lscan's), warped by a known homography so that the image edge cuts
// it: the corners detectBoard identifies carry the ids whose target-frame points (c S, r S) the
// homography maps onto them; a view with fewer than min_corners is skipped with its reason.
TEST(CharucoDetection, PartialBoardCornersCarryTheirIdsAndSitWhereTheLayoutSays) {
  BoardSpec board;
  board.type = BoardType::kCharuco;
  board.cols = 9;  // squares: 10 x 7
  board.rows = 6;
  board.spacing_mm = 20.0;
  board.marker_mm = 15.0;
  board.dictionary = "DICT_5X5_100";
  board.min_corners = 6;
  const double px_per_mm = 4.0;
  const cv::Ptr<cv::aruco::CharucoBoard> cv_board = cv::aruco::CharucoBoard::create(
      board.cols + 1, board.rows + 1, static_cast<float>(board.spacing_mm),
      static_cast<float>(board.marker_mm),
      cv::aruco::getPredefinedDictionary(cv::aruco::DICT_5X5_100));
  cv::Mat drawn;
  cv_board->draw(cv::Size(static_cast<int>((board.cols + 1) * board.spacing_mm * px_per_mm),
                          static_cast<int>((board.rows + 1) * board.spacing_mm * px_per_mm)),
                 drawn, 0, 1);
  // OpenCV's board point (x, y) is drawn at (x, y) * px_per_mm from the image's corner; lscan's
  // target point p = OpenCV's - (S, S).
  const double w = drawn.cols, h = drawn.rows;
  const std::vector<cv::Point2f> src{{0.f, 0.f}, {float(w), 0.f}, {float(w), float(h)}, {0.f, float(h)}};
  const std::vector<cv::Point2f> dst{{-350.f, 120.f}, {1150.f, 60.f}, {1210.f, 1000.f}, {-280.f, 940.f}};
  const cv::Mat H = cv::getPerspectiveTransform(src, dst);
  cv::Mat image;
  cv::warpPerspective(drawn, image, H, cv::Size(kWidth, kHeight), cv::INTER_AREA,
                      cv::BORDER_CONSTANT, cv::Scalar(255));
  cv::GaussianBlur(image, image, cv::Size(), 0.7);
  const ImageView view{image.data, image.cols, image.rows, static_cast<std::ptrdiff_t>(image.step)};
  const BoardDetection d = detectBoard(view, board);
  ASSERT_TRUE(d.found) << d.reason;
  ASSERT_EQ(d.feature_ids.size(), d.features_px.size());
  const std::size_t whole = static_cast<std::size_t>(board.cols * board.rows);
  EXPECT_LT(d.feature_ids.size(), whole);  // the left part of the board is outside the image
  EXPECT_GT(d.feature_ids.size(), whole / 2);
  const std::vector<Eigen::Vector3d> layout = boardPointsTargetMm(board);
  double worst = 0.0;
  Eigen::Vector2d mean_error = Eigen::Vector2d::Zero();
  for (std::size_t i = 0; i < d.feature_ids.size(); ++i) {
    const Eigen::Vector3d& p = layout[static_cast<std::size_t>(d.feature_ids[i])];
    std::vector<cv::Point2d> in{{(p.x() + board.spacing_mm) * px_per_mm,
                                 (p.y() + board.spacing_mm) * px_per_mm}},
        out;
    cv::perspectiveTransform(in, out, H);
    worst = std::max(worst, (d.features_px[i] - Eigen::Vector2d(out[0].x, out[0].y)).norm());
    mean_error += d.features_px[i] - Eigen::Vector2d(out[0].x, out[0].y);
    if (i > 0) {
      EXPECT_LT(d.feature_ids[i - 1], d.feature_ids[i]);
    }
  }
  mean_error /= static_cast<double>(d.feature_ids.size());
  std::printf("[ measured ] ChArUco on an OpenCV-drawn board: %zu of %zu corners, worst %.3f px, "
              "mean (%.3f, %.3f) px\n",
              d.feature_ids.size(), whole, worst, mean_error.x(), mean_error.y());
  // Within a pixel: where the drawing's rasterisation puts a corner relative to its pixel grid
  // (half a drawn pixel, about 1 px here after the warp's 1.9x enlargement) is not modelled; the
  // sub-pixel accuracy is shown on the twin (tests/calibration_stage). A wrong id would be a
  // square, about 150 px, away.
  EXPECT_LT(worst, 1.0);

  BoardSpec strict = board;
  strict.min_corners = static_cast<int>(whole);
  const BoardDetection few = detectBoard(view, strict);
  EXPECT_FALSE(few.found);
  EXPECT_EQ(few.problem, ViewProblem::kWrongCount);
  EXPECT_NE(few.reason.find("min_corners is " + std::to_string(whole)), std::string::npos)
      << few.reason;
}

}  // namespace
}  // namespace lscan::calib
