#pragma once
/// The paper's accuracy verification (section IV-C, Table II): a board fixed in the base frame,
/// the laser stripe laid across its grid at several robot poses; the crossings of the stripe with
/// the grid lines are measured with a calibrated sensor model and compared.
///
/// Per view:
///  1. board pose T_cam_target: the board is detected in the clear image (in the laser image only
///     when the view has no clear image; views in parallel) and its pose solved from the
///     undistorted features (PnP). When it is not found (e.g. the board leaves the image), the pose
///     comes from the robot: T_cam_target = (T_base_end T_end_cam)^-1 T_base_target, with
///     T_base_target averaged over the detected views (one target placement).
///  2. stripe: the frame pipeline's StripeExtractor + filterProfile on (laser - clear).
///  3. crossings (findGridCrossings): the grid lines are x_target = k s (k = 0..cols-1) and
///     y_target = k s (k = 0..rows-1) through the inner corners. The stripe pixels are placed on
///     the board plane; near each grid line the stripe is fitted locally as a line (TLS, target
///     coordinates), intersected with the grid line, and the crossing projected back to the image:
///     a sub-pixel image position interpolated from the stripe's own pixels (the board pose only
///     says where along the stripe the grid line is).
///  4. each crossing is triangulated with the CALIBRATED laser plane (calib::triangulatePixel) and
///     taken to the base frame by eq. (2): p_base = T_base_end * T_end_cam * p_cam.
/// Metrics:
///  - interval error: for neighbouring views (dataset order) and each grid line both crossed,
///    measured |p_a - p_b| minus the nominal interval. Nominal: with truth, the same distance
///    between the true crossings (exact); without truth, where the calibrated laser plane at
///    pose a and at pose b (moved by the reported relative robot motion) meets the grid line of
///    view a's board pose (in view a's camera frame). Note: robot motions that are pure
///    translations parallel to the board make intervals insensitive to the plane's distance.
///  - plane-fitting error: one TLS plane (no RANSAC) through all base-frame crossings (they lie on
///    the board); |point-to-plane distance| statistics.
///  - absolute error (with truth): |p_base - true crossing|, the true crossing being where the
///    point's grid line (true T_base_target) meets the true laser plane at the true robot pose.
/// Statistics are of absolute values: mean, sample standard deviation (n - 1), max.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <cstdint>
#include <filesystem>
#include <map>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "calib/calibration_dataset.hpp"
#include "calib/camera_calibration.hpp"
#include "calib/camera_model.hpp"
#include "calib/sensor_model.hpp"
#include "pipeline/calibration_stage.hpp"
#include "pipeline/profile_filter.hpp"
#include "pipeline/stripe_extractor.hpp"

