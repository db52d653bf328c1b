#include "pipeline/verification.hpp"

#include <tbb/parallel_for.h>

#include <Eigen/SVD>
#include <algorithm>
#include <cmath>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <string>

#include "calib/dense_solvers.hpp"
#include "calib/detail/opencv_matrix.hpp"
#include "calib/detail/opencv_yaml.hpp"
#include "calib/input_error.hpp"
#include "calib/plane_fit.hpp"
#include "calib/sensor_model_io.hpp"
#include "calib/triangulation.hpp"
#include "pipeline/laser_difference.hpp"

namespace lscan::pipeline {
namespace {

/// Grid line k of a family in target coordinates: origin and unit direction (z = 0).
void gridLineTarget(GridFamily family, int k, double s, Eigen::Vector3d& origin,
                    Eigen::Vector3d& direction) {
  if (family == GridFamily::kX) {
    origin = {k * s, 0.0, 0.0};
    direction = Eigen::Vector3d::UnitY();
  } else {
    origin = {0.0, k * s, 0.0};
    direction = Eigen::Vector3d::UnitX();
  }
}

/// Number of grid lines of a family (lines through the inner corners / feature centres).
int gridLineCount(const calib::BoardSpec& board, GridFamily family) {
  if (family == GridFamily::kY) return board.rows;
  return board.type == calib::BoardType::kAsymmetricCircles ? 2 * board.cols : board.cols;
}

/// Where the line o + t u meets the plane n . p = d; nullopt when nearly parallel.
std::optional<Eigen::Vector3d> linePlane(const Eigen::Vector3d& o, const Eigen::Vector3d& u,
                                         const Eigen::Vector3d& n, double d) {
  const double nu = n.dot(u);
  if (std::abs(nu) < 1e-9) return std::nullopt;
  return o + u * ((d - n.dot(o)) / nu);
}

/// The camera-frame laser plane moved into frame a by T_a_cam: (n_a, d_a).
void planeIn(const Eigen::Isometry3d& T_a_cam, const calib::LaserPlane& plane, Eigen::Vector3d& n_a,
             double& d_a) {
  n_a = T_a_cam.linear() * plane.normal_cam;
  d_a = plane.distance_mm + n_a.dot(T_a_cam.translation());
}

ErrorStats statsOfAbs(const std::vector<double>& values) {
  ErrorStats s;
  s.count = static_cast<int>(values.size());
  if (values.empty()) return s;
  double sum = 0.0;
  for (const double v : values) {
    sum += std::abs(v);
    s.max_mm = std::max(s.max_mm, std::abs(v));
  }
  s.mean_mm = sum / s.count;
  if (s.count > 1) {
    double ss = 0.0;
    for (const double v : values) ss += (std::abs(v) - s.mean_mm) * (std::abs(v) - s.mean_mm);
    s.std_mm = std::sqrt(ss / (s.count - 1));
  }
  return s;
}

Eigen::Isometry3d isometryFromMat(const cv::Mat& m, const std::string& file,
                                  const std::string& field) {
  if (m.rows != 4 || m.cols != 4) throw InputError(file, 0, field, "expected a 4x4 matrix");
  cv::Mat md;
  m.convertTo(md, CV_64F);
  Eigen::Matrix4d M;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) M(r, c) = md.at<double>(r, c);
  if (!M.allFinite()) throw InputError(file, 0, field, "non-finite value");
  const Eigen::Matrix3d R = M.topLeftCorner<3, 3>();
  if ((R.transpose() * R - Eigen::Matrix3d::Identity()).norm() > 1e-6 || R.determinant() < 0) {
    throw InputError(file, 0, field, "not a rotation");
  }
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = R;
  T.translation() = M.topRightCorner<3, 1>();
  return T;
}

/// Board pose from canonically numbered features: undistorted exactly with lscan's model (skew
/// included), then PnP on normalised coordinates (identity K, no distortion).
std::optional<Eigen::Isometry3d> boardPose(const calib::CameraModel& camera,
                                           const calib::BoardSpec& board,
                                           const std::vector<Eigen::Vector2d>& features_px) {
  const std::vector<Eigen::Vector3d> object = calib::boardPointsTargetMm(board);
  std::vector<cv::Point3d> obj;
  std::vector<cv::Point2d> img;
  for (std::size_t i = 0; i < features_px.size() && i < object.size(); ++i) {
    const auto xy =
        calib::undistortNormalized(camera, calib::normalizedFromPixel(camera, features_px[i]));
    if (!xy) continue;
    obj.emplace_back(object[i].x(), object[i].y(), object[i].z());
    img.emplace_back(xy->x(), xy->y());
  }
  if (obj.size() < 6) return std::nullopt;
  cv::Mat rvec, tvec;
  if (!cv::solvePnP(obj, img, cv::Mat::eye(3, 3, CV_64F), cv::Mat(), rvec, tvec, false,
                    cv::SOLVEPNP_ITERATIVE)) {
    return std::nullopt;
  }
  cv::Mat R;
  cv::Rodrigues(rvec, R);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = R.at<double>(r, c);
    T.translation()(r) = tvec.at<double>(r);
  }
  return T;
}

