// Accuracy, honesty and speed of lscan's calibration (issues 4 and 17) on the digital twin,
// against a plain OpenCV implementation of the paper's method on the same datasets.
//
// Per seed: the twin renders the paper's calibration dataset (16 images, section III-E) into a
// temporary directory; lscan calibrates it (closed form and joint refinement, timed from decoding
// the images to the refined model); the baseline reads the same image files itself (cv::imread)
// and does what the paper does with plain OpenCV, sharing nothing with lscan but the view list
// and, for chessboards, the numbering of the corners (each OpenCV corner takes the index of the
// nearest lscan corner, so that a placement's target frame agrees across its views; positions are
// OpenCV's):
//   camera:    cv::findChessboardCornersSB (full resolution, default flags) or, for ChArUco
//              boards, cv::aruco::detectMarkers + interpolateCornersCharuco, on the views lscan
//              calibrated (a view OpenCV misses is left out), then cv::calibrateCamera (5-term
//              distortion, default flags);
//   stripe:    a classic threshold centroid per column of the laser image (the column's maximum,
//              the run of pixels above half of it, weights I - half; runs over 15 px rejected),
//              only inside the convex hull of OpenCV's corners;
//   plane:     stripe pixels undistorted (cv::undistortPoints), put on each board plane by the
//              baseline's own extrinsics (eqs. 8-10), then eq. (14): z = l1 x + l2 y + l3 by
//              ordinary least squares (cv::solve, normal equations), refit twice without the
//              points beyond 3 robust sigmas;
//   hand-eye:  cv::calibrateHandEye, CALIB_HAND_EYE_TSAI, on every view of the placement seen
//              from several robot poses.
// Then it prints per parameter the median error against truth.yaml, the 2-sigma coverage of the
// joint refinement's stated uncertainties, and the median compute time.
//
//   calibration_accuracy [--seeds N] [--first-seed S] [--threads T] [--fix-k3 0|1]
//                        [--robot-prior 0|1] [--known-intrinsics] [--only-target ID] [--json]
//                        [--keep DIR] [--scenario FILE]
//   calibration_accuracy --matrix [--scenarios A,B,...] [--seeds N] [--json] ...
//   calibration_accuracy --floor [--seeds N] [--json]
//   calibration_accuracy --advice K [--seeds N] [--json]
// --known-intrinsics hands the twin's true camera to the stage as known intrinsics (what
// `lscan calibrate --camera truth.yaml` does); --only-target ID keeps the views of one target
// placement (e.g. 4: the paper's step 2 alone, six robot poses of one placement).
// --scenario renders the datasets from a scenario YAML (config/scenario-paper.yaml's keys) instead
// of the built-in twin, e.g. bench/scenario-exact-images.yaml: image noise off, robot noise kept,
// which measures how far the robot's pose error alone limits the hand-eye estimate.
// --matrix runs the scenario matrix (matrixScenarios below: one factor at a time from the paper's
// rig, or from --scenario, plus two combined worst cases; 10 seeds each unless --seeds) and prints
// per scenario lscan's and the baseline's medians side by side, their ratio and the 2-sigma
// coverage; the bar is lscan <= baseline on every parameter and coverage >= 90 % everywhere.
// --floor compares the refined hand-eye translation error's median (20 seeds unless --seeds) with
// the median the refinement's own stated 1-sigma implies (bar: within 10 %). --advice K adds, K
// times, the pose the pose-set check suggests to the twin's procedure (rendered by the twin) and
// calibrates again (10 seeds unless --seeds; bar: the hand-eye translation error's median cut by
// at least 30 %). Exit code 0 only when the bars hold; progress goes to stderr.
#include <tbb/global_control.h>
#include <sys/resource.h>
#include <unistd.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <exception>
#include <filesystem>
#include <map>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Eigenvalues>
#include <opencv2/aruco/charuco.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include "calib/calibration_dataset.hpp"
#include "calib/camera_calibration.hpp"
#include "calib/charuco_board.hpp"
#include "calib/dense_solvers.hpp"
#include "calib/laser_plane.hpp"
#include "calib/pose.hpp"
#include "calib/pose_set_check.hpp"
#include "calib/sensor_model_io.hpp"
#include "pipeline/calibration_stage.hpp"
#include "sim/dataset_generator.hpp"
#include "sim/image_renderer.hpp"
#include "sim/procedure.hpp"
#include "sim/scenario.hpp"

namespace {

namespace fs = std::filesystem;
using namespace lscan;
using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t0) {
  return std::chrono::duration<double>(Clock::now() - t0).count();
}

/// CPU time of the process, all threads (user + system).
double processCpuSeconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double median(std::vector<double> v) {
  if (v.empty()) return std::nan("");
  std::sort(v.begin(), v.end());
  const std::size_t n = v.size();
  return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
}

// ---------------------------------------------------------------------------------------------
// The plain OpenCV baseline (the paper's method).

struct BaselineResult {
  bool valid = false;
  std::string reason;
  calib::SensorModel model;
};

cv::Matx33d toCv(const Eigen::Matrix3d& R) {
  cv::Matx33d m;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) m(r, c) = R(r, c);
  return m;
}

Eigen::Isometry3d fromRvecTvec(const cv::Mat& rvec, const cv::Mat& tvec) {
  cv::Matx33d R;
  cv::Rodrigues(rvec, R);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = R(r, c);
    T.translation()[r] = tvec.at<double>(r);
  }
  return T;
}

/// The baseline's own images: decoded by OpenCV from the dataset's files (grey; a colour file's
/// luma), nothing of lscan's loading or background handling.
cv::Mat readGray(const calib::CalibrationDataset& dataset, const fs::path& file) {
  return cv::imread((dataset.directory / file).string(), cv::IMREAD_GRAYSCALE);
}

/// A classic threshold-centroid stripe (the paper's ref. [3]) per image column of the laser
/// image alone: the column's brightest pixel when at least kStripeMinPeak DN, then the centroid of
/// the contiguous run of pixels above half of it, weights I - half (the pedestal of the scene
/// under ambient light drops out); a run longer than the classic +-7 px window is not a stripe
/// (e.g. a lit white square where the stripe crosses a black one) and gives no point. Pixels
/// (u, v), pixel centres at integers.
constexpr int kStripeMinPeak = 30;
constexpr int kStripeMaxRun = 15;
std::vector<cv::Point2d> classicCentroidStripe(const cv::Mat& laser) {
  std::vector<cv::Point2d> out;
  for (int u = 0; u < laser.cols; ++u) {
    int best = 0, best_v = -1;
    for (int v = 0; v < laser.rows; ++v) {
      const int value = laser.at<std::uint8_t>(v, u);
      if (value > best) {
        best = value;
        best_v = v;
      }
    }
    if (best < kStripeMinPeak) continue;
    const double half = 0.5 * best;
    int lo = best_v, hi = best_v;
    while (lo > 0 && laser.at<std::uint8_t>(lo - 1, u) > half) --lo;
    while (hi + 1 < laser.rows && laser.at<std::uint8_t>(hi + 1, u) > half) ++hi;
    if (hi - lo + 1 > kStripeMaxRun) continue;
    double sum = 0.0, sum_v = 0.0;
    for (int v = lo; v <= hi; ++v) {
      const double w = laser.at<std::uint8_t>(v, u) - half;
      sum += w;
      sum_v += w * v;
    }
    if (sum > 0.0) out.emplace_back(u, sum_v / sum);
  }
  return out;
}

