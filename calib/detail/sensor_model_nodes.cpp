#include "calib/detail/sensor_model_nodes.hpp"

#include <algorithm>
#include <cmath>
#include <opencv2/core.hpp>
#include <optional>
#include <vector>

#include "calib/detail/opencv_matrix.hpp"
#include "calib/input_error.hpp"
#include "calib/robot_pose_format.hpp"

namespace lscan::calib {
namespace {

constexpr double kPlaneAgreementTolerance = 1e-6;
constexpr double kIntrinsicZeroTolerance = 1e-12;

/// A matrix read from a node: row-major values and its shape.
struct NodeMatrix {
  int rows = 0;
  int cols = 0;
  std::vector<double> values;
};

cv::FileNode requireNode(const cv::FileNode& root, const char* key, const std::string& file) {
  cv::FileNode node = root[key];
  if (node.empty() || node.isNone()) throw InputError(file, 0, key, "missing key");
  return node;
}

/// An !!opencv-matrix (any element type) or a flat sequence of numbers (read as a column).
NodeMatrix readMatrix(const cv::FileNode& node, const char* key, const std::string& file) {
  NodeMatrix out;
  if (node.isMap()) {
    detail::checkOpenCvMatrixShape(node, file, key);
    cv::Mat m;
    try {
      node >> m;
    } catch (const cv::Exception& e) {
      throw InputError(file, 0, key, "malformed !!opencv-matrix (" + std::string(e.err) + ")");
    }
    if (m.empty() || m.dims != 2 || m.channels() != 1) {
      throw InputError(file, 0, key, "not a 2-D single-channel !!opencv-matrix");
    }
    cv::Mat m64;
    m.convertTo(m64, CV_64F);
    out.rows = m64.rows;
    out.cols = m64.cols;
    for (int r = 0; r < m64.rows; ++r) {
      for (int c = 0; c < m64.cols; ++c) out.values.push_back(m64.at<double>(r, c));
    }
  } else if (node.isSeq()) {
    for (const cv::FileNode element : node) {
      if (!element.isReal() && !element.isInt()) {
        throw InputError(file, 0, key, "sequence holds a value that is not a number");
      }
      out.values.push_back(static_cast<double>(element));
    }
    out.rows = static_cast<int>(out.values.size());
    out.cols = 1;
  } else {
    throw InputError(file, 0, key, "expected an !!opencv-matrix or a sequence of numbers");
  }
  for (double v : out.values) {
    if (!std::isfinite(v)) throw InputError(file, 0, key, "holds a value that is not finite");
  }
  return out;
}

std::string shape(const NodeMatrix& m) {
  return std::to_string(m.rows) + "x" + std::to_string(m.cols);
}

/// A matrix of exactly rows x cols (a flat sequence of rows*cols numbers is accepted too).
std::vector<double> readFixedMatrix(const cv::FileNode& root, const char* key, int rows, int cols,
                                    const std::string& file) {
  const NodeMatrix m = readMatrix(requireNode(root, key, file), key, file);
  const bool exact = m.rows == rows && m.cols == cols;
  const bool vector_either_way =
      (rows == 1 || cols == 1) && m.rows * m.cols == rows * cols && (m.rows == 1 || m.cols == 1);
  const bool flat_sequence = m.cols == 1 && m.rows == rows * cols;
  if (!exact && !vector_either_way && !flat_sequence) {
    throw InputError(file, 0, key,
                     "expected a " + std::to_string(rows) + "x" + std::to_string(cols) +
                         " matrix, found " + shape(m));
  }
  return m.values;
}

int readPositiveInt(const cv::FileNode& root, const char* key, const std::string& file) {
  const cv::FileNode node = requireNode(root, key, file);
  if (!node.isInt()) throw InputError(file, 0, key, "expected an integer");
  const int value = static_cast<int>(node);
  if (value <= 0) throw InputError(file, 0, key, "must be positive, is " + std::to_string(value));
  return value;
}

double readReal(const cv::FileNode& root, const char* key, const std::string& file) {
  const cv::FileNode node = requireNode(root, key, file);
  if (!node.isReal() && !node.isInt()) throw InputError(file, 0, key, "expected a number");
  const double value = static_cast<double>(node);
  if (!std::isfinite(value)) throw InputError(file, 0, key, "value is not finite");
  return value;
}

cv::Mat column(const std::vector<double>& values) {
  return cv::Mat(values, true).reshape(1, static_cast<int>(values.size()));
}

}  // namespace

void writeSensorModelNodes(cv::FileStorage& fs, const SensorModel& model) {
  const CameraModel& cam = model.camera;
  const cv::Matx33d K(cam.fx, cam.skew, cam.cx, 0.0, cam.fy, cam.cy, 0.0, 0.0, 1.0);
  const int distortion_count = cam.distortion_model == DistortionModel::kRational8 ? 8 : 5;
  const std::vector<double> distortion(cam.distortion.begin(),
                                       cam.distortion.begin() + distortion_count);
  fs << "image_width" << cam.width;
  fs << "image_height" << cam.height;
  fs << "camera_matrix" << cv::Mat(K);
  fs << "distortion_coefficients" << column(distortion);
  if (model.has_laser_plane) {
    if (const std::optional<PaperPlane> paper = paperFormFromPlane(model.laser_plane)) {
      fs << "laser_plane" << column({paper->l1, paper->l2, paper->l3_mm});
    }
    const Eigen::Vector3d& n = model.laser_plane.normal_cam;
    fs << "laser_plane_normal" << column({n.x(), n.y(), n.z()});
    fs << "laser_plane_distance_mm" << model.laser_plane.distance_mm;
  }
  // The mount is written only for a fixed sensor: files of a sensor on the arm stay as before.
  if (model.mount == Mount::kEyeToHand) fs << "mount" << mountName(model.mount);
  if (!model.has_hand_eye) return;
  cv::Mat T(4, 4, CV_64F);
  const bool fixed = model.mount == Mount::kEyeToHand;
  const Eigen::Matrix4d M = fixed ? model.T_base_cam.matrix() : model.T_end_cam.matrix();
  for (int r = 0; r < 4; ++r) {
    for (int c = 0; c < 4; ++c) T.at<double>(r, c) = M(r, c);
  }
  fs << (fixed ? "T_base_cam" : "T_end_cam") << T;
}

SensorModel readSensorModelNodes(const cv::FileNode& root, const std::string& file,
                                 const SensorModelRequirement& require) {
  if (!root.isMap()) throw InputError(file, 0, "", "the document is not a map of keys");
  SensorModel model;
  CameraModel& cam = model.camera;
  cam.width = readPositiveInt(root, "image_width", file);
  cam.height = readPositiveInt(root, "image_height", file);

  const std::vector<double> K = readFixedMatrix(root, "camera_matrix", 3, 3, file);
  if (std::abs(K[3]) > kIntrinsicZeroTolerance || std::abs(K[6]) > kIntrinsicZeroTolerance ||
      std::abs(K[7]) > kIntrinsicZeroTolerance || std::abs(K[8] - 1.0) > kIntrinsicZeroTolerance) {
    throw InputError(file, 0, "camera_matrix", "not an intrinsic matrix [fx s cx; 0 fy cy; 0 0 1]");
  }
  cam.fx = K[0];
  cam.skew = K[1];
  cam.cx = K[2];
  cam.fy = K[4];
  cam.cy = K[5];
  if (!(cam.fx > 0.0) || !(cam.fy > 0.0)) {
    throw InputError(file, 0, "camera_matrix", "focal lengths fx, fy must be positive");
  }

  const NodeMatrix d = readMatrix(requireNode(root, "distortion_coefficients", file),
                                  "distortion_coefficients", file);
  const int count = d.rows * d.cols;
  if (d.rows != 1 && d.cols != 1) {
    throw InputError(file, 0, "distortion_coefficients",
                     "expected a vector (Nx1 or 1xN), found " + shape(d));
  }
  if (count == 12 || count == 14) {
    throw InputError(file, 0, "distortion_coefficients",
                     std::to_string(count) +
                         " coefficients (OpenCV's thin-prism/tilted model) are "
                         "not supported: lscan reads 4, 5 or 8 (k1 k2 p1 p2 [k3 [k4 k5 k6]])");
  }
  if (count != 4 && count != 5 && count != 8) {
    throw InputError(file, 0, "distortion_coefficients",
                     std::to_string(count) +
                         " coefficients: lscan reads 4, 5 or 8 "
                         "(k1 k2 p1 p2 [k3 [k4 k5 k6]])");
  }
  cam.distortion.fill(0.0);
  for (int i = 0; i < count; ++i)
    cam.distortion[static_cast<std::size_t>(i)] = d.values[static_cast<std::size_t>(i)];
  cam.distortion_model =
      count == 8 ? DistortionModel::kRational8 : DistortionModel::kRadialTangential5;

  const bool has_paper = !root["laser_plane"].empty() && !root["laser_plane"].isNone();
  const bool has_normal =
      !root["laser_plane_normal"].empty() && !root["laser_plane_normal"].isNone();
  std::optional<LaserPlane> from_paper;
  if (has_paper) {
    const std::vector<double> l = readFixedMatrix(root, "laser_plane", 3, 1, file);
    // Eq. (11): z = l1 x + l2 y + l3 <=> (-l1, -l2, 1) . p = l3 (calib/laser_plane.hpp). Finite
    // coefficients can still overflow the normal's length (|l1| near 1e300).
    from_paper = makeLaserPlane(Eigen::Vector3d(-l[0], -l[1], 1.0), l[2]);
    if (!from_paper) {
      throw InputError(file, 0, "laser_plane",
                       "coefficients too large to describe a plane (the normal's length "
                       "overflows)");
    }
  }
  if (has_normal) {
    const std::vector<double> n = readFixedMatrix(root, "laser_plane_normal", 3, 1, file);
    const double distance = readReal(root, "laser_plane_distance_mm", file);
    const Eigen::Vector3d normal(n[0], n[1], n[2]);
    const std::optional<LaserPlane> plane = makeLaserPlane(normal, distance);
    if (!plane) throw InputError(file, 0, "laser_plane_normal", "the normal is the zero vector");
    model.laser_plane = *plane;
    if (from_paper) {
      const double normal_gap = (from_paper->normal_cam - model.laser_plane.normal_cam).norm();
      const double distance_gap = std::abs(from_paper->distance_mm - model.laser_plane.distance_mm);
      if (normal_gap > kPlaneAgreementTolerance ||
          distance_gap > kPlaneAgreementTolerance * std::max(1.0, model.laser_plane.distance_mm)) {
        throw InputError(
            file, 0, "laser_plane",
            "disagrees with laser_plane_normal/laser_plane_distance_mm (normal differs "
            "by " +
                std::to_string(normal_gap) + ", distance by " + std::to_string(distance_gap) +
                " mm)");
      }
    }
  } else if (from_paper) {
    model.laser_plane = *from_paper;
  } else if (!require.laser_plane) {
    model.has_laser_plane = false;
  } else {
    throw InputError(file, 0, "laser_plane_normal",
                     "missing key (neither laser_plane_normal + laser_plane_distance_mm nor "
                     "laser_plane is given: calibrate with laser images)");
  }

  if (const cv::FileNode mount = root["mount"]; !mount.empty() && !mount.isNone()) {
    const std::string name = mount.isString() ? static_cast<std::string>(mount) : std::string();
    if (name == "eye_in_hand") {
      model.mount = Mount::kEyeInHand;
    } else if (name == "eye_to_hand") {
      model.mount = Mount::kEyeToHand;
    } else {
      throw InputError(file, 0, "mount",
                       "unknown mount '" + name + "' (allowed: eye_in_hand, eye_to_hand)");
    }
  }
  const bool fixed = model.mount == Mount::kEyeToHand;
  if (fixed && require.hand_eye && !require.eye_to_hand) {
    throw InputError(file, 0, "mount",
                     "the model is of a fixed sensor (eye_to_hand: T_base_cam, no T_end_cam); "
                     "this command needs a sensor on the arm (eye_in_hand)");
  }
  const char* key = fixed ? "T_base_cam" : "T_end_cam";
  const char* other = fixed ? "T_end_cam" : "T_base_cam";
  if (!root[other].empty() && !root[other].isNone()) {
    throw InputError(file, 0, other,
                     std::string("does not belong to a model with mount ") +
                         mountName(model.mount) + " (which has " + key + ")");
  }
  const bool has_T = !root[key].empty() && !root[key].isNone();
  if (!has_T && !require.hand_eye) {
    model.has_hand_eye = false;
    return model;
  }
  if (!has_T) {
    throw InputError(file, 0, key,
                     fixed ? "missing key (calibrate an eye_to_hand dataset with robot poses of "
                             "the board on the flange)"
                           : "missing key (calibrate with robot poses of one target placement)");
  }
  const std::vector<double> T = readFixedMatrix(root, key, 4, 4, file);
  const PoseParseResult pose = poseFromFields(T, PoseFormat::kMatrix, LengthUnit::kMillimetre);
  if (!pose.pose) {
    throw InputError(file, 0, key, "not a rigid transform: " + pose.error.reason);
  }
  (fixed ? model.T_base_cam : model.T_end_cam) = *pose.pose;
  return model;
}

}  // namespace lscan::calib