/// Mean of poses: translations averaged, the rotation mean projected back onto SO(3).
Eigen::Isometry3d meanPose(const std::vector<Eigen::Isometry3d>& poses) {
  Eigen::Matrix3d Rsum = Eigen::Matrix3d::Zero();
  Eigen::Vector3d tsum = Eigen::Vector3d::Zero();
  for (const auto& T : poses) {
    Rsum += T.linear();
    tsum += T.translation();
  }
  Eigen::JacobiSVD<Eigen::Matrix3d> svd(Rsum, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Matrix3d D = Eigen::Matrix3d::Identity();
  D(2, 2) = (svd.matrixU() * svd.matrixV().transpose()).determinant() < 0 ? -1.0 : 1.0;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = svd.matrixU() * D * svd.matrixV().transpose();
  T.translation() = tsum / static_cast<double>(poses.size());
  return T;
}

}  // namespace

std::vector<GridCrossing> findGridCrossings(const calib::CameraModel& camera,
                                            const calib::BoardSpec& board,
                                            const Eigen::Isometry3d& T_cam_target,
                                            std::span<const Eigen::Vector2d> stripe_px,
                                            const GridCrossingOptions& options) {
  std::vector<GridCrossing> crossings;
  const calib::BoardPlanePoints on_plane =
      calib::pointsOnBoardPlane(camera, T_cam_target, stripe_px);
  const Eigen::Isometry3d T_target_cam = T_cam_target.inverse();
  std::vector<Eigen::Vector2d> xy;
  xy.reserve(on_plane.points_cam_mm.size());
  for (const auto& p : on_plane.points_cam_mm) xy.push_back((T_target_cam * p).head<2>());

  const double s = board.spacing_mm;
  const double w = options.fit_half_length_spacings * s;
  std::vector<Eigen::Vector2d> local;
  for (const GridFamily family : {GridFamily::kX, GridFamily::kY}) {
    // a: coordinate across the grid line (x for kX), b: along it.
    const int across = family == GridFamily::kX ? 0 : 1;
    const int along = 1 - across;
    const int along_count =
        gridLineCount(board, family == GridFamily::kX ? GridFamily::kY : GridFamily::kX);
    const double along_min = -options.margin_spacings * s;
    const double along_max = (along_count - 1 + options.margin_spacings) * s;
    for (int k = 0; k < gridLineCount(board, family); ++k) {
      const double c = k * s;
      local.clear();
      int below = 0, above = 0;
      for (const auto& q : xy) {
        const double da = q(across) - c;
        if (std::abs(da) > w || q(along) < along_min - w || q(along) > along_max + w) continue;
        local.push_back(q);
        (da < 0 ? below : above)++;
      }
      if (below < options.min_points_each_side || above < options.min_points_each_side) continue;
      // TLS line through the local points.
      Eigen::Vector2d mean = Eigen::Vector2d::Zero();
      for (const auto& q : local) mean += q;
      mean /= static_cast<double>(local.size());
      Eigen::Matrix2d C = Eigen::Matrix2d::Zero();
      for (const auto& q : local) C += (q - mean) * (q - mean).transpose();
      const calib::SymmetricEigen2 eig = calib::symmetricEigen(C);
      const Eigen::Vector2d dir = eig.vectors.col(1);
      const double rms = std::sqrt(std::max(0.0, eig.values(0)) / local.size());
      if (rms > options.max_fit_rms_mm) continue;
      // Angle between the stripe and the grid line (direction: the `along` axis).
      const double angle = std::acos(std::min(1.0, std::abs(dir(along))));
      if (angle < options.min_crossing_angle_rad) continue;
      const double t = (c - mean(across)) / dir(across);
      const Eigen::Vector2d hit = mean + t * dir;
      if (hit(along) < along_min || hit(along) > along_max) continue;
      const auto uv = calib::project(camera, T_cam_target * Eigen::Vector3d(hit.x(), hit.y(), 0));
      if (!uv) continue;
      GridCrossing g;
      g.family = family;
      g.index = k;
      g.uv = *uv;
      g.p_target_mm = hit;
      g.fit_points = static_cast<int>(local.size());
      crossings.push_back(g);
    }
  }
  return crossings;
}