namespace lscan::pipeline {

/// Grid lines x_target = k s (kX) or y_target = k s (kY).
enum class GridFamily : std::uint8_t { kX, kY };

struct GridCrossingOptions {
  /// Stripe points this close to a grid line (in grid spacings) enter its local line fit. More
  /// than one spacing, so that each side reaches a light square: on a chessboard the stripe is
  /// too dim on the dark squares to be extracted, and each grid line has a dark square on one
  /// side of the stripe.
  double fit_half_length_spacings = 1.5;
  int min_points_each_side = 3;  ///< of the grid line, for the local fit (no extrapolation)
  double max_fit_rms_mm = 0.3;   ///< a local fit worse than this is rejected
  double min_crossing_angle_rad = 0.5235988;  ///< 30 deg between stripe and grid line
  double margin_spacings = 0.5;  ///< crossings must lie within the inner corners +- this (along)
};

struct GridCrossing {
  GridFamily family = GridFamily::kX;
  int index = 0;                                          ///< k of the grid line
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();           ///< image position, px
  Eigen::Vector2d p_target_mm = Eigen::Vector2d::Zero();  ///< on the board (x, y)
  int fit_points = 0;
};

/// The crossings of one view's stripe with the grid lines, ordered by family then k.
std::vector<GridCrossing> findGridCrossings(const calib::CameraModel& camera,
                                            const calib::BoardSpec& board,
                                            const Eigen::Isometry3d& T_cam_target,
                                            std::span<const Eigen::Vector2d> stripe_px,
                                            const GridCrossingOptions& options = {});

/// What the simulator knows (truth.yaml): the true laser plane and hand-eye, per view id the
/// true robot pose and board pose.
struct VerificationTruth {
  calib::LaserPlane laser_plane;
  Eigen::Isometry3d T_end_cam = Eigen::Isometry3d::Identity();
  std::map<int, Eigen::Isometry3d> T_base_end;     ///< per view id
  std::map<int, Eigen::Isometry3d> T_base_target;  ///< per view id
};

/// Reads DIR/truth.yaml; nullopt when it does not exist. Throws InputError when it is malformed.
std::optional<VerificationTruth> readVerificationTruth(const std::filesystem::path& directory);

/// One view, ready for the geometry.
struct VerificationViewInput {
  int view = 0;
  Eigen::Isometry3d T_base_end = Eigen::Isometry3d::Identity();    ///< reported robot pose, mm
  Eigen::Isometry3d T_cam_target = Eigen::Isometry3d::Identity();  ///< board pose, mm
  std::vector<Eigen::Vector2d> stripe_px;
};

enum class BoardPoseSource : std::uint8_t { kClearImage, kLaserImage, kRobotPose, kNone };

struct VerificationViewReport {
  int view = 0;
  BoardPoseSource board_pose = BoardPoseSource::kNone;
  int stripe_points = 0;
  int crossings = 0;
  std::string skipped;  ///< why the view gave no crossing; empty when it did
};

struct VerificationPoint {
  int view = 0;
  GridFamily family = GridFamily::kX;
  int index = 0;
  Eigen::Vector2d uv = Eigen::Vector2d::Zero();
  Eigen::Vector3d p_base_mm = Eigen::Vector3d::Zero();
  std::optional<Eigen::Vector3d> p_base_true_mm;  ///< with truth
};

struct IntervalMeasurement {
  int view_a = 0, view_b = 0;
  GridFamily family = GridFamily::kX;
  int index = 0;
  double measured_mm = 0.0;
  double nominal_mm = 0.0;
  double error_mm = 0.0;  ///< measured - nominal
};

/// Statistics of absolute values.
struct ErrorStats {
  int count = 0;
  double mean_mm = 0.0;
  double std_mm = 0.0;  ///< sample standard deviation (0 for fewer than 2)
  double max_mm = 0.0;
};

struct VerificationOptions {
  StripeExtractorOptions stripe = calibrationStripeOptions();
  ProfileFilterOptions stripe_filter;
  GridCrossingOptions crossing;
  calib::BoardDetectionOptions detection;
  bool use_truth = true;  ///< nominal intervals from truth when given
};

struct VerificationResult {
  bool valid = false;  ///< at least one interval measured
  std::string reason;  ///< why not valid
  bool nominal_from_truth = false;
  std::vector<VerificationViewReport> views;
  std::vector<VerificationPoint> points;
  std::vector<IntervalMeasurement> intervals;
  ErrorStats interval_error;
  ErrorStats plane_error;  ///< count 0 when the plane could not be fitted
  Eigen::Vector3d plane_normal_base = Eigen::Vector3d::UnitZ();
  double plane_distance_mm = 0.0;            ///< n . p = d in the base frame
  std::optional<ErrorStats> absolute_error;  ///< with truth
  std::vector<std::string> warnings;
};

/// Steps 3-4 and the metrics on given stripes and board poses (no images). `truth`, when given,
/// gives nominal intervals and absolute errors; its view ids are those of `views`.
VerificationResult verifyFromStripes(std::span<const VerificationViewInput> views,
                                     const calib::BoardSpec& board, const calib::SensorModel& model,
                                     const VerificationTruth* truth = nullptr,
                                     const VerificationOptions& options = {});

/// The whole experiment on a dataset (every view needs a robot pose and a laser image, else
/// InputError). Precondition: images come from loadCalibrationImages(dataset, ...).
VerificationResult runVerification(const calib::CalibrationDataset& dataset,
                                   const CalibrationImages& images, const calib::SensorModel& model,
                                   const VerificationTruth* truth = nullptr,
                                   const VerificationOptions& options = {});

}  // namespace lscan::pipeline
