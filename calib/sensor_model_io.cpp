#include "calib/sensor_model_io.hpp"

#include <algorithm>
#include <cctype>
#include <map>
#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>
#include <string>
#include <string_view>

#include "calib/detail/file_io.hpp"
#include "calib/detail/opencv_yaml.hpp"
#include "calib/detail/sensor_model_nodes.hpp"
#include "calib/input_error.hpp"
#include "lscan/version.hpp"

namespace lscan::calib {
namespace {

constexpr int kSensorModelFormatVersion = 1;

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

/// The sensor model's keys under `root` (an OpenCV YAML document).
LoadedSensorModel readSensorModelRoot(const cv::FileNode& root, const std::string& file,
                                      const SensorModelRequirement& require) {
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
  } catch (const cv::Exception& e) {
    throw InputError(file, 0, "", "cannot read the sensor model: " + std::string(e.err));
  } catch (const std::bad_alloc&) {
    throw InputError(file, 0, "", "cannot read the sensor model: out of memory");
  } catch (const std::length_error& e) {
    throw InputError(file, 0, "", std::string("cannot read the sensor model: ") + e.what());
  }
  return out;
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
  const detail::OpenCvYaml yaml = detail::openOpenCvYaml(path);
  return detail::readWithKeyLines(yaml, [&](const cv::FileNode& root) {
    return readSensorModelRoot(root, file, require);
  });
}

}  // namespace lscan::calib
