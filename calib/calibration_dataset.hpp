#pragma once
/// The calibration dataset directory (docs/formats.md, "Calibration dataset"):
///   dataset.yaml   format_version, board, robot_pose_format, robot_pose_unit, image size, mount
///                  (the pose keys only when captures.csv has pose columns)
///   captures.csv   view,board_image,laser_image,target[,<pose columns of the pose format>]
/// One row per view: one robot pose with one placement of the target. Paths relative to the
/// directory; the laser image may be empty; the pose columns are all empty when the pose is unknown.

#include <filesystem>
#include <optional>
#include <string>
#include <vector>

#include <Eigen/Geometry>

#include "calib/robot_pose_format.hpp"
#include "calib/sensor_model.hpp"

namespace lscan::calib {

enum class BoardType { kChessboard, kCircles, kAsymmetricCircles, kCharuco };

struct BoardSpec {
  BoardType type = BoardType::kChessboard;
  int cols = 11;             ///< inner corners (chessboard, ChArUco) or circles (grids) along a row
  int rows = 8;              ///< inner corners or circles along a column
  double spacing_mm = 10.0;  ///< square_mm (chessboard, ChArUco) or pitch_mm (circle grids)
  bool inverted = false;     ///< white features on black
  /// ChArUco only (calib/charuco_board.hpp): dataset.yaml `squares: [cols + 1, rows + 1]`.
  double marker_mm = 0.0;    ///< side of a marker (< spacing_mm)
  std::string dictionary;    ///< OpenCV's predefined dictionary name, e.g. "DICT_5X5_100"
  /// A view counts when at least this many corners are identified (`min_corners`, >= 4).
  int min_corners = 6;
};

/// The colour of a laser line seen in a colour board image (single-image stripes).
enum class LaserColour { kRed, kGreen, kBlue };

struct Capture {
  int view = 0;                         ///< the view's id (captures.csv "view")
  std::filesystem::path board_image;    ///< relative to the dataset directory
  std::filesystem::path laser_image;    ///< empty when the view has no laser image
  int target = 0;                       ///< target placement id
  std::optional<Eigen::Isometry3d> T_base_end;  ///< mm; empty when the row gives no pose
  int csv_line = 0;                     ///< 1-based line in captures.csv (0 when built in code)

  /// The laser line is in the board image itself (one colour photo: laser on, board visible):
  /// laser_image is the board image.
  bool singleImage() const { return !laser_image.empty() && laser_image == board_image; }
};

struct CalibrationDataset {
  std::filesystem::path directory;
  int format_version = 1;
  BoardSpec board;
  /// False for a camera-only dataset: dataset.yaml names no robot_pose_format and captures.csv
  /// has no pose columns (then no capture has a pose and the two fields below are unused).
  bool has_pose_columns = true;
  PoseFormat robot_pose_format = PoseFormat::kAxisAngle;
  LengthUnit robot_pose_unit = LengthUnit::kMillimetre;
  int image_width = 0;
  int image_height = 0;
  /// Every board image holds the laser line (dataset.yaml `laser_in_board_image: true`): the
  /// reader then sets each capture's laser_image to its board_image.
  bool laser_in_board_image = false;
  /// `laser_colour`: the line's colour in single-image views (default red).
  LaserColour laser_colour = LaserColour::kRed;
  /// `mount`: eye_in_hand (default; the camera on the flange, the board fixed: T_end_cam) or
  /// eye_to_hand (the camera fixed, the board on the flange: T_base_cam and T_end_board; the
  /// `target` column then names the board's mounting on the flange).
  Mount mount = Mount::kEyeInHand;
  std::vector<Capture> captures;
};

/// Reads and validates dataset.yaml and captures.csv (every referenced image must exist; pixels
/// are not decoded here). Throws InputError naming file, line and field.
CalibrationDataset readCalibrationDataset(const std::filesystem::path& directory);

/// Writes dataset.yaml and captures.csv into dataset.directory (created if needed); the images
/// are the caller's. Poses are written in the dataset's pose format and unit.
void writeCalibrationDataset(const CalibrationDataset& dataset);

}  // namespace lscan::calib