/// ChArUco corners by OpenCV alone: markers, then the interpolated corners (ids = lscan's
/// canonical index r * cols + c, OpenCV's numbering).
bool detectCharucoCv(const cv::Mat& img, const calib::BoardSpec& b, std::vector<cv::Point2f>& corners,
                     std::vector<int>& ids) {
  const auto names = calib::arucoDictionaryNames();
  const auto it = std::find(names.begin(), names.end(), b.dictionary);
  if (it == names.end()) return false;
  const cv::Ptr<cv::aruco::Dictionary> dict = cv::aruco::getPredefinedDictionary(
      static_cast<cv::aruco::PREDEFINED_DICTIONARY_NAME>(it - names.begin()));
  const cv::Ptr<cv::aruco::CharucoBoard> board = cv::aruco::CharucoBoard::create(
      b.cols + 1, b.rows + 1, static_cast<float>(b.spacing_mm), static_cast<float>(b.marker_mm),
      dict);
  std::vector<std::vector<cv::Point2f>> marker_corners;
  std::vector<int> marker_ids;
  cv::aruco::detectMarkers(img, dict, marker_corners, marker_ids);
  if (marker_ids.empty()) return false;
  cv::aruco::interpolateCornersCharuco(marker_corners, marker_ids, img, board, corners, ids);
  return static_cast<int>(ids.size()) >= std::max(6, b.min_corners);
}

BaselineResult runBaseline(const calib::CalibrationDataset& dataset,
                           const pipeline::CalibrationStageResult& stage) {
  BaselineResult out;
  // Camera: plain OpenCV detection on the views lscan calibrated, from the image files:
  // cv::findChessboardCornersSB (default flags, full resolution) for chessboards, markers and
  // interpolateCornersCharuco for ChArUco boards. Chessboard corners are put into lscan's
  // canonical numbering by matching each to the nearest lscan corner (a renumbering only: the
  // positions are OpenCV's), so that each placement's target frame is the same in all its views;
  // ChArUco ids are already canonical. Then Zhang's method with OpenCV's default flags.
  const std::vector<Eigen::Vector3d> board = calib::boardPointsTargetMm(dataset.board);
  const bool charuco = dataset.board.type == calib::BoardType::kCharuco;
  std::map<int, int> capture_of_view;
  for (std::size_t i = 0; i < dataset.captures.size(); ++i) {
    capture_of_view[dataset.captures[i].view] = static_cast<int>(i);
  }
  std::vector<std::vector<cv::Point3f>> object_points;
  std::vector<std::vector<cv::Point2f>> image_points;
  std::vector<const calib::CalibratedView*> used_views;
  for (const calib::CalibratedView& v : stage.camera.views) {
    const cv::Mat img = readGray(dataset, dataset.captures[capture_of_view.at(v.view)].board_image);
    std::vector<cv::Point2f> raw;
    std::vector<cv::Point3f> op;
    std::vector<cv::Point2f> ip;
    if (charuco) {
      std::vector<int> ids;
      if (!detectCharucoCv(img, dataset.board, raw, ids)) continue;  // OpenCV misses the view
      for (std::size_t k = 0; k < ids.size(); ++k) {
        const Eigen::Vector3d& p = board[static_cast<std::size_t>(ids[k])];
        op.emplace_back(static_cast<float>(p.x()), static_cast<float>(p.y()), 0.f);
        ip.push_back(raw[k]);
      }
    } else {
      if (!cv::findChessboardCornersSB(img, cv::Size(dataset.board.cols, dataset.board.rows), raw,
                                       0) ||
          raw.size() != board.size()) {
        continue;  // OpenCV misses the view: it calibrates without it
      }
      for (std::size_t k = 0; k < v.features_px.size() && k < board.size(); ++k) {
        const cv::Point2f ref(static_cast<float>(v.features_px[k].x()),
                              static_cast<float>(v.features_px[k].y()));
        const auto nearest = std::min_element(raw.begin(), raw.end(), [&](const auto& a, const auto& b) {
          return cv::norm(a - ref) < cv::norm(b - ref);
        });
        op.emplace_back(static_cast<float>(board[k].x()), static_cast<float>(board[k].y()), 0.f);
        ip.push_back(*nearest);
      }
    }
    object_points.push_back(std::move(op));
    image_points.push_back(std::move(ip));
    used_views.push_back(&v);
  }
  if (used_views.size() < 3) {
    out.reason = "camera: OpenCV detected the board in only " + std::to_string(used_views.size()) +
                 " views";
    return out;
  }
  cv::Mat K, dist;
  std::vector<cv::Mat> rvecs, tvecs;
  cv::calibrateCamera(object_points, image_points,
                      cv::Size(dataset.image_width, dataset.image_height), K, dist, rvecs, tvecs);
  calib::CameraModel& cam = out.model.camera;
  cam.width = dataset.image_width;
  cam.height = dataset.image_height;
  cam.fx = K.at<double>(0, 0);
  cam.fy = K.at<double>(1, 1);
  cam.cx = K.at<double>(0, 2);
  cam.cy = K.at<double>(1, 2);
  cam.skew = 0.0;
  cam.distortion = {};
  for (int i = 0; i < 5; ++i) cam.distortion[i] = dist.at<double>(i);
  std::map<int, Eigen::Isometry3d> T_cam_target;  // by view id
  std::map<int, std::vector<cv::Point2f>> hull_of;  // by view id: OpenCV's corners' convex hull
  for (std::size_t k = 0; k < used_views.size(); ++k) {
    T_cam_target[used_views[k]->view] = fromRvecTvec(rvecs[k], tvecs[k]);
    cv::convexHull(image_points[k], hull_of[used_views[k]->view]);
  }

  // Plane: the classic centroid stripe of each laser view, inside the hull of OpenCV's corners,
  // undistorted, on the board plane by eq. (10), then eq. (14) by least squares.
  cv::Mat A(0, 3, CV_64F), b(0, 1, CV_64F);
  for (const calib::Capture& c : dataset.captures) {
    const auto it = T_cam_target.find(c.view);
    if (c.laser_image.empty() || c.singleImage() || it == T_cam_target.end()) continue;
    const std::vector<cv::Point2d> stripe = classicCentroidStripe(readGray(dataset, c.laser_image));
    std::vector<cv::Point2d> uv, xy;
    const std::vector<cv::Point2f>& hull = hull_of.at(c.view);
    for (const cv::Point2d& p : stripe) {
      if (cv::pointPolygonTest(hull, cv::Point2f(static_cast<float>(p.x), static_cast<float>(p.y)),
                               false) >= 0) {
        uv.push_back(p);
      }
    }
    if (uv.empty()) continue;
    cv::undistortPoints(uv, xy, K, dist);
    const Eigen::Vector3d a = it->second.linear().col(2);
    const double at = a.dot(it->second.translation());
    for (const auto& q : xy) {
      const Eigen::Vector3d ray(q.x, q.y, 1.0);
      const Eigen::Vector3d p = ray * (at / a.dot(ray));
      const cv::Mat row = (cv::Mat_<double>(1, 3) << p.x(), p.y(), 1.0);
      A.push_back(row);
      b.push_back(p.z());
    }
  }
  // Ordinary least squares, then twice again without the points whose residual exceeds 3
  // robust sigmas (1.4826 x the median absolute residual): the classic guard against stray
  // stripe points.
  cv::Mat l;
  for (int round = 0; round < 3; ++round) {
    if (A.rows < 3 || !cv::solve(A, b, l, cv::DECOMP_NORMAL | cv::DECOMP_CHOLESKY)) {
      out.reason = "plane: too few or degenerate stripe points";
      return out;
    }
    if (round == 2) break;
    const cv::Mat residual = cv::abs(A * l - b);
    std::vector<double> r(residual.begin<double>(), residual.end<double>());
    std::nth_element(r.begin(), r.begin() + static_cast<std::ptrdiff_t>(r.size() / 2), r.end());
    const double limit = 3.0 * 1.4826 * r[r.size() / 2];
    cv::Mat A2(0, 3, CV_64F), b2(0, 1, CV_64F);
    for (int i = 0; i < A.rows; ++i) {
      if (residual.at<double>(i) <= limit) {
        A2.push_back(A.row(i));
        b2.push_back(b.row(i));
      }
    }
    A = A2;
    b = b2;
  }
  out.model.laser_plane =
      calib::planeFromPaperForm({l.at<double>(0), l.at<double>(1), l.at<double>(2)});

  // Hand-eye: Tsai on every view of the placement(s) seen from several robot poses.
  std::map<int, int> posed_count;
  for (const calib::Capture& c : dataset.captures) {
    if (c.T_base_end && T_cam_target.count(c.view)) ++posed_count[c.target];
  }
  std::vector<cv::Mat> R_g2b, t_g2b, R_t2c, t_t2c;
  for (const calib::Capture& c : dataset.captures) {
    if (!c.T_base_end || !T_cam_target.count(c.view) || posed_count[c.target] < 3) continue;
    const Eigen::Isometry3d& Tbe = *c.T_base_end;
    const Eigen::Isometry3d& Tct = T_cam_target.at(c.view);
    R_g2b.push_back(cv::Mat(toCv(Tbe.linear())));
    t_g2b.push_back((cv::Mat_<double>(3, 1) << Tbe.translation().x(), Tbe.translation().y(),
                     Tbe.translation().z()));
    R_t2c.push_back(cv::Mat(toCv(Tct.linear())));
    t_t2c.push_back((cv::Mat_<double>(3, 1) << Tct.translation().x(), Tct.translation().y(),
                     Tct.translation().z()));
  }
  if (R_g2b.size() < 3) {
    out.reason = "hand-eye: fewer than 3 posed views";
    return out;
  }
  cv::Mat R_c2g, t_c2g;
  cv::calibrateHandEye(R_g2b, t_g2b, R_t2c, t_t2c, R_c2g, t_c2g, cv::CALIB_HAND_EYE_TSAI);
  out.model.T_end_cam = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) out.model.T_end_cam.linear()(r, c) = R_c2g.at<double>(r, c);
    out.model.T_end_cam.translation()[r] = t_c2g.at<double>(r);
  }
  out.valid = true;
  return out;
}