std::optional<VerificationTruth> readVerificationTruth(const std::filesystem::path& directory) {
  const std::filesystem::path path = directory / "truth.yaml";
  if (!std::filesystem::exists(path)) return std::nullopt;
  const std::string file = path.string();
  VerificationTruth truth;
  const calib::LoadedSensorModel loaded = calib::readSensorModel(path);
  truth.laser_plane = loaded.model.laser_plane;
  truth.T_end_cam = loaded.model.T_end_cam;
  const calib::detail::OpenCvYaml yaml = calib::detail::openOpenCvYaml(path);
  const cv::FileStorage& fs = yaml.storage;
  const cv::FileNode views = fs["views"];
  if (!views.isSeq()) throw InputError(file, 0, "views", "missing or not a sequence");
  for (const cv::FileNode& v : views) {
    if (v["view"].empty()) throw InputError(file, 0, "views.view", "missing");
    if (!v["view"].isInt()) throw InputError(file, 0, "views.view", "not an integer");
    const int id = static_cast<int>(v["view"]);
    const std::string prefix = "views[" + std::to_string(id) + "].";
    // The shape is checked before OpenCV reads a matrix: it allocates rows x cols first.
    calib::detail::checkOpenCvMatrixShape(v["T_base_end"], file, prefix + "T_base_end");
    calib::detail::checkOpenCvMatrixShape(v["T_base_target"], file, prefix + "T_base_target");
    cv::Mat be, bt;
    v["T_base_end"] >> be;
    v["T_base_target"] >> bt;
    truth.T_base_end[id] = isometryFromMat(be, file, prefix + "T_base_end");
    truth.T_base_target[id] = isometryFromMat(bt, file, prefix + "T_base_target");
  }
  return truth;
}

