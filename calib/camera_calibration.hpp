#pragma once
/// Camera calibration (the paper's section III-B): board detection with a canonical feature
/// numbering, then Zhang's method (cv::calibrateCameraExtended).
///
/// Board frame (target): origin at feature 0, x along a row (feature index +1), y along a column
/// (index +cols), z = x cross y. Feature k = r * cols + c sits at (c s, r s, 0) for chessboards and
/// symmetric circle grids, at ((2c + r % 2) s, r s, 0) for asymmetric circle grids (OpenCV's
/// layout; s = BoardSpec::spacing_mm), with 0 <= c < cols, 0 <= r < rows.
///
/// Canonical numbering rule (OpenCV may start a grid at either end), applied per image:
///  1. handedness: among the renumberings that map the board layout onto itself, only those whose
///     z axis points away from the camera, into the board, are kept (in the image, +x then +y turn
///     clockwise, as u then v do). This removes mirrored numberings.
///  2. colour (chessboards): the square spanned by features 0, 1, cols and cols + 1 is dark (light
///     when BoardSpec::inverted). This decides the 180-degree ambiguity when cols + rows is odd
///     (e.g. 11 x 8): such a board is not colour-symmetric under a half turn; on a square board
///     (cols == rows) with an odd number of corners a side it removes the two quarter turns.
///  3. otherwise the board looks the same after a half turn (symmetric circle grids, chessboards
///     with cols + rows even, asymmetric grids with even rows) or, for square grids (cols == rows),
///     after a quarter turn: the image rule picks the numbering whose +x axis points right in the
///     image (+u; +v on a tie) and the detection is flagged ambiguous_180 (and ambiguous_90 when
///     quarter turns remain). calibrateCamera then makes such views consistent within one target
///     placement, starting from its first unambiguous view (else its first view):
///     a. with robot poses, each view's turn is chosen so that its camera motion relative to the
///        reference view rotates by the same angle as the flange does (rotation angles agree in
///        A X = X B); without poses, so that its T_cam_target rotation is closest to the previous
///        view's (any consistent numbering serves a camera-only calibration);
///     b. with three or more robot poses of the placement, then: the closed-form hand-eye
///        (calibrateHandEye) on the current numbering gives X = T_end_cam, and each view takes the
///        turn whose board pose in the base frame, T_base_end X T_cam_target, is closest in
///        rotation to the reference view's; repeated until no view changes (at most 10 rounds).
///        When a view's board pose stays farther from the reference's than half the angle between
///        two candidate numberings (45 deg with quarter turns open, else 90 deg), no consistent
///        numbering exists: the calibration fails naming the views (numbering_inconsistent).
///     The views renumbered are reported (CalibratedView::quarter_turns). A lone image cannot be
///     resolved: only relative consistency is possible.
///
/// ChArUco boards (BoardType::kCharuco, calib/charuco_board.hpp) skip the rule: their features are
/// the identified corners, any subset of the board (a view cut by the image edge), each numbered
/// by its corner id (BoardDetection::feature_ids), which is its canonical index k = r * cols + c;
/// a view counts with at least BoardSpec::min_corners of them.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "calib/calibration_dataset.hpp"
#include "calib/camera_model.hpp"
#include "calib/camera_prior.hpp"
#include "calib/image.hpp"