// ---------------------------------------------------------------------------------------------
// Errors against truth.

enum Param { kFx, kFy, kCx, kCy, kNormal, kDistance, kRotation, kTranslation, kParamCount };
const char* kParamName[kParamCount] = {"fx",           "fy",           "cx",
                                       "cy",           "plane_normal", "plane_distance",
                                       "handeye_rot",  "handeye_trans"};
const char* kParamUnit[kParamCount] = {"%", "%", "px", "px", "deg", "mm", "deg", "mm"};
const double kTarget[kParamCount] = {0.05, 0.05, 0.5, 0.5, 0.02, 0.03, 0.02, 0.15};

using Errors = std::array<double, kParamCount>;

Errors errorsOf(const calib::SensorModel& m, const calib::SensorModel& truth) {
  Errors e{};
  e[kFx] = 100.0 * std::abs(m.camera.fx - truth.camera.fx) / truth.camera.fx;
  e[kFy] = 100.0 * std::abs(m.camera.fy - truth.camera.fy) / truth.camera.fy;
  e[kCx] = std::abs(m.camera.cx - truth.camera.cx);
  e[kCy] = std::abs(m.camera.cy - truth.camera.cy);
  e[kNormal] = radToDeg(calib::angleBetweenRad(m.laser_plane, truth.laser_plane));
  e[kDistance] = std::abs(m.laser_plane.distance_mm - truth.laser_plane.distance_mm);
  const PoseDifference he = poseDifference(m.T_end_cam, truth.T_end_cam);
  e[kRotation] = radToDeg(he.rotation_rad);
  e[kTranslation] = he.translation_mm;
  return e;
}

/// Per-component 2-sigma checks of the refined model against truth: (name, |error| / sigma).
std::vector<std::pair<std::string, double>> normalisedErrors(const calib::SensorModel& m,
                                                             const calib::SensorModel& truth,
                                                             const calib::JointSigmas& s) {
  std::vector<std::pair<std::string, double>> z;
  z.emplace_back("fx", std::abs(m.camera.fx - truth.camera.fx) / s.fx_px);
  z.emplace_back("fy", std::abs(m.camera.fy - truth.camera.fy) / s.fy_px);
  z.emplace_back("cx", std::abs(m.camera.cx - truth.camera.cx) / s.cx_px);
  z.emplace_back("cy", std::abs(m.camera.cy - truth.camera.cy) / s.cy_px);
  // Normal: the error along the two principal directions of its (rank-2) covariance.
  Eigen::Vector3d n_true = truth.laser_plane.normal_cam.normalized();
  const Eigen::Vector3d dn = m.laser_plane.normal_cam.normalized() - n_true;
  const calib::SymmetricEigen3 eig = calib::symmetricEigen(s.plane_normal_covariance_cam);
  for (int k = 1; k < 3; ++k) {  // eigenvalue 0 (along n) first
    const double sigma = std::sqrt(std::max(eig.values[k], 0.0));
    z.emplace_back(k == 1 ? "normal_a" : "normal_b",
                   std::abs(dn.dot(eig.vectors.col(k))) / sigma);
  }
  z.emplace_back("d", std::abs(m.laser_plane.distance_mm - truth.laser_plane.distance_mm) /
                          s.plane_distance_mm);
  // Rotation error as a small rotation in the end frame: R = exp(e) R_true.
  const Eigen::Vector3d er =
      rotationVector(m.T_end_cam.linear() * truth.T_end_cam.linear().transpose());
  const Eigen::Vector3d et = m.T_end_cam.translation() - truth.T_end_cam.translation();
  const char* ax[3] = {"x", "y", "z"};
  for (int a = 0; a < 3; ++a) {
    z.emplace_back(std::string("r") + ax[a], std::abs(er[a]) / s.T_end_cam_rotation_rad[a]);
  }
  for (int a = 0; a < 3; ++a) {
    z.emplace_back(std::string("t") + ax[a], std::abs(et[a]) / s.T_end_cam_translation_mm[a]);
  }
  return z;
}

struct SeedResult {
  std::uint64_t seed = 0;
  bool ok = false;
  std::string reason;
  Errors baseline{}, closed{}, refined{};
  std::vector<std::pair<std::string, double>> z;  // refined |error| / sigma
  double k3_refined = 0.0;
  double trans_sigma_mm = 0.0;  // stated 1-sigma of the refined T_end_cam translation (norm)
  double robot_sigma_mm = 0.0;  // the robot pose accuracy the refinement estimated (per axis)
  double total_s = 0.0;                        // decode + calibration stage, wall
  double cpu_s = 0.0;                          // the same, CPU time of all threads
  std::map<std::string, double> step_s;        // time per stage step
};