VerificationResult verifyFromStripes(std::span<const VerificationViewInput> views,
                                     const calib::BoardSpec& board, const calib::SensorModel& model,
                                     const VerificationTruth* truth,
                                     const VerificationOptions& options) {
  VerificationResult result;
  const bool use_truth = truth != nullptr && options.use_truth;
  const double s = board.spacing_mm;
  // Per view: crossings keyed by (family, k) -> index into result.points.
  std::vector<std::map<std::pair<int, int>, std::size_t>> by_line(views.size());
  std::vector<double> abs_errors;
  for (std::size_t vi = 0; vi < views.size(); ++vi) {
    const VerificationViewInput& in = views[vi];
    VerificationViewReport rep;
    rep.view = in.view;
    rep.stripe_points = static_cast<int>(in.stripe_px.size());
    const std::vector<GridCrossing> crossings =
        findGridCrossings(model.camera, board, in.T_cam_target, in.stripe_px, options.crossing);
    const Eigen::Isometry3d T_base_cam = in.T_base_end * model.T_end_cam;
    // The true laser plane and board of this view, in the base frame.
    const bool have_truth =
        truth != nullptr && truth->T_base_end.count(in.view) && truth->T_base_target.count(in.view);
    Eigen::Vector3d n_true = Eigen::Vector3d::Zero();
    double d_true = 0.0;
    if (have_truth) {
      planeIn(truth->T_base_end.at(in.view) * truth->T_end_cam, truth->laser_plane, n_true, d_true);
    }
    for (const GridCrossing& g : crossings) {
      const calib::Triangulated tri =
          calib::triangulatePixel(model.camera, model.laser_plane, g.uv);
      if (tri.status != calib::TriangulationStatus::kOk) continue;
      VerificationPoint p;
      p.view = in.view;
      p.family = g.family;
      p.index = g.index;
      p.uv = g.uv;
      p.p_base_mm = T_base_cam * tri.p_cam_mm;  // eq. (2)
      if (have_truth) {
        Eigen::Vector3d o, u;
        gridLineTarget(g.family, g.index, s, o, u);
        const Eigen::Isometry3d& T_bt = truth->T_base_target.at(in.view);
        p.p_base_true_mm = linePlane(T_bt * o, T_bt.linear() * u, n_true, d_true);
        if (p.p_base_true_mm) abs_errors.push_back((p.p_base_mm - *p.p_base_true_mm).norm());
      }
      by_line[vi][{static_cast<int>(g.family), g.index}] = result.points.size();
      result.points.push_back(p);
      ++rep.crossings;
    }
    if (rep.crossings == 0) {
      rep.skipped =
          rep.stripe_points == 0 ? "no laser stripe found" : "the stripe crosses no grid line";
      result.warnings.push_back("view " + std::to_string(in.view) + ": " + rep.skipped +
                                " (skipped)");
    }
    result.views.push_back(rep);
  }

  // Intervals between neighbouring views that gave crossings.
  result.nominal_from_truth = use_truth;
  std::vector<double> interval_errors;
  std::size_t prev = views.size();
  for (std::size_t vi = 0; vi < views.size(); ++vi) {
    if (by_line[vi].empty()) continue;
    if (prev == views.size()) {
      prev = vi;
      continue;
    }
    const VerificationViewInput& a = views[prev];
    const VerificationViewInput& b = views[vi];
    // Without truth: the calibrated planes of poses a and b in camera a's frame.
    Eigen::Vector3d n_a = model.laser_plane.normal_cam, n_b;
    const double d_a = model.laser_plane.distance_mm;
    double d_b = 0.0;
    const Eigen::Isometry3d T_cama_camb =
        (a.T_base_end * model.T_end_cam).inverse() * (b.T_base_end * model.T_end_cam);
    planeIn(T_cama_camb, model.laser_plane, n_b, d_b);
    for (const auto& [key, ia] : by_line[prev]) {
      const auto it = by_line[vi].find(key);
      if (it == by_line[vi].end()) continue;
      const VerificationPoint& pa = result.points[ia];
      const VerificationPoint& pb = result.points[it->second];
      IntervalMeasurement m;
      m.view_a = a.view;
      m.view_b = b.view;
      m.family = pa.family;
      m.index = pa.index;
      m.measured_mm = (pa.p_base_mm - pb.p_base_mm).norm();
      if (use_truth) {
        if (!pa.p_base_true_mm || !pb.p_base_true_mm) continue;
        m.nominal_mm = (*pa.p_base_true_mm - *pb.p_base_true_mm).norm();
      } else {
        Eigen::Vector3d o, u;
        gridLineTarget(pa.family, pa.index, s, o, u);
        const Eigen::Vector3d o_cam = a.T_cam_target * o;
        const Eigen::Vector3d u_cam = a.T_cam_target.linear() * u;
        const auto qa = linePlane(o_cam, u_cam, n_a, d_a);
        const auto qb = linePlane(o_cam, u_cam, n_b, d_b);
        if (!qa || !qb) continue;
        m.nominal_mm = (*qa - *qb).norm();
      }
      m.error_mm = m.measured_mm - m.nominal_mm;
      interval_errors.push_back(m.error_mm);
      result.intervals.push_back(m);
    }
    prev = vi;
  }
  result.interval_error = statsOfAbs(interval_errors);
  if (truth != nullptr) result.absolute_error = statsOfAbs(abs_errors);

  // Plane through all crossings (base frame), TLS without RANSAC.
  std::vector<Eigen::Vector3d> pts;
  for (const auto& p : result.points) pts.push_back(p.p_base_mm);
  calib::PlaneFitOptions fit_options;
  fit_options.use_ransac = false;
  std::string reason;
  if (const auto fit = calib::fitLaserPlane(pts, fit_options, &reason)) {
    std::vector<double> distances;
    for (const auto& p : pts) distances.push_back(calib::signedDistanceMm(fit->plane, p));
    result.plane_error = statsOfAbs(distances);
    result.plane_normal_base = fit->plane.normal_cam;
    result.plane_distance_mm = fit->plane.distance_mm;
  } else {
    result.warnings.push_back("plane fit: " + reason);
  }

  if (result.intervals.empty()) {
    result.reason = result.points.empty() ? "no stripe crossed a grid line"
                                          : "no grid line was crossed in two neighbouring views";
  } else {
    result.valid = true;
  }
  return result;
}