namespace lscan::calib {

/// Chessboards: cv::findChessboardCornersSB (flags 0: no histogram equalisation, no exhaustive
/// search, no CALIB_CB_ACCURACY upsampling, which costs 7x the time), on a half-resolution copy of
/// large images (4x fewer pixels), then at full resolution if that fails; then, if enabled, the
/// classic detector. Every chessboard detection is refined by cv::cornerSubPix at full resolution.
///
/// cornerSubPix takes finite-difference gradients of bilinearly interpolated samples; on a sharp
/// image (an edge spread under about a pixel) they depend on the corner's sub-pixel phase and bias
/// it by a few hundredths of a pixel (aliasing). Its settings are therefore derived per image from
/// what the image shows, not fixed for one camera:
///  - edge spread: measureChessboardEdgeSigmaPx() on the detected grid (the 1-sigma of the blur
///    across the square edges, optics and pixel together);
///  - pre-smoothing: a Gaussian of sigma sqrt(max(0, B^2 - e^2)), e the measured edge spread and
///    B = subpix_band_limit_sigma_px, so that the image cornerSubPix refines on is band-limited:
///    a Gaussian edge of 1-sigma B keeps exp(-pi^2 B^2 / 2) of its amplitude at the Nyquist
///    frequency (6e-5 at B = 1.4 px), i.e. no aliasing left for the gradients to see. A sharp
///    image gets about 1.3 px, an image blurred by 1.4 px or more none; a symmetric filter does
///    not move the centre of an X-junction;
///  - window: the half window is subpix_window_fraction of the smallest corner spacing in the
///    image (it never reaches the next corner), at least 3 edge-spread sigmas of the smoothed
///    image (it holds the whole gradient of each edge) and at least 3 px, at most
///    subpix_max_half_window_px.
/// With the old fixed 1.5 px pre-smoothing (the twin's blur 0.7 px), 20 twin datasets gave an RMS
/// corner error per axis of 0.020 px unsmoothed, 0.013 px at sigma 1 px, 0.012 px at 1.5 and 2 px;
/// plain full-resolution SB 0.024 px. tests/derived/derived_constants_test.cpp checks the
/// derived settings on three blur levels against the rendered truth.
struct BoardDetectionOptions {
  bool use_sector_based = true;  ///< cv::findChessboardCornersSB first (chessboards)
  bool fallback_classic = true;  ///< then cv::findChessboardCorners + cv::cornerSubPix
  /// SB runs on a half-resolution copy first when the image's smaller side is at least this.
  int sector_based_half_resolution_min_px = 800;
  /// cornerSubPix half window: this fraction of the smallest distance between neighbouring
  /// corners in the image (and at least 3 edge-spread sigmas), clamped to
  /// [3, subpix_max_half_window_px]. A fixed half window when subpix_half_window_px > 0.
  double subpix_window_fraction = 0.3;
  int subpix_max_half_window_px = 21;
  int subpix_half_window_px = 0;
  /// Gaussian pre-smoothing (sigma, px) of the image cornerSubPix refines on: < 0 derived from
  /// the measured edge spread (the rule above), 0 none, > 0 this fixed sigma.
  double subpix_presmooth_sigma_px = -1.0;
  /// B of the rule above: the edge spread (1-sigma, px) at which sampling no longer aliases.
  double subpix_band_limit_sigma_px = 1.4;
};

/// The edge spread of a chessboard image: the 1-sigma (px) of the blur across the square edges
/// between neighbouring corners (`corners_px`: cols x rows inner corners, row-major, approximate
/// positions suffice). Each edge's middle 40 % is sampled across (bilinear, 0.25 px steps, out to
/// 0.3 of the corner spacing each side) and averaged along; the crossing points of 25 % and 75 %
/// of the step between the two plateaus give sigma = (s75 - s25) / 1.349 (a Gaussian edge), less
/// the bilinear sampling's own spread in quadrature (1/6 px^2). Median over the edges; nullopt
/// when no edge gives a clean step (fewer than 4 usable edges, spacing under 8 px).
std::optional<double> measureChessboardEdgeSigmaPx(const ImageView& image,
                                                   const std::vector<Eigen::Vector2d>& corners_px,
                                                   int cols, int rows);

/// The pre-smoothing sigma (px) the rule above gives for a measured edge spread.
double subpixPresmoothSigmaPx(double edge_sigma_px, const BoardDetectionOptions& options = {});

/// Why a view could not be used, by kind (the reason text says more).
enum class ViewProblem {
  kNone,
  kNotFound,    ///< the detector did not find the board
  kWrongCount,  ///< features found, but not cols x rows of them
  kAmbiguous,   ///< no numbering of the features satisfies the canonical rule
  kDegenerate,  ///< the features do not span the image plane (board edge-on, coincident points)
  kImageSize,   ///< the image's size differs from the others'
};

/// "not found", "wrong count", "ambiguous", "degenerate", "image size" ("" for kNone).
const char* viewProblemName(ViewProblem problem);

struct BoardDetection {
  bool found = false;
  ViewProblem problem = ViewProblem::kNone;  ///< kNone when found
  std::string reason;  ///< "KIND: detail" (KIND = viewProblemName) when not found; else empty
  std::vector<Eigen::Vector2d> features_px;  ///< canonical order, index r * cols + c
  bool ambiguous_180 = false;                ///< rule 3 decided (see the header comment)
  bool ambiguous_90 = false;                 ///< ... among quarter turns too (square grids)
  /// ChArUco boards: the canonical index (the corner id) of each entry of features_px, ascending;
  /// a view may hold any subset of the corners. Empty for the other boards: all cols x rows.
  std::vector<int> feature_ids;
  /// Chessboards: the measured edge spread (1-sigma, px; 0 when it could not be measured) and
  /// the pre-smoothing sigma and half window cornerSubPix used (BoardDetectionOptions).
  double edge_sigma_px = 0.0;
  double presmooth_sigma_px = 0.0;
  int subpix_half_window_px = 0;
};

/// Board-frame coordinates (mm, z = 0) of the features in canonical order.
std::vector<Eigen::Vector3d> boardPointsTargetMm(const BoardSpec& board);

/// Finds the board and numbers its features canonically.
BoardDetection detectBoard(const ImageView& image, const BoardSpec& board,
                           const BoardDetectionOptions& options = {});

/// Zhang's method settings (OpenCV calibrateCamera flags as named fields).
struct CameraCalibrationOptions {
  DistortionModel distortion_model = DistortionModel::kRadialTangential5;
  bool fix_aspect_ratio = false;     ///< CALIB_FIX_ASPECT_RATIO (fx / fy = 1)
  bool zero_tangential = false;      ///< CALIB_ZERO_TANGENT_DIST (p1 = p2 = 0)
  /// CALIB_FIX_K3 (k3 = 0). On by default: with a 12 mm lens k3 is barely observable (over 20
  /// twin datasets a free k3 ranged from -1.8 to +1.9 around the true 0, i.e. up to 1.3 px of
  /// extrapolated distortion in the image corners) while the median fx, fy, cx, cy, plane and
  /// hand-eye errors were the same within 5 % either way (bench/calibration_accuracy.sh).
  bool fix_k3 = true;
  bool fix_principal_point = false;  ///< CALIB_FIX_PRINCIPAL_POINT (at the image centre)
  /// Distortion coefficients held fixed, OpenCV order k1 k2 p1 p2 k3 k4 k5 k6 (CALIB_FIX_K1..K6;
  /// p1 and p2 only together, CALIB_FIX_TANGENT_DIST), in addition to fix_k3: at 0, or at the
  /// prior's values when `prior` is given.
  std::array<bool, 8> fix_distortion{};
  /// Known intrinsics: Zhang's method does not run; every view's T_cam_target comes from
  /// cv::solvePnP (IPPE, then Levenberg-Marquardt) with this camera, which must have the images'
  /// size.
  std::optional<CameraModel> fixed_camera;
  /// Prior intrinsics: Zhang's method starts from them (CALIB_USE_INTRINSIC_GUESS; fixed terms
  /// keep their values), then each parameter with a sigma in both is the inverse-variance mean of
  /// Zhang's estimate and the prior (a per-parameter combination: correlations are ignored here;
  /// the joint refinement applies the prior exactly, as residuals), and the views' poses are
  /// re-solved with the combined intrinsics.
  std::optional<CameraPrior> prior;
  int max_iterations = 100;
  int min_views = 3;  ///< fewer detected views -> valid = false
  BoardDetectionOptions detection;
};

/// One board image (no laser) with what is known about it.
struct CalibrationImage {
  ImageView image;
  int view = 0;                                 ///< the caller's view id (reported back)
  int target = 0;                               ///< target placement id
  std::optional<Eigen::Isometry3d> T_base_end;  ///< robot pose, when known (mm)
};

/// The same, already detected (calibrateCameraFromDetections skips detection).
struct ViewFeatures {
  int view = 0;
  int target = 0;
  std::optional<Eigen::Isometry3d> T_base_end;
  std::vector<Eigen::Vector2d> features_px;  ///< canonical order
  bool ambiguous_180 = false;
  bool ambiguous_90 = false;  ///< numbered up to a quarter turn (square grids)
  std::vector<int> feature_ids;  ///< as BoardDetection::feature_ids (empty: all, in order)
};

struct CalibratedView {
  int view = 0;
  int target = 0;
  Eigen::Isometry3d T_cam_target = Eigen::Isometry3d::Identity();  ///< mm
  double rms_px = 0.0;                       ///< RMS reprojection error of this view
  bool half_turned = false;                  ///< renumbered by a half turn (rule 3)
  int quarter_turns = 0;  ///< renumbered by this many quarter turns (rule 3; 2 = half_turned)
  std::vector<Eigen::Vector2d> features_px;  ///< canonical order (after any renumbering)
  std::vector<int> feature_ids;  ///< as BoardDetection::feature_ids (empty: all, in order)
};

struct SkippedView {
  int view = 0;
  std::string reason;  ///< "KIND: detail", KIND = viewProblemName(problem)
  ViewProblem problem = ViewProblem::kNotFound;
};

/// One line per skipped view, "  view V: REASON" (or "  view V (LABEL): REASON" when `label`
/// gives one), joined by "\n".
std::string listSkippedViews(std::span<const SkippedView> skipped,
                             const std::function<std::string(int view)>& label = {});

/// Whether features in canonical order are degenerate for calibration; the reason when they are:
/// a non-finite coordinate, two features closer than half a pixel, or a board whose image spans
/// less than a pixel across one of its axes (seen edge-on). For ChArUco boards any number of
/// features (a partial view) is checked; for the others only a whole board.
std::optional<std::string> degenerateFeatures(const std::vector<Eigen::Vector2d>& features_px,
                                              const BoardSpec& board);

struct CameraCalibrationResult {
  bool valid = false;
  std::string reason;                 ///< why not valid; empty when valid
  bool too_few_views = false;         ///< not valid because too few views were usable
  int usable_views = 0;               ///< when too_few_views: how many were usable
  int views_needed = 0;               ///< when too_few_views: how many are needed
  bool intrinsics_fixed = false;      ///< the camera is options.fixed_camera (no Zhang)
  bool numbering_inconsistent = false;  ///< no consistent numbering of a placement (the reason)
  CameraModel camera;                 ///< skew = 0 (OpenCV does not estimate it)
  std::vector<CalibratedView> views;  ///< the views used, in input order
  std::vector<SkippedView> skipped;   ///< the views not used, with reasons
  double rms_px = 0.0;                ///< overall RMS reprojection error
  /// 1-sigma of fx, fy, cx, cy (px) and of the distortion coefficients (OpenCV order).
  double fx_sigma_px = 0.0, fy_sigma_px = 0.0, cx_sigma_px = 0.0, cy_sigma_px = 0.0;
  std::array<double, 8> distortion_sigma{};
};

/// "only U of N views usable (need M):" then listSkippedViews(result.skipped, label).
std::string tooFewViewsReason(const CameraCalibrationResult& result, int total_views,
                              const std::function<std::string(int view)>& label = {});

/// Detects the board in every image (views where it is not found are skipped and reported), then
/// calibrates. All images must have the same size.
CameraCalibrationResult calibrateCamera(std::span<const CalibrationImage> images,
                                        const BoardSpec& board,
                                        const CameraCalibrationOptions& options = {});

/// Zhang's method on detected features (image size in pixels).
CameraCalibrationResult calibrateCameraFromDetections(std::span<const ViewFeatures> views,
                                                      const BoardSpec& board, int width, int height,
                                                      const CameraCalibrationOptions& options = {});

}  // namespace lscan::calib