struct Args {
  int seeds = 20;
  std::uint64_t first_seed = 1;
  int threads = 2;
  int fix_k3 = -1;       // -1: lscan's default
  int robot_prior = -1;  // -1: lscan's default
  bool known_intrinsics = false;  // the twin's true camera as `--camera` (held fixed)
  int only_target = -1;           // >= 0: keep the views of this target placement only
  bool json = false;
  bool matrix = false;  // --matrix: the scenario matrix (issue 17), one factor at a time
  bool floor = false;   // --floor: the hand-eye information floor on the paper's rig
  int advice = 0;       // --advice N: the procedure plus N poses the pose-set check suggests
  std::string only_scenarios;  // --scenarios a,b: these matrix scenarios only
  bool seeds_given = false;
  std::string keep;
  sim::Scenario scenario = sim::defaultScenario();  // --scenario FILE, read once
};

SeedResult runSeed(std::uint64_t seed, const Args& args) {
  SeedResult r;
  r.seed = seed;
  const fs::path dir = args.keep.empty()
                           ? fs::temp_directory_path() / ("lscan_calacc_" +
                                                          std::to_string(::getpid()) + "_" +
                                                          std::to_string(seed))
                           : fs::path(args.keep) / ("seed" + std::to_string(seed));
  // With --keep, a dataset rendered by an earlier run for the same seed is reused.
  if (args.keep.empty() || !fs::exists(dir / "truth.yaml")) {
    fs::remove_all(dir);
    sim::GenerateOptions g;
    g.directory = dir;
    g.seed = seed;
    const sim::GenerateSummary summary =
        sim::generateCalibrationDataset(args.scenario, g);
    if (!summary.valid) {
      r.reason = "twin: " + summary.reason;
      return r;
    }
  }
  calib::CalibrationDataset dataset = calib::readCalibrationDataset(dir);
  const calib::SensorModel truth = calib::readSensorModel(dir / "truth.yaml").model;
  if (args.only_target >= 0) {
    std::erase_if(dataset.captures,
                  [&](const calib::Capture& c) { return c.target != args.only_target; });
  }

  pipeline::CalibrationStageOptions options;
  if (args.fix_k3 >= 0) {
    options.camera.fix_k3 = args.fix_k3 == 1;
    options.refinement.fix_k3 = args.fix_k3 == 1;
  }
  if (args.known_intrinsics) options.camera.fixed_camera = truth.camera;
  if (args.robot_prior == 0) {
    options.refinement.robot_translation_sigma_mm = 0.0;
    options.refinement.robot_rotation_sigma_rad = 0.0;
  }
  // Time per step, from the stage's own progress reports.
  std::string step = "decoding images";
  auto t_step = Clock::now();
  const auto progress = [&](const std::string& s, int, int) {
    if (s == step) return;
    r.step_s[step] += secondsSince(t_step);
    step = s;
    t_step = Clock::now();
  };
  const auto t0 = Clock::now();
  const double cpu0 = processCpuSeconds();
  const pipeline::CalibrationImages images =
      pipeline::loadCalibrationImages(dataset, options.laser_channel);
  const pipeline::CalibrationStageResult stage =
      pipeline::runCalibrationStage(dataset, images, options, progress);
  r.total_s = secondsSince(t0);
  r.cpu_s = processCpuSeconds() - cpu0;
  r.step_s[step] += secondsSince(t_step);
  // The baseline reads the image files itself: the directory goes when this seed is done.
  struct RemoveDir {
    fs::path dir;
    ~RemoveDir() {
      if (!dir.empty()) fs::remove_all(dir);
    }
  } remove_dir{args.keep.empty() ? dir : fs::path()};
  if (!stage.complete()) {
    r.reason = "lscan: " + stage.camera_status.reason + stage.hand_eye_status.reason +
               stage.plane_status.reason;
    return r;
  }
  if (!stage.refined || !stage.refined->converged || !stage.refined->has_covariance) {
    r.reason = "lscan: joint refinement: " + (stage.refined ? stage.refined->reason : "not run");
    return r;
  }
  const BaselineResult base = runBaseline(dataset, stage);
  if (!base.valid) {
    r.reason = "baseline: " + base.reason;
    return r;
  }
  r.baseline = errorsOf(base.model, truth);
  r.closed = errorsOf(stage.closed_form, truth);
  r.refined = errorsOf(stage.model, truth);
  r.z = normalisedErrors(stage.model, truth, stage.refined->sigmas);
  r.k3_refined = stage.model.camera.distortion[4];
  r.trans_sigma_mm = stage.refined->sigmas.T_end_cam_translation_mm.norm();
  r.robot_sigma_mm = stage.refined->robot_translation_sigma_mm;
  r.ok = true;
  return r;
}

Args parseArgs(int argc, char** argv) {
  Args a;
  for (int i = 1; i < argc; ++i) {
    const std::string s = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) {
        std::fprintf(stderr, "calibration_accuracy: %s needs a value\n", s.c_str());
        std::exit(2);
      }
      return argv[++i];
    };
    if (s == "--seeds") {
      a.seeds = std::stoi(next());
      a.seeds_given = true;
    }
    else if (s == "--matrix") a.matrix = true;
    else if (s == "--floor") a.floor = true;
    else if (s == "--advice") a.advice = std::stoi(next());
    else if (s == "--scenarios") a.only_scenarios = next();
    else if (s == "--first-seed") a.first_seed = std::stoull(next());
    else if (s == "--threads") a.threads = std::stoi(next());
    else if (s == "--fix-k3") a.fix_k3 = std::stoi(next());
    else if (s == "--robot-prior") a.robot_prior = std::stoi(next());
    else if (s == "--keep") a.keep = next();
    else if (s == "--known-intrinsics") a.known_intrinsics = true;
    else if (s == "--only-target") a.only_target = std::stoi(next());
    else if (s == "--scenario") {
      const std::string file = next();
      try {
        a.scenario = sim::readScenario(file);
      } catch (const std::exception& e) {  // lscan::InputError names file, line and key
        std::fprintf(stderr, "calibration_accuracy: error: %s\n", e.what());
        std::exit(1);
      }
    }
    else if (s == "--json") a.json = true;
    else {
      std::fprintf(stderr,
                   "usage: calibration_accuracy [--seeds N] [--first-seed S] [--threads T] "
                   "[--fix-k3 0|1] [--robot-prior 0|1] [--known-intrinsics] "
                   "[--only-target ID] [--json] [--keep DIR] [--scenario FILE] "
                   "[--matrix [--scenarios A,B]] [--floor] [--advice N]\n");
      std::exit(s == "--help" || s == "-h" ? 0 : 2);
    }
  }
  return a;
}

// ---------------------------------------------------------------------------------------------
// The scenario matrix (--matrix): one factor at a time from the paper's rig, plus two combined
// worst cases.

struct MatrixScenario {
  std::string name;    // short, for the table
  std::string change;  // what differs from the paper's rig
  sim::Scenario scenario;
};

/// A lens of `focal_mm` on the paper's camera (its 12 mm lens gives eq. 18's fx, fy).
void setLens(sim::Scenario& s, double focal_mm) {
  const double k = focal_mm / 12.0;
  s.camera.model.fx *= k;
  s.camera.model.fy *= k;
}

void setRobotNoise(sim::Scenario& s, double sigma_mm) {
  const sim::Scenario paper = sim::defaultScenario();
  s.robot.pose_sigma_rad = paper.robot.pose_sigma_rad * sigma_mm / paper.robot.pose_sigma_mm;
  s.robot.pose_sigma_mm = sigma_mm;
}