VerificationResult runVerification(const calib::CalibrationDataset& dataset,
                                   const CalibrationImages& images, const calib::SensorModel& model,
                                   const VerificationTruth* truth,
                                   const VerificationOptions& options) {
  const std::string captures_file = (dataset.directory / "captures.csv").string();
  if (model.camera.width != dataset.image_width || model.camera.height != dataset.image_height) {
    throw InputError(captures_file, 0, "image size",
                     "the dataset's images are " + std::to_string(dataset.image_width) + "x" +
                         std::to_string(dataset.image_height) +
                         " but the sensor model's camera is " + std::to_string(model.camera.width) +
                         "x" + std::to_string(model.camera.height));
  }
  if (dataset.board.type == calib::BoardType::kCharuco) {
    // The grid crossings below assume every feature of the board, in order, in every view.
    throw InputError((dataset.directory / "dataset.yaml").string(), 0, "board.type",
                     "lscan verify needs a chessboard or circle grid seen whole; a ChArUco "
                     "board is for calibration only");
  }
  const std::size_t n = dataset.captures.size();
  for (const auto& c : dataset.captures) {
    if (!c.T_base_end) throw InputError(captures_file, c.csv_line, "pose", "robot pose missing");
    if (c.laser_image.empty()) {
      throw InputError(captures_file, c.csv_line, "laser_image", "laser image missing");
    }
    if (c.target != dataset.captures.front().target) {
      throw InputError(captures_file, c.csv_line, "target",
                       "verification needs one target placement (fixed board)");
    }
  }
  // 1. Board poses: detected where possible, else from the robot pose.
  std::vector<std::optional<Eigen::Isometry3d>> T_cam_target(n);
  std::vector<BoardPoseSource> source(n, BoardPoseSource::kNone);
  tbb::parallel_for(std::size_t{0}, n, [&](std::size_t i) {
    const bool clear = !images.board[i].pixels.empty();
    const GrayImage& img = clear ? images.board[i] : images.laser[i];
    if (img.pixels.empty()) return;
    const calib::BoardDetection det =
        calib::detectBoard(img.view(), dataset.board, options.detection);
    if (!det.found) return;
    T_cam_target[i] = boardPose(model.camera, dataset.board, det.features_px);
    if (T_cam_target[i]) {
      source[i] = clear ? BoardPoseSource::kClearImage : BoardPoseSource::kLaserImage;
    }
  });
  std::vector<Eigen::Isometry3d> T_base_target_detected;
  for (std::size_t i = 0; i < n; ++i) {
    if (T_cam_target[i]) {
      T_base_target_detected.push_back(*dataset.captures[i].T_base_end * model.T_end_cam *
                                       *T_cam_target[i]);
    }
  }
  std::vector<std::string> pose_warnings;
  if (!T_base_target_detected.empty()) {
    const Eigen::Isometry3d T_base_target = meanPose(T_base_target_detected);
    for (std::size_t i = 0; i < n; ++i) {
      if (T_cam_target[i]) continue;
      T_cam_target[i] =
          (*dataset.captures[i].T_base_end * model.T_end_cam).inverse() * T_base_target;
      source[i] = BoardPoseSource::kRobotPose;
      pose_warnings.push_back("view " + std::to_string(dataset.captures[i].view) +
                              ": board not detected; its pose comes from the robot pose and the "
                              "detected views");
    }
  }
  // 2. Stripes.
  StripeExtractor extractor(dataset.image_width, dataset.image_height, options.stripe);
  StripeProfile profile;
  GrayImage difference;
  std::vector<VerificationViewInput> inputs;
  std::vector<std::string> skipped;
  std::vector<BoardPoseSource> input_source;
  for (std::size_t i = 0; i < n; ++i) {
    const calib::Capture& c = dataset.captures[i];
    if (!T_cam_target[i]) {
      skipped.push_back("view " + std::to_string(c.view) +
                        ": the board was found in no view (skipped)");
      continue;
    }
    const GrayImage* stripe_image = &images.laser[i];
    if (!images.laser_clear[i].pixels.empty()) {
      subtractBackground(images.laser[i], images.laser_clear[i], difference);
      stripe_image = &difference;
    }
    extractor.extract(stripe_image->view(), profile);
    filterProfile(profile, options.stripe_filter);
    VerificationViewInput in;
    in.view = c.view;
    in.T_base_end = *c.T_base_end;
    in.T_cam_target = *T_cam_target[i];
    for (int line = 0; line < profile.line_count; ++line) {
      const int slot = profile.index(line);
      if (profile.valid(slot)) in.stripe_px.push_back(profile.pixel(slot));
    }
    inputs.push_back(std::move(in));
    input_source.push_back(source[i]);
  }
  VerificationResult result = verifyFromStripes(inputs, dataset.board, model, truth, options);
  for (std::size_t k = 0; k < result.views.size(); ++k)
    result.views[k].board_pose = input_source[k];
  result.warnings.insert(result.warnings.begin(), skipped.begin(), skipped.end());
  result.warnings.insert(result.warnings.begin(), pose_warnings.begin(), pose_warnings.end());
  return result;
}

}  // namespace lscan::pipeline
