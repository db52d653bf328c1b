#include "apps/pose_file.hpp"

#include <unistd.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <opencv2/core.hpp>
#include <opencv2/core/persistence.hpp>
#include <system_error>
#include <vector>

#include "calib/detail/file_io.hpp"
#include "calib/detail/opencv_matrix.hpp"
#include "calib/detail/opencv_yaml.hpp"
#include "calib/input_error.hpp"
#include "calib/pose.hpp"
#include "calib/robot_pose_format.hpp"

namespace lscan::apps {

namespace {

namespace fs = std::filesystem;

constexpr const char* kFormat = "lscan-pose";

cv::Mat matFromIsometry(const Eigen::Isometry3d& T) {
  cv::Mat m(4, 4, CV_64F);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) m.at<double>(r, c) = T.matrix()(r, c);
  return m;
}

cv::Mat matFromVector(const Eigen::Vector3d& v) {
  return (cv::Mat_<double>(1, 3) << v.x(), v.y(), v.z());
}

/// A rigid 4x4 (mm) under `key`, validated by the pose-format adapter.
Eigen::Isometry3d readIsometry(const cv::FileNode& node, const std::string& file,
                               const std::string& key) {
  if (node.empty() || node.isNone()) throw InputError(file, 0, key, "missing key");
  calib::detail::checkOpenCvMatrixShape(node, file, key);
  cv::Mat m;
  try {
    node >> m;
  } catch (const cv::Exception& e) {
    throw InputError(file, 0, key, "not a matrix: " + e.msg);
  }
  if (m.rows != 4 || m.cols != 4 || m.channels() != 1) {
    throw InputError(file, 0, key, "expected a 4x4 matrix");
  }
  m.convertTo(m, CV_64F);
  std::array<double, 16> fields{};
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) fields[static_cast<std::size_t>(4 * r + c)] = m.at<double>(r, c);
  const PoseParseResult parsed = poseFromFields(fields, PoseFormat::kMatrix, LengthUnit::kMillimetre);
  if (!parsed.pose) throw InputError(file, 0, key, parsed.error.reason);
  return *parsed.pose;
}

}  // namespace

void writePoseFile(const fs::path& path, const PoseRecord& record) {
  // Formatted in memory, then written atomically (temporary file, fsync, rename): a full disk
  // leaves no partial pose.yaml under the target's name.
  std::string text;
  {
    cv::FileStorage out;
    try {
      out.open(".yaml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    } catch (const cv::Exception& e) {
      throw InputError(path.string(), 0, "", "cannot format the pose file: " + e.msg);
    }
    if (!out.isOpened()) throw InputError(path.string(), 0, "", "cannot format the pose file");
    out << "format" << kFormat;
    out << "format_version" << 1;
    out << "input" << record.input;
    out << "model" << record.model;
    out << "T_base_object" << matFromIsometry(record.T_base_object);
    out << "translation_mm" << matFromVector(record.T_base_object.translation());
    const Eigen::Vector3d euler = eulerZyxFromRotation(record.T_base_object.linear());
    out << "euler_zyx_deg" << matFromVector(euler * radToDeg(1.0));
    out << "rotation_vector_rad" << matFromVector(rotationVector(record.T_base_object.linear()));
    out << "fitness" << record.fitness;
    out << "inlier_rmse_mm" << record.inlier_rmse_mm;
    out << "inlier_count" << record.inlier_count;
    out << "points" << static_cast<double>(record.points);
    out << "iterations" << record.iterations;
    out << "condition_ratio" << record.condition_ratio;
    cv::Mat info(6, 6, CV_64F);
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) info.at<double>(r, c) = record.information(r, c);
    out << "information" << info;
    if (record.covariance) {
      cv::Mat cov(6, 6, CV_64F);
      for (int r = 0; r < 6; ++r)
        for (int c = 0; c < 6; ++c) cov.at<double>(r, c) = (*record.covariance)(r, c);
      out << "covariance" << cov;
      static const char* kNames[6] = {"tx_mm", "ty_mm", "tz_mm", "rx_deg", "ry_deg", "rz_deg"};
      out << "sigma" << "{";
      for (int a = 0; a < 6; ++a) {
        const double s = std::sqrt(std::max(0.0, (*record.covariance)(a, a)));
        out << kNames[a] << (a < 3 ? s : radToDeg(s));
      }
      out << "}";
      out << "covariance_warnings" << "[";
      for (const std::string& w : record.covariance_warnings) out << w;
      out << "]";
    }
    if (record.truth_T_base_object) {
      out << "truth_file" << record.truth_file;
      out << "truth_T_base_object" << matFromIsometry(*record.truth_T_base_object);
    }
    text = out.releaseAndGetString();
  }
  calib::detail::writeFileAtomically(path, text);
}