/// The 8 mm lens: fx, fy two thirds of the paper's, strong barrel distortion.
void setLens8(sim::Scenario& s) {
  setLens(s, 8.0);
  s.camera.model.distortion = {-0.30, 0.10, 0.0005, -0.0003, 0.0};
}

/// The 25 mm lens (a narrow view: 96 x 77 mm at 400 mm): a board of 5 mm squares (60 x 45 mm,
/// 4 mm margin) seen from 400 / 440 mm (the UR5 does not reach the 620 mm a 10 mm board would
/// need), the emitter 80 mm from the camera with the plane through the optical axis at 420 mm
/// (about the paper's triangulation angle).
void setLens25(sim::Scenario& s) {
  setLens(s, 25.0);
  s.board.square_mm = 5.0;
  s.board.margin_mm = 4.0;
  s.procedure.pose_i_distance_mm = 400.0;
  s.procedure.step2_distance_mm = 440.0;
  s.procedure.verification_distance_mm = 430.0;
  s.laser.origin_cam_mm = Eigen::Vector3d(0.0, -80.0, 0.0);
  s.laser.plane = calib::planeFromPaperForm({0.02, 420.0 / 80.0, 420.0});
}

void setResolution(sim::Scenario& s, int width, int height) {
  s.camera.model.cx += 0.5 * (width - s.camera.model.width);
  s.camera.model.cy += 0.5 * (height - s.camera.model.height);
  s.camera.model.width = width;
  s.camera.model.height = height;
}

std::vector<MatrixScenario> matrixScenarios(const sim::Scenario& paper) {
  std::vector<MatrixScenario> m;
  const auto add = [&](std::string name, std::string change, const auto& edit) {
    MatrixScenario x{std::move(name), std::move(change), paper};
    edit(x.scenario);
    m.push_back(std::move(x));
  };
  add("paper", "the paper's rig: 12 mm, 1280x1024, blur 0.7 px, read noise 2 DN, robot 0.05 mm",
      [](sim::Scenario&) {});
  add("blur-0.4", "optical blur sigma 0.4 px", [](sim::Scenario& s) { s.imaging.blur_sigma_px = 0.4; });
  add("blur-1.3", "optical blur sigma 1.3 px", [](sim::Scenario& s) { s.imaging.blur_sigma_px = 1.3; });
  add("read-1", "read noise 1 DN", [](sim::Scenario& s) { s.imaging.read_noise_dn = 1.0; });
  add("read-4", "read noise 4 DN", [](sim::Scenario& s) { s.imaging.read_noise_dn = 4.0; });
  add("lens-8mm", "8 mm lens, k1 -0.30 k2 0.10", setLens8);
  add("lens-25mm", "25 mm lens, 5 mm squares from 400 mm, emitter 80 mm off", setLens25);
  add("board-9x9", "chessboard 9 x 9 inner corners (square, quarter-turn ambiguous)",
      [](sim::Scenario& s) { s.board.square_rows = s.board.square_cols = 10; });
  add("charuco-cut", "ChArUco 16 x 12 squares of 12 mm, every view cut by the image edge",
      [](sim::Scenario& s) {
        s.board.charuco = true;
        s.board.square_cols = 16;
        s.board.square_rows = 12;
        s.board.square_mm = 12.0;
        s.board.marker_mm = 8.4;
        s.board.dictionary = "DICT_5X5_100";
      });
  add("res-1920", "1920 x 1200 sensor (same pixel pitch)",
      [](sim::Scenario& s) { setResolution(s, 1920, 1200); });
  add("robot-0.02", "robot pose noise 0.02 mm (0.002 deg)",
      [](sim::Scenario& s) { setRobotNoise(s, 0.02); });
  add("robot-0.10", "robot pose noise 0.10 mm (0.010 deg)",
      [](sim::Scenario& s) { setRobotNoise(s, 0.10); });
  add("worst-8mm", "8 mm lens + blur 1.3 px + read noise 4 DN + robot 0.10 mm",
      [](sim::Scenario& s) {
        setLens8(s);
        s.imaging.blur_sigma_px = 1.3;
        s.imaging.read_noise_dn = 4.0;
        setRobotNoise(s, 0.10);
      });
  add("worst-1920", "1920x1200 + 9x9 board + blur 0.4 px + read noise 4 DN + robot 0.10 mm",
      [](sim::Scenario& s) {
        setResolution(s, 1920, 1200);
        s.board.square_rows = s.board.square_cols = 10;
        s.imaging.blur_sigma_px = 0.4;
        s.imaging.read_noise_dn = 4.0;
        setRobotNoise(s, 0.10);
      });
  return m;
}

struct Summary {
  int ok = 0;
  std::array<double, kParamCount> baseline{}, refined{}, ratio{};
  int inside = 0, total = 0;
  double coverage = 0.0;
  double trans_sigma_median = 0.0;
  std::string first_failure;
};

Summary summarise(const std::vector<SeedResult>& results) {
  Summary sm;
  std::array<std::vector<double>, kParamCount> eb, er;
  std::vector<double> sig;
  for (const SeedResult& r : results) {
    if (!r.ok) {
      if (sm.first_failure.empty()) sm.first_failure = r.reason;
      continue;
    }
    ++sm.ok;
    for (int p = 0; p < kParamCount; ++p) {
      eb[p].push_back(r.baseline[p]);
      er[p].push_back(r.refined[p]);
    }
    sig.push_back(r.trans_sigma_mm);
    for (const auto& [name, z] : r.z) {
      sm.inside += std::isfinite(z) && z <= 2.0;
      ++sm.total;
    }
  }
  for (int p = 0; p < kParamCount; ++p) {
    sm.baseline[p] = median(eb[p]);
    sm.refined[p] = median(er[p]);
    sm.ratio[p] = sm.refined[p] / sm.baseline[p];
  }
  sm.coverage = sm.total ? 100.0 * sm.inside / sm.total : 0.0;
  sm.trans_sigma_median = median(sig);
  return sm;
}

