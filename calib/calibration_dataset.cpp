#include "calib/calibration_dataset.hpp"

#include "calib/charuco_board.hpp"

#include <algorithm>
#include <array>
#include <climits>
#include <map>
#include <string>
#include <string_view>
#include <system_error>

#include "calib/csv_table.hpp"
#include "calib/detail/file_io.hpp"
#include "calib/detail/pose_io.hpp"
#include "calib/detail/yaml_fields.hpp"
#include "calib/input_error.hpp"

namespace lscan::calib {
namespace {

constexpr int kDatasetFormatVersion = 1;
constexpr std::array<std::string_view, 9> kDatasetKeys{
    "format_version", "board",        "robot_pose_format",    "robot_pose_unit",
    "image_width",    "image_height", "laser_in_board_image", "laser_colour",
    "mount"};
constexpr std::array<std::string_view, 3> kChessboardKeys{"type", "inner_corners", "square_mm"};
constexpr std::array<std::string_view, 4> kCircleKeys{"type", "grid", "pitch_mm", "inverted"};
constexpr std::array<std::string_view, 6> kCharucoKeys{"type",      "squares",    "square_mm",
                                                       "marker_mm", "dictionary", "min_corners"};
constexpr std::array<std::string_view, 4> kCaptureColumns{"view", "board_image", "laser_image",
                                                          "target"};

const char* laserColourName(LaserColour colour) {
  switch (colour) {
    case LaserColour::kRed:
      return "red";
    case LaserColour::kGreen:
      return "green";
    case LaserColour::kBlue:
      return "blue";
  }
  return "red";
}

std::string_view boardTypeName(BoardType type) {
  switch (type) {
    case BoardType::kChessboard:
      return "chessboard";
    case BoardType::kCircles:
      return "circles";
    case BoardType::kAsymmetricCircles:
      return "asymmetric_circles";
    case BoardType::kCharuco:
      return "charuco";
  }
  return "?";
}

/// [cols, rows], each >= 2.
void readGridSize(const YAML::Node& node, const std::string& field, const std::string& file,
                  int& cols, int& rows) {
  if (!node.IsSequence() || node.size() != 2) {
    throw InputError(file, detail::yamlLine(node), field, "expected [cols, rows]");
  }
  cols = detail::positiveInt(node[0], field, file);
  rows = detail::positiveInt(node[1], field, file);
  if (cols < 2 || rows < 2) {
    throw InputError(file, detail::yamlLine(node), field, "cols and rows must be at least 2");
  }
}

double positiveLength(const YAML::Node& board, const char* key, const std::string& file) {
  const std::string field = std::string("board.") + key;
  const YAML::Node node = detail::requireKey(board, key, file, "board.");
  const double value = detail::finiteNumber(node, field, file);
  if (!(value > 0.0)) throw InputError(file, detail::yamlLine(node), field, "must be positive");
  return value;
}

BoardSpec readBoard(const YAML::Node& node, const std::string& file) {
  if (!node.IsMap()) throw InputError(file, detail::yamlLine(node), "board", "expected a map");
  const YAML::Node type_node = detail::requireKey(node, "type", file, "board.");
  const std::string type = detail::scalarAs<std::string>(type_node, "board.type", file, "a name");
  BoardSpec board;
  if (type == "chessboard") {
    board.type = BoardType::kChessboard;
    detail::checkKeys(node, kChessboardKeys, file, "board.");
    readGridSize(detail::requireKey(node, "inner_corners", file, "board."), "board.inner_corners",
                 file, board.cols, board.rows);
    board.spacing_mm = positiveLength(node, "square_mm", file);
    board.inverted = false;
  } else if (type == "circles" || type == "asymmetric_circles") {
    board.type = type == "circles" ? BoardType::kCircles : BoardType::kAsymmetricCircles;
    detail::checkKeys(node, kCircleKeys, file, "board.");
    readGridSize(detail::requireKey(node, "grid", file, "board."), "board.grid", file, board.cols,
                 board.rows);
    board.spacing_mm = positiveLength(node, "pitch_mm", file);
    const YAML::Node inverted = node["inverted"];
    board.inverted = inverted.IsDefined() && !inverted.IsNull() &&
                     detail::scalarAs<bool>(inverted, "board.inverted", file, "true or false");
  } else if (type == "charuco") {
    board.type = BoardType::kCharuco;
    detail::checkKeys(node, kCharucoKeys, file, "board.");
    const YAML::Node squares = detail::requireKey(node, "squares", file, "board.");
    int squares_cols = 0, squares_rows = 0;
    readGridSize(squares, "board.squares", file, squares_cols, squares_rows);
    if (squares_cols < 3 || squares_rows < 3) {
      throw InputError(file, detail::yamlLine(squares), "board.squares",
                       "a ChArUco board needs at least 3 x 3 squares (2 x 2 inner corners)");
    }
    board.cols = squares_cols - 1;
    board.rows = squares_rows - 1;
    board.spacing_mm = positiveLength(node, "square_mm", file);
    board.marker_mm = positiveLength(node, "marker_mm", file);
    if (!(board.marker_mm < board.spacing_mm)) {
      throw InputError(file, detail::yamlLine(node["marker_mm"]), "board.marker_mm",
                       "must be smaller than square_mm (a marker sits inside a white square)");
    }
    const YAML::Node dict = detail::requireKey(node, "dictionary", file, "board.");
    board.dictionary = detail::scalarAs<std::string>(dict, "board.dictionary", file, "a name");
    const std::optional<int> size = arucoDictionarySize(board.dictionary);
    if (!size) {
      std::string names;
      for (std::string_view n : arucoDictionaryNames()) {
        names += (names.empty() ? "" : ", ") + std::string(n);
      }
      throw InputError(file, detail::yamlLine(dict), "board.dictionary",
                       "unknown ArUco dictionary '" + board.dictionary + "' (allowed: " + names +
                           ")");
    }
    const int markers = (squares_cols * squares_rows) / 2;
    if (markers > *size) {
      throw InputError(file, detail::yamlLine(dict), "board.dictionary",
                       board.dictionary + " holds " + std::to_string(*size) +
                           " markers, a board of " + std::to_string(squares_cols) + " x " +
                           std::to_string(squares_rows) + " squares needs " +
                           std::to_string(markers));
    }
    if (const YAML::Node mc = node["min_corners"]; mc.IsDefined() && !mc.IsNull()) {
      board.min_corners = detail::positiveInt(mc, "board.min_corners", file);
      const int corners = board.cols * board.rows;
      if (board.min_corners < 4 || board.min_corners > corners) {
        throw InputError(file, detail::yamlLine(mc), "board.min_corners",
                         "must be between 4 (a view's board pose needs 4 points) and the "
                         "board's " + std::to_string(corners) + " inner corners");
      }
    } else {
      board.min_corners = std::min(6, board.cols * board.rows);
    }
  } else {
    throw InputError(file, detail::yamlLine(type_node), "board.type",
                     "unknown board type '" + type +
                         "' (allowed: chessboard, circles, asymmetric_circles, charuco)");
  }
  return board;
}

void readDatasetYaml(const std::filesystem::path& path, CalibrationDataset& dataset,
                     bool& unit_given) {
  const std::string file = path.string();
  const YAML::Node root =
      detail::loadYamlMap(path, " (a calibration dataset directory holds dataset.yaml)");
  detail::checkKeys(root, kDatasetKeys, file, "");
  const YAML::Node version = detail::requireKey(root, "format_version", file, "");
  dataset.format_version = detail::scalarAs<int>(version, "format_version", file, "an integer");
  if (dataset.format_version != kDatasetFormatVersion) {
    throw InputError(file, detail::yamlLine(version), "format_version",
                     "unsupported format_version " + std::to_string(dataset.format_version) +
                         " (this lscan reads version 1)");
  }
  dataset.board = readBoard(detail::requireKey(root, "board", file, ""), file);
  // The pose keys: both absent for a camera-only dataset (no pose columns); the unit may be left
  // out while no row gives a pose (checked when captures.csv is read).
  const YAML::Node format = root["robot_pose_format"];
  const YAML::Node unit = root["robot_pose_unit"];
  const bool has_format = format.IsDefined() && !format.IsNull();
  const bool has_unit = unit.IsDefined() && !unit.IsNull();
  dataset.has_pose_columns = has_format;
  if (has_format) {
    dataset.robot_pose_format = detail::poseFormatFrom(format, "robot_pose_format", file);
  } else if (has_unit) {
    throw InputError(file, detail::yamlLine(unit), "robot_pose_unit",
                     "given without robot_pose_format (name both, or neither for a dataset "
                     "without robot poses)");
  }
  if (has_unit) {
    dataset.robot_pose_unit = detail::lengthUnitFrom(unit, "robot_pose_unit", file);
  }
  unit_given = has_unit;
  if (const YAML::Node single = root["laser_in_board_image"];
      single.IsDefined() && !single.IsNull()) {
    dataset.laser_in_board_image =
        detail::scalarAs<bool>(single, "laser_in_board_image", file, "true or false");
  }
  if (const YAML::Node colour = root["laser_colour"]; colour.IsDefined() && !colour.IsNull()) {
    const std::string name =
        detail::scalarAs<std::string>(colour, "laser_colour", file, "a colour name");
    if (name == "red") {
      dataset.laser_colour = LaserColour::kRed;
    } else if (name == "green") {
      dataset.laser_colour = LaserColour::kGreen;
    } else if (name == "blue") {
      dataset.laser_colour = LaserColour::kBlue;
    } else if (name == "white") {
      throw InputError(file, detail::yamlLine(colour), "laser_colour",
                       "a white line cannot be told from the board by its colour: take a "
                       "laser image and a clear image per view instead");
    } else {
      throw InputError(file, detail::yamlLine(colour), "laser_colour",
                       "unknown colour '" + name + "' (allowed: red, green, blue)");
    }
  }
  if (const YAML::Node mount = root["mount"]; mount.IsDefined() && !mount.IsNull()) {
    const std::string name = detail::scalarAs<std::string>(mount, "mount", file, "a mount name");
    if (name == "eye_in_hand") {
      dataset.mount = Mount::kEyeInHand;
    } else if (name == "eye_to_hand") {
      dataset.mount = Mount::kEyeToHand;
    } else {
      throw InputError(file, detail::yamlLine(mount), "mount",
                       "unknown mount '" + name + "' (allowed: eye_in_hand, eye_to_hand)");
    }
  }
  dataset.image_width =
      detail::positiveInt(detail::requireKey(root, "image_width", file, ""), "image_width", file);
  dataset.image_height =
      detail::positiveInt(detail::requireKey(root, "image_height", file, ""), "image_height", file);
}

std::vector<std::string> captureHeader(const CalibrationDataset& dataset) {
  std::vector<std::string> columns(kCaptureColumns.begin(), kCaptureColumns.end());
  if (!dataset.has_pose_columns) return columns;
  for (std::string_view c : poseColumns(dataset.robot_pose_format)) columns.emplace_back(c);
  return columns;
}

int nonNegativeInt(const CsvTable& table, std::size_t row, int column) {
  const std::int64_t value = table.integer(row, column);
  if (value < 0 || value > INT_MAX) {
    throw table.error(row, column, "must be an integer in [0, " + std::to_string(INT_MAX) + "]");
  }
  return static_cast<int>(value);
}

std::filesystem::path existingImage(const CsvTable& table, std::size_t row, int column,
                                    const std::filesystem::path& directory) {
  const std::filesystem::path relative{std::string(table.field(row, column))};
  std::error_code ec;
  if (!std::filesystem::is_regular_file(directory / relative, ec)) {
    throw table.error(row, column,
                      "image '" + relative.string() + "' not found (looked for " +
                          (directory / relative).string() + ")");
  }
  return relative;
}

void checkWritablePath(const std::filesystem::path& p, const std::string& file, const char* field) {
  const std::string s = p.generic_string();
  if (s.find_first_of(",\n\r") != std::string::npos || s != std::string(s.c_str())) {
    throw InputError(file, 0, field, "path '" + s + "' contains a comma or line break");
  }
}

}  // namespace

CalibrationDataset readCalibrationDataset(const std::filesystem::path& directory) {
  CalibrationDataset dataset;
  dataset.directory = directory;
  bool unit_given = false;
  readDatasetYaml(directory / "dataset.yaml", dataset, unit_given);

  const CsvTable table = CsvTable::read(directory / "captures.csv");
  table.requireHeader(captureHeader(dataset));
  std::map<int, int> line_of_view;
  for (std::size_t row = 0; row < table.rowCount(); ++row) {
    Capture capture;
    capture.csv_line = table.line(row);
    capture.view = nonNegativeInt(table, row, 0);
    if (const auto [it, inserted] = line_of_view.emplace(capture.view, capture.csv_line);
        !inserted) {
      throw table.error(row, 0,
                        "duplicate view id " + std::to_string(capture.view) +
                            " (first given on line " + std::to_string(it->second) + ")");
    }
    if (table.isEmpty(row, 1)) throw table.error(row, 1, "empty field, a board image is required");
    capture.board_image = existingImage(table, row, 1, directory);
    if (!table.isEmpty(row, 2)) capture.laser_image = existingImage(table, row, 2, directory);
    if (dataset.laser_in_board_image) {
      if (!capture.laser_image.empty() && capture.laser_image != capture.board_image) {
        throw table.error(row, 2,
                          "dataset.yaml says laser_in_board_image: true, so laser_image must be "
                          "empty or the board image");
      }
      capture.laser_image = capture.board_image;
    }
    capture.target = nonNegativeInt(table, row, 3);
    if (dataset.has_pose_columns) {
      capture.T_base_end = detail::poseFromCsvRow(table, row, 4, dataset.robot_pose_format,
                                                  dataset.robot_pose_unit, /*allow_empty=*/true);
      if (capture.T_base_end && !unit_given) {
        throw InputError((directory / "dataset.yaml").string(), 0, "robot_pose_unit",
                         "missing: captures.csv line " + std::to_string(capture.csv_line) +
                             " gives a robot pose, so its length unit (mm or m) must be named");
      }
    }
    dataset.captures.push_back(std::move(capture));
  }
  return dataset;
}

void writeCalibrationDataset(const CalibrationDataset& dataset) {
  const std::filesystem::path& dir = dataset.directory;
  std::error_code ec;
  std::filesystem::create_directories(dir, ec);
  if (ec) throw InputError(dir.string(), 0, "", "cannot create the directory: " + ec.message());

  const BoardSpec& b = dataset.board;
  std::string yaml = "# lscan calibration dataset (docs/formats.md, \"Calibration dataset\")\n";
  yaml += "format_version: " + std::to_string(kDatasetFormatVersion) + "\n";
  yaml += "board:\n  type: " + std::string(boardTypeName(b.type)) + "\n";
  const std::string size = "[" + std::to_string(b.cols) + ", " + std::to_string(b.rows) + "]";
  if (b.type == BoardType::kChessboard) {
    yaml +=
        "  inner_corners: " + size + "\n  square_mm: " + detail::formatDouble(b.spacing_mm) + "\n";
  } else if (b.type == BoardType::kCharuco) {
    yaml += "  squares: [" + std::to_string(b.cols + 1) + ", " + std::to_string(b.rows + 1) +
            "]\n  square_mm: " + detail::formatDouble(b.spacing_mm) +
            "\n  marker_mm: " + detail::formatDouble(b.marker_mm) + "\n  dictionary: " +
            b.dictionary + "\n  min_corners: " + std::to_string(b.min_corners) + "\n";
  } else {
    yaml += "  grid: " + size + "\n  pitch_mm: " + detail::formatDouble(b.spacing_mm) + "\n";
    yaml += std::string("  inverted: ") + (b.inverted ? "true" : "false") + "\n";
  }
  if (dataset.has_pose_columns) {
    yaml += "robot_pose_format: " + std::string(toString(dataset.robot_pose_format)) + "\n";
    yaml += "robot_pose_unit: " + std::string(toString(dataset.robot_pose_unit)) + "\n";
  }
  const bool single = dataset.laser_in_board_image ||
                      std::any_of(dataset.captures.begin(), dataset.captures.end(),
                                  [](const Capture& c) { return c.singleImage(); });
  if (dataset.laser_in_board_image) yaml += "laser_in_board_image: true\n";
  if (dataset.mount != Mount::kEyeInHand) {
    yaml += "mount: " + std::string(mountName(dataset.mount)) + "\n";
  }
  if (single) yaml += "laser_colour: " + std::string(laserColourName(dataset.laser_colour)) + "\n";
  yaml += "image_width: " + std::to_string(dataset.image_width) + "\n";
  yaml += "image_height: " + std::to_string(dataset.image_height) + "\n";

  const std::string csv_file = (dir / "captures.csv").string();
  std::string csv = "view,board_image,laser_image,target" +
                    (dataset.has_pose_columns ? detail::poseHeader(dataset.robot_pose_format)
                                              : std::string()) +
                    "\n";
  const std::size_t pose_columns =
      dataset.has_pose_columns ? poseColumns(dataset.robot_pose_format).size() : 0;
  std::map<int, int> seen_views;
  for (const Capture& c : dataset.captures) {
    if (c.board_image.empty())
      throw InputError(csv_file, 0, "board_image", "a capture has no board image");
    if (!seen_views.emplace(c.view, 0).second) {
      throw InputError(csv_file, 0, "view", "duplicate view id " + std::to_string(c.view));
    }
    checkWritablePath(c.board_image, csv_file, "board_image");
    checkWritablePath(c.laser_image, csv_file, "laser_image");
    csv += std::to_string(c.view) + "," + c.board_image.generic_string() + "," +
           (dataset.laser_in_board_image ? std::string() : c.laser_image.generic_string()) +
           "," + std::to_string(c.target);
    if (c.T_base_end && !dataset.has_pose_columns) {
      throw InputError(csv_file, 0, "view " + std::to_string(c.view),
                       "a capture has a robot pose but the dataset has no pose columns");
    }
    if (c.T_base_end) {
      detail::appendPoseFields(csv, *c.T_base_end, dataset.robot_pose_format,
                               dataset.robot_pose_unit);
    } else {
      csv.append(pose_columns, ',');
    }
    csv += "\n";
  }
  detail::writeFileAtomically(dir / "dataset.yaml", yaml);
  detail::writeFileAtomically(dir / "captures.csv", csv);
}

}  // namespace lscan::calib
