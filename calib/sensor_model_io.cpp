#include "calib/sensor_model_io.hpp"

#include <algorithm>
#include <cctype>
#include <charconv>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>
#include <string>
#include <string_view>
#include <system_error>

#include "calib/detail/file_io.hpp"
#include "calib/detail/sensor_model_nodes.hpp"
#include "calib/input_error.hpp"
#include "lscan/version.hpp"

namespace lscan::calib {
namespace {

constexpr int kSensorModelFormatVersion = 1;

/// 1-based line of a top-level key ("key:" at column 0), 0 when not found. FileStorage keeps no
/// line numbers, so errors about a key point at the line where the key starts.
int lineOfTopLevelKey(std::string_view text, std::string_view key) {
  if (key.empty()) return 0;
  int line = 1;
  std::size_t pos = 0;
  while (pos < text.size()) {
    const std::size_t end = std::min(text.find('\n', pos), text.size());
    const std::string_view l = text.substr(pos, end - pos);
    if (l.size() > key.size() && l.substr(0, key.size()) == key &&
        (l[key.size()] == ':' || l[key.size()] == ' ')) {
      return line;
    }
    ++line;
    pos = end + 1;
  }
  return 0;
}

struct ParseError {
  int line = 0;
  std::string what;
};

/// OpenCV 4.6 reports YAML parse errors as "(LINE): reason" in cv::Exception::func (err and func
/// are swapped); take the line and reason from whichever field holds them. `added_lines` is the
/// number of lines prepended to the text before parsing.
ParseError parseErrorOf(const cv::Exception& e, int added_lines) {
  for (const std::string& s : {e.func, e.err}) {
    if (s.size() < 4 || s[0] != '(') continue;
    const std::size_t close = s.find("): ");
    if (close == std::string::npos) continue;
    int line = 0;
    const auto res = std::from_chars(s.data() + 1, s.data() + close, line);
    if (res.ec != std::errc() || res.ptr != s.data() + close) continue;
    return {std::max(0, line - added_lines), s.substr(close + 3)};
  }
  return {0, e.err};
}

/// FileStorage accepts key names of letters, digits, '_' and '-', starting with a letter or '_'.
bool isValidKey(std::string_view name) {
  if (name.empty() || !(std::isalpha(static_cast<unsigned char>(name[0])) || name[0] == '_')) {
    return false;
  }
  for (char c : name) {
    if (!std::isalnum(static_cast<unsigned char>(c)) && c != '_' && c != '-') return false;
  }
  return true;
}

void writeNamedValues(cv::FileStorage& fs, const char* key,
                      const std::map<std::string, double>& values, const std::string& file) {
  if (values.empty()) return;
  fs << key << "{";
  for (const auto& [name, value] : values) {
    if (!isValidKey(name)) {
      throw InputError(file, 0, key,
                       "name '" + name + "' is not a valid key (letters, digits, '_', '-')");
    }
    fs << name << value;
  }
  fs << "}";
}

std::map<std::string, double> readNamedValues(const cv::FileNode& root, const char* key,
                                              const std::string& file) {
  std::map<std::string, double> out;
  const cv::FileNode node = root[key];
  if (node.empty() || node.isNone()) return out;
  if (!node.isMap()) throw InputError(file, 0, key, "expected a map of name: number");
  for (const cv::FileNode value : node) {
    if (!value.isReal() && !value.isInt()) {
      throw InputError(file, 0, key, "entry '" + value.name() + "' is not a number");
    }
    out[value.name()] = static_cast<double>(value);
  }
  return out;
}

std::string readOptionalString(const cv::FileNode& root, const char* key, const std::string& file) {
  const cv::FileNode node = root[key];
  if (node.empty() || node.isNone()) return {};
  if (!node.isString()) throw InputError(file, 0, key, "expected a string");
  return static_cast<std::string>(node);
}

}  // namespace

void writeSensorModel(const std::filesystem::path& path, const SensorModel& model,
                      const CalibrationInfo& info) {
  const std::string file = path.string();
  std::string text;
  try {
    cv::FileStorage fs(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    fs << "format_version" << kSensorModelFormatVersion;
    if (!info.date_utc.empty()) fs << "calibration_date" << info.date_utc;
    fs << "lscan_version"
       << (info.lscan_version.empty() ? std::string(kVersion) : info.lscan_version);
    if (!info.source.empty()) fs << "source" << info.source;
    writeSensorModelNodes(fs, model);
    writeNamedValues(fs, "residuals", info.residuals, file);
    writeNamedValues(fs, "sigmas", info.sigmas, file);
    if (!info.warnings.empty()) {
      fs << "warnings"
         << "[";
      for (const std::string& w : info.warnings) fs << w;
      fs << "]";
    }
    text = fs.releaseAndGetString();
    // Refuse to write what the reader would reject (a non-finite value, a non-rigid T_end_cam).
    const cv::FileStorage check(text, cv::FileStorage::READ | cv::FileStorage::MEMORY);
    try {
      readSensorModelNodes(check.root(), file,
                           SensorModelRequirement{model.has_laser_plane, model.has_hand_eye, true});
    } catch (const InputError& e) {
      throw InputError(file, 0, e.field(), "refusing to write an invalid model: " + e.reason());
    }
  } catch (const cv::Exception& e) {
    throw InputError(file, 0, "", "cannot format the sensor model: " + std::string(e.err));
  }
  detail::writeFileAtomically(path, text);
}

LoadedSensorModel readSensorModel(const std::filesystem::path& path,
                                  const SensorModelRequirement& require) {
  const std::string file = path.string();
  std::string text = detail::readWholeFile(path);
  // FileStorage recognises YAML in memory by its "%YAML" directive; files written by hand or by
  // other YAML tools may lack it.
  const bool has_directive = text.rfind("%YAML", 0) == 0;
  const std::string storage_text = has_directive ? text : "%YAML:1.0\n" + text;
  cv::FileStorage fs;
  try {
    fs.open(storage_text,
            cv::FileStorage::READ | cv::FileStorage::MEMORY | cv::FileStorage::FORMAT_YAML);
  } catch (const cv::Exception& e) {
    const ParseError p = parseErrorOf(e, has_directive ? 0 : 1);
    throw InputError(file, p.line, "", "not a valid OpenCV YAML file: " + p.what);
  } catch (const std::exception& e) {
    // OpenCV's YAML parser lets standard exceptions escape on some malformed input
    // (std::length_error from a node name it misreads).
    throw InputError(file, 0, "", std::string("not a valid OpenCV YAML file: ") + e.what());
  }
  if (!fs.isOpened()) throw InputError(file, 0, "", "not a valid OpenCV YAML file");
  const cv::FileNode root = fs.root();
  LoadedSensorModel out;
  try {
    const cv::FileNode version = root["format_version"];
    if (!version.empty() && !version.isNone()) {
      if (!version.isInt() || static_cast<int>(version) != kSensorModelFormatVersion) {
        throw InputError(file, 0, "format_version",
                         "unsupported format_version (this lscan reads version 1)");
      }
    }
    out.model = readSensorModelNodes(root, file, require);
    out.info.date_utc = readOptionalString(root, "calibration_date", file);
    out.info.lscan_version = readOptionalString(root, "lscan_version", file);
    out.info.source = readOptionalString(root, "source", file);
    out.info.residuals = readNamedValues(root, "residuals", file);
    out.info.sigmas = readNamedValues(root, "sigmas", file);
    const cv::FileNode warnings = root["warnings"];
    if (!warnings.empty() && !warnings.isNone()) {
      if (!warnings.isSeq())
        throw InputError(file, 0, "warnings", "expected a sequence of strings");
      for (const cv::FileNode w : warnings) {
        if (!w.isString()) throw InputError(file, 0, "warnings", "expected a sequence of strings");
        out.info.warnings.push_back(static_cast<std::string>(w));
      }
    }
  } catch (const InputError& e) {
    // Point at the line where the offending key starts.
    if (e.line() == 0 && !e.field().empty()) {
      const int line = lineOfTopLevelKey(text, e.field());
      if (line > 0) throw InputError(e.file(), line, e.field(), e.reason());
    }
    throw;
  } catch (const cv::Exception& e) {
    throw InputError(file, 0, "", "cannot read the sensor model: " + std::string(e.err));
  } catch (const std::bad_alloc&) {
    throw InputError(file, 0, "", "cannot read the sensor model: out of memory");
  } catch (const std::length_error& e) {
    throw InputError(file, 0, "", std::string("cannot read the sensor model: ") + e.what());
  }
  return out;
}

}  // namespace lscan::calib