int runMatrix(const Args& base_args) {
  Args args = base_args;
  if (!args.seeds_given) args.seeds = 10;
  std::vector<MatrixScenario> scenarios = matrixScenarios(args.scenario);
  if (!args.only_scenarios.empty()) {
    const std::string list = "," + args.only_scenarios + ",";
    std::erase_if(scenarios, [&](const MatrixScenario& m) {
      return list.find("," + m.name + ",") == std::string::npos;
    });
    if (scenarios.empty()) {
      std::fprintf(stderr, "calibration_accuracy: error: --scenarios names no matrix scenario\n");
      return 2;
    }
  }
  std::vector<Summary> summaries;
  std::vector<bool> passes;
  bool all_pass = true;
  for (std::size_t k = 0; k < scenarios.size(); ++k) {
    Args a = args;
    a.scenario = scenarios[k].scenario;
    if (!a.keep.empty()) a.keep = (fs::path(args.keep) / scenarios[k].name).string();
    std::vector<SeedResult> results;
    for (int i = 0; i < a.seeds; ++i) {
      const std::uint64_t seed = a.first_seed + static_cast<std::uint64_t>(i);
      const auto t0 = Clock::now();
      SeedResult r = runSeed(seed, a);
      std::fprintf(stderr,
                   "[%zu/%zu %s] seed %llu: %s, robot sigma estimated %.4f mm, hand-eye "
                   "translation error %.4f mm (baseline %.4f mm) (%.0f s)\n",
                   k + 1, scenarios.size(), scenarios[k].name.c_str(),
                   static_cast<unsigned long long>(seed), r.ok ? "ok" : r.reason.c_str(),
                   r.robot_sigma_mm, r.refined[kTranslation], r.baseline[kTranslation],
                   secondsSince(t0));
      results.push_back(std::move(r));
    }
    Summary sm = summarise(results);
    bool pass = sm.ok == a.seeds && sm.coverage >= 90.0;
    for (int p = 0; p < kParamCount; ++p) pass &= sm.refined[p] <= sm.baseline[p];
    all_pass &= pass;
    // The scenario's row as soon as it is done (a long matrix run keeps what it measured).
    std::fprintf(stderr, "[%zu/%zu %s] ratios", k + 1, scenarios.size(), scenarios[k].name.c_str());
    for (int p = 0; p < kParamCount; ++p) std::fprintf(stderr, " %s %.3f", kParamName[p], sm.ratio[p]);
    std::fprintf(stderr, "; 2-sigma coverage %.1f %%: %s\n", sm.coverage, pass ? "PASS" : "FAIL");
    summaries.push_back(std::move(sm));
    passes.push_back(pass);
  }

  FILE* text = args.json ? stderr : stdout;
  std::fprintf(text,
               "scenario matrix: %d seeds per scenario (from %llu), %d threads; median |error| vs "
               "truth, lscan (joint refinement) / plain OpenCV baseline\n",
               args.seeds, static_cast<unsigned long long>(args.first_seed), args.threads);
  std::fprintf(text, "ratio = lscan / baseline per parameter (<= 1: lscan at least as good)\n");
  std::fprintf(text, "%-12s %4s", "scenario", "ok");
  for (int p = 0; p < kParamCount; ++p) std::fprintf(text, " %8.8s", kParamName[p]);
  std::fprintf(text, " %8s  %s\n", "cover2s", "verdict");
  for (std::size_t k = 0; k < scenarios.size(); ++k) {
    const Summary& sm = summaries[k];
    std::fprintf(text, "%-12s %2d/%-2d", scenarios[k].name.c_str(), sm.ok, args.seeds);
    for (int p = 0; p < kParamCount; ++p) std::fprintf(text, " %8.3f", sm.ratio[p]);
    std::fprintf(text, " %7.1f%%  %s\n", sm.coverage, passes[k] ? "PASS" : "FAIL");
  }
  std::fprintf(text, "\nmedians, lscan | baseline:\n%-12s", "scenario");
  for (int p = 0; p < kParamCount; ++p) {
    std::fprintf(text, " %17s", (std::string(kParamName[p]) + " " + kParamUnit[p]).c_str());
  }
  std::fprintf(text, "\n");
  for (std::size_t k = 0; k < scenarios.size(); ++k) {
    const Summary& sm = summaries[k];
    std::fprintf(text, "%-12s", scenarios[k].name.c_str());
    for (int p = 0; p < kParamCount; ++p) {
      std::fprintf(text, " %8.4f|%-8.4f", sm.refined[p], sm.baseline[p]);
    }
    std::fprintf(text, "\n");
  }
  std::fprintf(text, "\nscenarios:\n");
  for (std::size_t k = 0; k < scenarios.size(); ++k) {
    std::fprintf(text, "  %-12s %s%s%s\n", scenarios[k].name.c_str(), scenarios[k].change.c_str(),
                 summaries[k].first_failure.empty() ? "" : "; a seed failed: ",
                 summaries[k].first_failure.c_str());
  }
  std::fprintf(text,
               "  not in the matrix: circle grids (7 x 7, asymmetric 4 x 11): the twin renders "
               "chessboards and ChArUco boards only\n");
  std::fprintf(text, "bar: lscan <= baseline on every parameter and 2-sigma coverage >= 90 %%: %s\n",
               all_pass ? "PASS" : "FAIL");
  if (args.json) {
    std::printf("{\"seeds\": %d, \"first_seed\": %llu, \"scenarios\": [", args.seeds,
                static_cast<unsigned long long>(args.first_seed));
    for (std::size_t k = 0; k < scenarios.size(); ++k) {
      const Summary& sm = summaries[k];
      std::printf("%s{\"name\": \"%s\", \"change\": \"%s\", \"ok_seeds\": %d, \"parameters\": {",
                  k ? ", " : "", scenarios[k].name.c_str(), scenarios[k].change.c_str(), sm.ok);
      for (int p = 0; p < kParamCount; ++p) {
        std::printf("%s\"%s\": {\"unit\": \"%s\", \"lscan\": %.6g, \"baseline\": %.6g, "
                    "\"ratio\": %.6g}",
                    p ? ", " : "", kParamName[p], kParamUnit[p], sm.refined[p], sm.baseline[p],
                    sm.ratio[p]);
      }
      std::printf("}, \"coverage_2sigma\": {\"inside\": %d, \"total\": %d, \"percent\": %.3f}, "
                  "\"pass\": %s}",
                  sm.inside, sm.total, sm.coverage, passes[k] ? "true" : "false");
    }
    std::printf("], \"pass\": %s}\n", all_pass ? "true" : "false");
  }
  return all_pass ? 0 : 1;
}

/// --floor: the refined hand-eye translation error's median against the refinement's own stated
/// 1-sigma: for an isotropic 3-D Gaussian error the median |error| is 0.888 times the norm of
/// the per-axis sigmas (the median of a chi distribution with 3 degrees of freedom, 1.538, over
/// sqrt 3). Bar: within 10 %.
int runFloor(const Args& base_args) {
  Args args = base_args;
  if (!args.seeds_given) args.seeds = 20;
  std::vector<SeedResult> results;
  for (int i = 0; i < args.seeds; ++i) {
    const std::uint64_t seed = args.first_seed + static_cast<std::uint64_t>(i);
    SeedResult r = runSeed(seed, args);
    std::fprintf(stderr, "[floor] seed %llu: %s\n", static_cast<unsigned long long>(seed),
                 r.ok ? "ok" : r.reason.c_str());
    results.push_back(std::move(r));
  }
  const Summary sm = summarise(results);
  const double floor_mm = 0.888 * sm.trans_sigma_median;
  const double measured = sm.refined[kTranslation];
  const double rel = measured / floor_mm - 1.0;
  const bool pass = sm.ok == args.seeds && std::abs(rel) <= 0.10;
  FILE* text = args.json ? stderr : stdout;
  std::fprintf(text,
               "hand-eye floor over %d of %d seeds (from %llu): median refined translation error "
               "%.4f mm, stated-1-sigma-implied median %.4f mm (0.888 x median sigma norm %.4f "
               "mm): %+.1f %% (bar: within 10 %%)  %s\n",
               sm.ok, args.seeds, static_cast<unsigned long long>(args.first_seed), measured,
               floor_mm, sm.trans_sigma_median, 100.0 * rel, pass ? "PASS" : "FAIL");
  if (args.json) {
    std::printf("{\"seeds\": %d, \"ok_seeds\": %d, \"median_error_mm\": %.6g, "
                "\"implied_median_mm\": %.6g, \"median_sigma_norm_mm\": %.6g, "
                "\"relative\": %.6g, \"pass\": %s}\n",
                args.seeds, sm.ok, measured, floor_mm, sm.trans_sigma_median, rel,
                pass ? "true" : "false");
  }
  return pass ? 0 : 1;
}

