// `lscan poses convert`: converts robot poses between the documented text formats
// (docs/formats.md, "Robot poses"), from the command line or line by line from stdin.
#include <CLI/CLI.hpp>

#include <charconv>
#include <cmath>
#include <iomanip>
#include <iostream>
#include <sstream>
#include <string>
#include <vector>

#include "apps/cli_common.hpp"
#include "calib/input_error.hpp"
#include "calib/robot_pose_format.hpp"

namespace lscan::apps {
namespace {

struct PosesOptions {
  std::string from = "axis_angle";
  std::string to = "axis_angle";
  std::string from_unit = "mm";
  std::string to_unit = "mm";
  std::vector<std::string> values;
};

PoseFormat formatOrThrow(const std::string& name, const char* option) {
  const auto f = parsePoseFormat(name);
  if (!f) {
    throw CLI::ValidationError(option, "unknown pose format '" + name +
                                           "' (axis_angle, euler_zyx_deg, quaternion_wxyz, matrix)");
  }
  return *f;
}

LengthUnit unitOrThrow(const std::string& name, const char* option) {
  const auto u = parseLengthUnit(name);
  if (!u) throw CLI::ValidationError(option, "unknown unit '" + name + "' (mm or m)");
  return *u;
}

std::vector<std::string> splitFields(const std::string& line) {
  std::vector<std::string> out;
  std::string cur;
  for (const char c : line) {
    if (c == ',' || c == ' ' || c == '\t' || c == ';') {
      if (!cur.empty()) out.push_back(cur);
      cur.clear();
    } else if (c != '\r') {
      cur += c;
    }
  }
  if (!cur.empty()) out.push_back(cur);
  return out;
}

std::string convertOne(const std::vector<std::string>& text, PoseFormat from, LengthUnit from_unit,
                       PoseFormat to, LengthUnit to_unit, const std::string& where, int line) {
  const auto columns = poseColumns(from);
  if (text.size() != columns.size()) {
    throw InputError(where, line, "", "expected " + std::to_string(columns.size()) +
                                          " values for " + std::string(toString(from)) + ", got " +
                                          std::to_string(text.size()));
  }
  std::vector<double> fields(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    const std::string& t = text[i];
    const auto [ptr, ec] = std::from_chars(t.data(), t.data() + t.size(), fields[i]);
    if (ec != std::errc() || ptr != t.data() + t.size()) {
      throw InputError(where, line, std::string(columns[i]), "'" + t + "' is not a number");
    }
  }
  const PoseParseResult parsed = poseFromFields(fields, from, from_unit);
  if (!parsed.pose) {
    const std::string field =
        parsed.error.field >= 0 ? std::string(columns[parsed.error.field]) : std::string();
    throw InputError(where, line, field, parsed.error.reason);
  }
  std::ostringstream out;
  out << std::setprecision(10);
  const std::vector<double> result = fieldsFromPose(*parsed.pose, to, to_unit);
  for (std::size_t i = 0; i < result.size(); ++i) out << (i ? "," : "") << result[i];
  return out.str();
}

}  // namespace

void registerPosesCommand(CLI::App& app) {
  auto opts = std::make_shared<PosesOptions>();
  CLI::App* poses = app.add_subcommand("poses", "Robot pose utilities");
  poses->require_subcommand(1);
  CLI::App* convert = poses->add_subcommand(
      "convert",
      "Convert robot poses between formats. Give one pose as values, or none to read one pose per "
      "line from stdin (comma, space or tab separated). Prints the converted pose(s) as CSV.\n"
      "Example: lscan poses convert --from euler_zyx_deg --to axis_angle 10 20 30 90 0 45");
  convert->add_option("--from", opts->from,
                      "input format: axis_angle (rad), euler_zyx_deg, quaternion_wxyz, matrix")
      ->capture_default_str();
  convert->add_option("--to", opts->to, "output format")->capture_default_str();
  convert->add_option("--from-unit", opts->from_unit, "input translation unit: mm or m")
      ->capture_default_str();
  convert->add_option("--to-unit", opts->to_unit, "output translation unit: mm or m")
      ->capture_default_str();
  convert->add_option("values", opts->values, "pose fields (negative values after --)");
  convert->callback([opts]() {
    const PoseFormat from = formatOrThrow(opts->from, "--from");
    const PoseFormat to = formatOrThrow(opts->to, "--to");
    const LengthUnit from_unit = unitOrThrow(opts->from_unit, "--from-unit");
    const LengthUnit to_unit = unitOrThrow(opts->to_unit, "--to-unit");
    if (!opts->values.empty()) {
      std::cout << convertOne(opts->values, from, from_unit, to, to_unit, "command line", 0) << "\n";
      return;
    }
    std::string line;
    int n = 0;
    while (std::getline(std::cin, line)) {
      ++n;
      const auto text = splitFields(line);
      if (text.empty() || text[0][0] == '#') continue;
      std::cout << convertOne(text, from, from_unit, to, to_unit, "stdin", n) << "\n";
    }
  });
}

}  // namespace lscan::apps
