#pragma once
/// The calibration stage: one calibration dataset in, the sensor model out (the paper's
/// section III-E, Fig. 5). It feeds calib's pure math with what it needs:
///  1. camera (III-B): the board is detected in every clear image (in parallel), Zhang's method on
///     all of them (both steps of the paper's procedure);
///  2. hand-eye (III-D): views with robot poses, paired within each target placement, AX = XB;
///     a dataset with `mount: eye_to_hand` (the camera fixed, the board on the flange) solves
///     T_base_cam and T_end_board instead (calib/eye_to_hand.hpp), and the model records the mount;
///  3. laser plane (III-C): in every view with a laser image the stripe is extracted (the frame
///     pipeline's own StripeExtractor) from the laser image minus its clear twin, which removes
///     board texture, ambient light and background (a single-image colour view: the laser's
///     channel minus the larger of the other two, exposure-matched the same way, then masked to
///     the board's outline in the image: the grid extended by board_margin_spacings); stripe points are placed on the board plane by
///     the view's extrinsics, only those on the board are kept, and the plane is fitted (TLS in
///     RANSAC).
/// Every stage runs that the data allows: board images only give the camera; with robot poses of
/// one placement also the hand-eye; with laser images also the plane. What could not run says why.

#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "calib/calibration_dataset.hpp"
#include "calib/camera_calibration.hpp"
#include "calib/eye_to_hand.hpp"
#include "calib/hand_eye.hpp"
#include "calib/image.hpp"
#include "calib/joint_refinement.hpp"
#include "calib/plane_fit.hpp"
#include "calib/sensor_model.hpp"
#include "pipeline/profile_filter.hpp"
#include "pipeline/stripe_extractor.hpp"

namespace lscan::pipeline {

/// Stripe settings for calibration images: Steger, strongest peak, a low threshold (the difference
/// image has no background).
StripeExtractorOptions calibrationStripeOptions();

struct CalibrationStageOptions {
  calib::CameraCalibrationOptions camera;
  calib::HandEyeOptions hand_eye;
  calib::PlaneFitOptions plane;
  StripeExtractorOptions stripe = calibrationStripeOptions();
  /// Steger's smoothing from the stripe itself: the median FWHM of the unsaturated stripe points
  /// of every laser view (a first pass) sets stripe.steger_sigma_px by
  /// stegerSigmaForStripeWidth(); false keeps stripe.steger_sigma_px as given.
  bool derive_steger_sigma = true;
  ProfileFilterOptions stripe_filter;
  /// Channel of colour laser images (and of their clear twins, for the difference): red for a
  /// 635 nm laser. Clear images for board detection always use luma.
  GrayConversion laser_channel = GrayConversion::kRed;
  /// Stripe points are kept when they fall on the board's grid of features extended by this many
  /// grid spacings on every side (0.5: half a square beyond the outer inner corners).
  double board_margin_spacings = 0.5;
  /// Refine camera, plane and hand-eye jointly after the closed-form stages (when all three ran).
  bool joint_refinement = true;
  /// Every n-th stripe point of a view (along the stripe) enters the joint refinement. Neighbouring
  /// columns share their errors (the extractor's Steger smoothing, about 1.5 px, the optics' blur
  /// and the speckle): counted as independent they would overstate the information on the plane
  /// and understate its sigma. At 4 columns the smoothing's correlation is below 0.2.
  int refinement_stripe_stride = 4;
  calib::JointRefinementOptions refinement;
};

/// What the camera options impose on the joint refinement: known intrinsics (fixed_camera) stay
/// fixed; fixed distortion terms stay fixed; a prior becomes the refinement's prior.
void applyCameraConstraints(const calib::CameraCalibrationOptions& camera,
                            calib::JointRefinementOptions& refinement);

/// The images of a dataset, decoded once. board[i] belongs to dataset.captures[i]; laser[i] and
/// laser_clear[i] (the clear image converted with the laser channel) are empty without a laser
/// image.
/// A single-image view (Capture::singleImage: one colour photo with the laser on) is split by
/// colour: board[i] = per pixel the smaller of the two channels the laser does not light (where
/// the line is weakest), laser[i] = the laser's channel, laser_clear[i] = the larger of the other
/// two; single_image[i] is then true.
struct CalibrationImages {
  std::vector<GrayImage> board;
  std::vector<GrayImage> laser;
  std::vector<GrayImage> laser_clear;
  std::vector<bool> single_image;
};

/// Decodes every image of the dataset (in parallel). Throws InputError naming the image and the
/// captures.csv line when one is unreadable or not of the dataset's image size, or when a
/// single-image view's image has no colour (all channels equal).
CalibrationImages loadCalibrationImages(const calib::CalibrationDataset& dataset,
                                        GrayConversion laser_channel);

/// What the stripe of one laser view gave.
struct LaserViewReport {
  int view = 0;
  int stripe_points = 0;  ///< valid stripe points after the profile filter
  int on_board = 0;       ///< of those, on the board (used for the fit)
  int inliers = 0;        ///< of those, inliers of the final plane
  double rms_mm = 0.0;    ///< RMS distance of this view's used points to the final plane
  std::string skipped;    ///< why the view gave no points (empty when it did)
};

/// Whether a stage ran, and if not, why.
struct StageStatus {
  bool ran = false;
  bool ok = false;
  std::string reason;  ///< why it did not run or failed; empty when ok
};

struct CalibrationStageResult {
  calib::SensorModel model;        ///< refined when the refinement converged, else the closed form
  calib::SensorModel closed_form;  ///< the paper's sequential solution
  std::optional<calib::JointRefinementResult> refined;  ///< when the refinement ran
  calib::CalibrationInfo info;
  StageStatus camera_status, hand_eye_status, plane_status;
  calib::CameraCalibrationResult camera;
  /// The AX = XB solve (eye_to_hand: the solve on the inverted poses, T_end_cam = T_base_cam).
  calib::HandEyeResult hand_eye;
  calib::EyeToHandResult eye_to_hand;  ///< eye_to_hand datasets only
  std::optional<calib::PlaneFit> plane;
  std::vector<LaserViewReport> laser_views;
  /// Stripe points used for the fit (camera frame) and, per point, the index of its view in
  /// laser_views.
  std::vector<Eigen::Vector3d> plane_points_cam_mm;
  std::vector<int> plane_point_views;
  /// Per entry of laser_views: the stripe pixels behind its plane points.
  std::vector<std::vector<Eigen::Vector2d>> plane_point_pixels;
  /// Per placement with robot poses and a valid hand-eye: mean T_base_target over its views
  /// (eye_to_hand: T_end_board per board mounting).
  std::vector<std::pair<int, Eigen::Isometry3d>> T_base_target_by_placement;
  std::vector<std::string> warnings;
  /// Steger's smoothing the stripe extraction used (derived or given), px.
  double steger_sigma_px = 0.0;

  bool complete() const { return camera_status.ok && hand_eye_status.ok && plane_status.ok; }
};

/// Progress of the stage: `done` of `total` work units, with a label for the current step.
using StageProgress = std::function<void(const std::string& step, int done, int total)>;

/// Runs every stage the dataset allows. Never throws on weak data: each stage's status says what
/// happened. Precondition: images come from loadCalibrationImages(dataset, ...).
CalibrationStageResult runCalibrationStage(const calib::CalibrationDataset& dataset,
                                           const CalibrationImages& images,
                                           const CalibrationStageOptions& options = {},
                                           const StageProgress& progress = {});

}  // namespace lscan::pipeline