// ---------------------------------------------------------------------------------------------
// --advice N: does the pose-set advice help? Per seed the twin's procedure is calibrated; then N
// times the pose-set check (calib/pose_set_check.hpp, what `lscan calibrate` prints) is asked for
// the best extra pose (its thresholds set so that it always proposes one), the robot goes there
// (the suggested flange pose, reported with the twin's pose noise of a new distinct pose), the
// twin renders that view's board and laser images, and the dataset is calibrated again.

struct AdviceSeed {
  bool ok = false;
  std::string reason;
  double before_mm = 0.0, after_mm = 0.0;
  int added = 0;
};

std::optional<std::string> calibrateInto(const calib::CalibrationDataset& dataset,
                                         pipeline::CalibrationStageResult& stage) {
  const pipeline::CalibrationStageOptions options;
  const pipeline::CalibrationImages images =
      pipeline::loadCalibrationImages(dataset, options.laser_channel);
  stage = pipeline::runCalibrationStage(dataset, images, options);
  if (!stage.complete() || !stage.refined || !stage.refined->converged) {
    return "lscan: " + stage.camera_status.reason + stage.hand_eye_status.reason +
           stage.plane_status.reason;
  }
  return std::nullopt;
}

AdviceSeed runAdviceSeed(std::uint64_t seed, const Args& args) {
  AdviceSeed r;
  const fs::path dir = fs::temp_directory_path() /
                       ("lscan_calacc_advice_" + std::to_string(::getpid()) + "_" +
                        std::to_string(seed));
  struct RemoveDir {
    fs::path dir;
    ~RemoveDir() { fs::remove_all(dir); }
  } remove_dir{dir};
  fs::remove_all(dir);
  sim::GenerateOptions g;
  g.directory = dir;
  g.seed = seed;
  const sim::GenerateSummary summary = sim::generateCalibrationDataset(args.scenario, g);
  if (!summary.valid) {
    r.reason = "twin: " + summary.reason;
    return r;
  }
  calib::CalibrationDataset dataset = calib::readCalibrationDataset(dir);
  const calib::SensorModel truth = calib::readSensorModel(dir / "truth.yaml").model;
  pipeline::CalibrationStageResult stage;
  if (auto why = calibrateInto(dataset, stage)) {
    r.reason = *why;
    return r;
  }
  r.before_mm = poseDifference(stage.model.T_end_cam, truth.T_end_cam).translation_mm;

  const sim::ProcedurePlan plan = sim::planCalibration(args.scenario);
  const sim::ImageRenderer renderer(args.scenario);
  const std::vector<Eigen::Vector3d> board = calib::boardPointsTargetMm(dataset.board);
  Eigen::Vector3d centre = Eigen::Vector3d::Zero();
  for (const Eigen::Vector3d& p : board) centre += p;
  centre /= static_cast<double>(board.size());
  calib::PoseSetCheckOptions check_options;
  check_options.max_information_condition = 1.0;  // always weak: always propose the best pose
  for (int k = 0; k < args.advice; ++k) {
    std::map<int, const calib::Capture*> capture_of_view;
    for (const calib::Capture& c : dataset.captures) capture_of_view[c.view] = &c;
    calib::PoseSetInput in;
    for (const calib::CalibratedView& v : stage.camera.views) {
      const calib::Capture* c = capture_of_view.at(v.view);
      if (c->T_base_end) in.views.push_back({*c->T_base_end, v.T_cam_target, v.target});
    }
    in.T_end_cam = stage.model.T_end_cam;
    in.board_centre_target_mm = centre;
    const calib::PoseSetCheck check = calib::checkPoseSet(in, check_options);
    if (!check.suggestion) break;
    const calib::SuggestedPose& sp = *check.suggestion;
    const int target = in.views[static_cast<std::size_t>(sp.reference_view)].target;
    const auto placed = std::find_if(plan.views.begin(), plan.views.end(),
                                     [&](const sim::PlannedView& v) { return v.target == target; });
    if (placed == plan.views.end()) break;
    // The robot goes to the suggested pose; it reports it with its pose noise (a new pose id).
    sim::PlannedView pv = *placed;
    pv.view = 100 + k;
    pv.robot_pose = 1000 + k;
    pv.laser_image = true;
    pv.T_base_end = sp.T_base_end;
    pv.T_cam_target = (pv.T_base_end * args.scenario.T_end_cam).inverse() * pv.T_base_target;
    const sim::SceneView scene = sim::viewScene(args.scenario, plan, pv);
    const GrayImage clear =
        renderer.render(scene, sim::ImageKind::kClear, seed * 7919 + 2 * static_cast<std::uint64_t>(k));
    const GrayImage laser = renderer.render(scene, sim::ImageKind::kLaserCalibration,
                                            seed * 7919 + 2 * static_cast<std::uint64_t>(k) + 1);
    calib::Capture c;
    c.view = pv.view;
    c.target = target;
    c.board_image = "images/advice" + std::to_string(k) + "_board.png";
    c.laser_image = "images/advice" + std::to_string(k) + "_laser.png";
    c.T_base_end = sim::reportedStaticPose(args.scenario, pv.T_base_end, seed, pv.robot_pose);
    const auto write = [&](const GrayImage& img, const fs::path& file) {
      const cv::Mat m(img.height, img.width, CV_8UC1, const_cast<std::uint8_t*>(img.pixels.data()));
      cv::imwrite((dir / file).string(), m);
    };
    write(clear, c.board_image);
    write(laser, c.laser_image);
    dataset.captures.push_back(c);
    if (auto why = calibrateInto(dataset, stage)) {
      r.reason = "with " + std::to_string(k + 1) + " suggested poses: " + *why;
      return r;
    }
    r.added = k + 1;
  }
  r.after_mm = poseDifference(stage.model.T_end_cam, truth.T_end_cam).translation_mm;
  r.ok = true;
  return r;
}

int runAdvice(const Args& base_args) {
  Args args = base_args;
  if (!args.seeds_given) args.seeds = 10;
  std::vector<double> before, after;
  int ok = 0;
  for (int i = 0; i < args.seeds; ++i) {
    const std::uint64_t seed = args.first_seed + static_cast<std::uint64_t>(i);
    const AdviceSeed r = runAdviceSeed(seed, args);
    if (r.ok) {
      ++ok;
      before.push_back(r.before_mm);
      after.push_back(r.after_mm);
      std::fprintf(stderr, "[advice] seed %llu: hand-eye translation %.4f mm -> %.4f mm (%d poses added)\n",
                   static_cast<unsigned long long>(seed), r.before_mm, r.after_mm, r.added);
    } else {
      std::fprintf(stderr, "[advice] seed %llu: FAILED: %s\n",
                   static_cast<unsigned long long>(seed), r.reason.c_str());
    }
  }
  const double b = median(before), a = median(after);
  const double cut = 1.0 - a / b;
  const bool pass = ok == args.seeds && cut >= 0.30;
  FILE* text = args.json ? stderr : stdout;
  std::fprintf(text,
               "pose-set advice over %d of %d seeds (from %llu): median hand-eye translation error "
               "%.4f mm with the procedure's poses, %.4f mm with %d suggested poses added: cut "
               "%.1f %% (bar: >= 30 %%)  %s\n",
               ok, args.seeds, static_cast<unsigned long long>(args.first_seed), b, a, args.advice,
               100.0 * cut, pass ? "PASS" : "FAIL");
  if (args.json) {
    std::printf("{\"seeds\": %d, \"ok_seeds\": %d, \"suggested_poses\": %d, "
                "\"median_before_mm\": %.6g, \"median_after_mm\": %.6g, \"cut\": %.6g, "
                "\"pass\": %s}\n",
                args.seeds, ok, args.advice, b, a, cut, pass ? "true" : "false");
  }
  return pass ? 0 : 1;
}

}  // namespace

