#pragma once
/// Robot poses inside lscan's directory formats: the format/unit names in YAML, the pose columns
/// of a CSV row, and the text of a pose row. Include ONLY from .cpp files.

#include <yaml-cpp/yaml.h>

#include <array>
#include <string>
#include <vector>

#include "calib/csv_table.hpp"
#include "calib/detail/file_io.hpp"
#include "calib/detail/yaml_fields.hpp"
#include "calib/robot_pose_format.hpp"

namespace lscan::calib::detail {

inline PoseFormat poseFormatFrom(const YAML::Node& node, const std::string& field,
                                 const std::string& file) {
  const std::string name = scalarAs<std::string>(node, field, file, "a pose format name");
  if (const auto format = parsePoseFormat(name)) return *format;
  throw InputError(file, yamlLine(node), field,
                   "unknown pose format '" + name +
                       "' (allowed: axis_angle, euler_zyx_deg, quaternion_wxyz, matrix)");
}

inline LengthUnit lengthUnitFrom(const YAML::Node& node, const std::string& field,
                                 const std::string& file) {
  const std::string name = scalarAs<std::string>(node, field, file, "a length unit");
  if (const auto unit = parseLengthUnit(name)) return *unit;
  throw InputError(file, yamlLine(node), field,
                   "unknown length unit '" + name + "' (allowed: mm, m)");
}

/// The pose in columns [first, first + poseColumns(format).size()) of a row; nullopt when
/// `allow_empty` and every pose field is empty. Throws InputError naming the line and column for
/// a partly empty pose, a bad number or a pose that is not rigid.
inline std::optional<Eigen::Isometry3d> poseFromCsvRow(const CsvTable& table, std::size_t row,
                                                       int first, PoseFormat format,
                                                       LengthUnit unit, bool allow_empty) {
  const int count = static_cast<int>(poseColumns(format).size());
  int empty = 0;
  int first_empty = -1;
  int first_filled = -1;
  for (int i = 0; i < count; ++i) {
    if (table.isEmpty(row, first + i)) {
      ++empty;
      if (first_empty < 0) first_empty = first + i;
    } else if (first_filled < 0) {
      first_filled = first + i;
    }
  }
  if (empty == count && allow_empty) return std::nullopt;
  if (empty > 0) {
    throw table.error(row, first_empty,
                      allow_empty ? "pose partly given: leave all pose columns empty (no pose) or "
                                    "fill them all"
                                  : "empty field, a pose value is required");
  }
  std::array<double, 16> values{};
  for (int i = 0; i < count; ++i)
    values[static_cast<std::size_t>(i)] = table.number(row, first + i);
  const PoseParseResult parsed = poseFromFields(
      std::span<const double>(values.data(), static_cast<std::size_t>(count)), format, unit);
  if (parsed.pose) return parsed.pose;
  if (parsed.error.field >= 0)
    throw table.error(row, first + parsed.error.field, parsed.error.reason);
  std::string columns;
  for (int i = 0; i < count; ++i) {
    columns += (i ? "," : "") + table.header()[static_cast<std::size_t>(first + i)];
  }
  throw InputError(table.file(), table.line(row), "columns " + columns, parsed.error.reason);
}

/// The CSV text of a pose's fields, comma-separated, shortest round-trip form.
inline void appendPoseFields(std::string& out, const Eigen::Isometry3d& T, PoseFormat format,
                             LengthUnit unit) {
  for (double v : fieldsFromPose(T, format, unit)) {
    out += ',';
    out += formatDouble(v);
  }
}

/// "a,b,c" of the pose columns of a format.
inline std::string poseHeader(PoseFormat format) {
  std::string out;
  for (std::string_view c : poseColumns(format)) out += "," + std::string(c);
  return out;
}

}  // namespace lscan::calib::detail