namespace {

PoseRecord readPoseRecord(const cv::FileNode& root, const std::string& file) {
  // FileNode::operator[] asserts (throws cv::Exception) on a node that is not a map.
  if (!root.isMap()) throw InputError(file, 0, "", "expected a map of keys");
  if (root["format"].empty() || root["format"].string() != kFormat) {
    throw InputError(file, 0, "format", std::string("expected 'format: ") + kFormat +
                                            "' (a pose.yaml written by lscan pose --out)");
  }
  PoseRecord record;
  record.input = root["input"].empty() ? "" : root["input"].string();
  record.model = root["model"].empty() ? "" : root["model"].string();
  record.T_base_object = readIsometry(root["T_base_object"], file, "T_base_object");
  if (!root["fitness"].empty()) record.fitness = root["fitness"].real();
  if (!root["inlier_rmse_mm"].empty()) record.inlier_rmse_mm = root["inlier_rmse_mm"].real();
  if (!root["inlier_count"].empty()) record.inlier_count = static_cast<int>(root["inlier_count"]);
  if (!root["points"].empty()) {
    // Written as a real (FileStorage has no 64-bit integers): a count, within long's range.
    const double points = root["points"].real();
    if (!(points >= 0.0 && points <= 9.0e15 && points == std::floor(points))) {
      throw InputError(file, 0, "points", "expected a point count (a non-negative integer)");
    }
    record.points = static_cast<long>(points);
  }
  if (!root["iterations"].empty()) record.iterations = static_cast<int>(root["iterations"]);
  if (!root["condition_ratio"].empty()) record.condition_ratio = root["condition_ratio"].real();
  if (!root["covariance"].empty()) {
    const cv::FileNode node = root["covariance"];
    calib::detail::checkOpenCvMatrixShape(node, file, "covariance");
    cv::Mat m;
    try {
      node >> m;
    } catch (const cv::Exception& e) {
      throw InputError(file, 0, "covariance", "not a matrix: " + e.msg);
    }
    if (m.rows != 6 || m.cols != 6 || m.channels() != 1) {
      throw InputError(file, 0, "covariance", "expected a 6x6 matrix");
    }
    m.convertTo(m, CV_64F);
    Eigen::Matrix<double, 6, 6> C;
    for (int r = 0; r < 6; ++r)
      for (int c = 0; c < 6; ++c) C(r, c) = m.at<double>(r, c);
    const double scale = std::max(1e-300, C.diagonal().cwiseAbs().maxCoeff());
    if (!C.allFinite() || (C - C.transpose()).cwiseAbs().maxCoeff() > 1e-9 * scale ||
        C.diagonal().minCoeff() < 0.0) {
      throw InputError(file, 0, "covariance",
                       "expected a symmetric 6x6 matrix with a non-negative diagonal");
    }
    record.covariance = C;
    const cv::FileNode warnings = root["covariance_warnings"];
    if (warnings.isSeq()) {
      for (const cv::FileNode& w : warnings) {
        if (w.isString()) record.covariance_warnings.push_back(w.string());
      }
    }
  }
  if (!root["truth_T_base_object"].empty()) {
    record.truth_T_base_object =
        readIsometry(root["truth_T_base_object"], file, "truth_T_base_object");
    record.truth_file = root["truth_file"].empty() ? "" : root["truth_file"].string();
  }
  return record;
}

}  // namespace

PoseRecord readPoseFile(const fs::path& path) {
  const calib::detail::OpenCvYaml yaml = calib::detail::openOpenCvYaml(path);
  return calib::detail::readWithKeyLines(yaml, [&](const cv::FileNode& root) {
    return readPoseRecord(root, path.string());
  });
}

Eigen::Isometry3d readTruthObjectPose(const fs::path& truth_yaml) {
  const calib::detail::OpenCvYaml yaml = calib::detail::openOpenCvYaml(truth_yaml);
  return calib::detail::readWithKeyLines(yaml, [&](const cv::FileNode& root) {
    if (!root.isMap()) throw InputError(truth_yaml.string(), 0, "", "expected a map of keys");
    return readIsometry(root["T_base_object"], truth_yaml.string(), "T_base_object");
  });
}

}  // namespace lscan::apps