int main(int argc, char** argv) {
  const Args args = parseArgs(argc, argv);
  tbb::global_control threads(tbb::global_control::max_allowed_parallelism,
                              static_cast<std::size_t>(std::max(1, args.threads)));
  if (args.matrix) return runMatrix(args);
  if (args.floor) return runFloor(args);
  if (args.advice > 0) return runAdvice(args);
  FILE* text = args.json ? stderr : stdout;

  std::vector<SeedResult> results;
  for (int k = 0; k < args.seeds; ++k) {
    const std::uint64_t seed = args.first_seed + static_cast<std::uint64_t>(k);
    SeedResult r = runSeed(seed, args);
    if (r.ok) {
      std::fprintf(stderr,
                   "seed %3llu  %.2f s (cpu %.2f s)  trans mm: base %.3f closed %.3f refined %.3f  k3 %.3f\n",
                   static_cast<unsigned long long>(seed), r.total_s, r.cpu_s, r.baseline[kTranslation],
                   r.closed[kTranslation], r.refined[kTranslation], r.k3_refined);
    } else {
      std::fprintf(stderr, "seed %3llu  FAILED: %s\n", static_cast<unsigned long long>(seed),
                   r.reason.c_str());
    }
    results.push_back(std::move(r));
  }

  int ok_count = 0;
  std::array<std::vector<double>, kParamCount> eb, ec, er;
  std::vector<double> times, cpu_times, trans_sigmas;
  std::map<std::string, std::vector<double>> step_times;
  std::map<std::string, std::pair<int, int>> coverage_by;  // name -> (inside, total)
  int inside = 0, total = 0;
  for (const SeedResult& r : results) {
    if (!r.ok) continue;
    ++ok_count;
    for (int p = 0; p < kParamCount; ++p) {
      eb[p].push_back(r.baseline[p]);
      ec[p].push_back(r.closed[p]);
      er[p].push_back(r.refined[p]);
    }
    times.push_back(r.total_s);
    trans_sigmas.push_back(r.trans_sigma_mm);
    cpu_times.push_back(r.cpu_s);
    for (const auto& [s, t] : r.step_s) step_times[s].push_back(t);
    for (const auto& [name, z] : r.z) {
      const bool in = std::isfinite(z) && z <= 2.0;
      inside += in;
      ++total;
      coverage_by[name].first += in;
      ++coverage_by[name].second;
    }
  }

  std::fprintf(text, "calibration accuracy over %d of %d seeds (from %llu), %d threads\n",
               ok_count, args.seeds, static_cast<unsigned long long>(args.first_seed),
               args.threads);
  std::fprintf(text, "median |error| vs truth; ratio = lscan refined / baseline\n");
  std::fprintf(text, "%-15s %-4s %10s %10s %10s %7s %8s  %s\n", "parameter", "unit", "baseline",
               "closed", "refined", "ratio", "target", "verdict");
  bool all_pass = ok_count == args.seeds;
  struct Row {
    double base, closed, refined, ratio;
    bool pass;
  };
  std::array<Row, kParamCount> rows{};
  for (int p = 0; p < kParamCount; ++p) {
    Row& row = rows[p];
    row.base = median(eb[p]);
    row.closed = median(ec[p]);
    row.refined = median(er[p]);
    row.ratio = row.refined / row.base;
    const double max_ratio = p == kTranslation ? 0.7 : 1.0;
    row.pass = row.refined <= kTarget[p] && row.refined <= max_ratio * row.base;
    all_pass &= row.pass;
    std::fprintf(text, "%-15s %-4s %10.4f %10.4f %10.4f %7.3f %8.3f  %s%s\n", kParamName[p],
                 kParamUnit[p], row.base, row.closed, row.refined, row.ratio, kTarget[p],
                 row.pass ? "PASS" : "FAIL",
                 p == kTranslation ? " (needs ratio <= 0.70)" : "");
  }
  // The information limit of the hand-eye translation: the refinement's stated 1-sigma (inverse
  // Hessian, with the robot-pose prior). For an isotropic 3-D Gaussian error the median |error|
  // is 0.89 times the 1-sigma norm sqrt(sx^2 + sy^2 + sz^2).
  std::fprintf(text,
               "hand-eye translation: median stated 1-sigma (norm) %.4f mm, so an unbiased "
               "estimator's median |error| is about %.4f mm\n",
               median(trans_sigmas), 0.89 * median(trans_sigmas));
  const double coverage = total ? 100.0 * inside / total : 0.0;
  const bool coverage_pass = coverage >= 90.0;
  all_pass &= coverage_pass;
  std::fprintf(text, "2-sigma coverage (refined): %d / %d = %.1f %% (target >= 90 %%)  %s\n",
               inside, total, coverage, coverage_pass ? "PASS" : "FAIL");
  std::fprintf(text, "  per component:");
  for (const auto& [name, c] : coverage_by) {
    std::fprintf(text, " %s %d/%d", name.c_str(), c.first, c.second);
  }
  std::fprintf(text, "\n");
  const double t_med = median(times);
  const bool time_pass = t_med < 2.0;
  all_pass &= time_pass;
  std::fprintf(text,
               "compute time per dataset (decode + detect + calibrate + refine): median %.3f s "
               "(target < 2 s)  %s\n",
               t_med, time_pass ? "PASS" : "FAIL");
  std::fprintf(text, "  median CPU time (all threads) %.3f s; median wall per step:",
               median(cpu_times));
  for (const auto& [s, t] : step_times) std::fprintf(text, " [%s] %.3f s", s.c_str(), median(t));
  std::fprintf(text, "\n");

  if (args.json) {
    std::printf("{\"seeds\": %d, \"ok_seeds\": %d, \"first_seed\": %llu, \"threads\": %d, "
                "\"parameters\": {",
                args.seeds, ok_count, static_cast<unsigned long long>(args.first_seed),
                args.threads);
    for (int p = 0; p < kParamCount; ++p) {
      std::printf("%s\"%s\": {\"unit\": \"%s\", \"baseline\": %.6g, \"closed_form\": %.6g, "
                  "\"refined\": %.6g, \"ratio\": %.6g, \"target\": %g, \"pass\": %s}",
                  p ? ", " : "", kParamName[p], kParamUnit[p], rows[p].base, rows[p].closed,
                  rows[p].refined, rows[p].ratio, kTarget[p], rows[p].pass ? "true" : "false");
    }
    std::printf("}, \"coverage_2sigma\": {\"inside\": %d, \"total\": %d, \"percent\": %.3f, "
                "\"pass\": %s}, \"time_s\": {\"median\": %.4f, \"cpu_median\": %.4f, \"pass\": %s, \"steps\": {",
                inside, total, coverage, coverage_pass ? "true" : "false", t_med, median(cpu_times),
                time_pass ? "true" : "false");
    bool first = true;
    for (const auto& [s, t] : step_times) {
      std::printf("%s\"%s\": %.4f", first ? "" : ", ", s.c_str(), median(t));
      first = false;
    }
    std::printf("}}, \"pass\": %s}\n", all_pass ? "true" : "false");
  }
  return all_pass ? 0 : 1;
}
