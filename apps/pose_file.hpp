#pragma once
/// pose.yaml, the file `lscan pose --out` writes and `lscan pose --relative` reads
/// (docs/formats.md, "Pose measurement"), and the object pose of a twin scan's truth.yaml.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <filesystem>
#include <optional>
#include <string>
#include <vector>

namespace lscan::apps {

/// A registered pose measurement (a pose that did not register is never written).
struct PoseRecord {
  std::string input;  ///< the cloud or recording measured
  std::string model;  ///< the CAD model file
  Eigen::Isometry3d T_base_object = Eigen::Isometry3d::Identity();  ///< mm
  double fitness = 0.0;
  double inlier_rmse_mm = 0.0;
  int inlier_count = 0;
  long points = 0;  ///< scan points registered (after the support-plane crop)
  int iterations = 0;
  double condition_ratio = 0.0;
  Eigen::Matrix<double, 6, 6> information = Eigen::Matrix<double, 6, 6>::Zero();
  /// The pose's 6x6 covariance [tx ty tz (mm), rx ry rz (rad)] (docs/conventions.md, "Pose
  /// covariance"); written with its per-axis 1-sigma (`sigma`: mm and deg) when set.
  std::optional<Eigen::Matrix<double, 6, 6>> covariance;
  std::vector<std::string> covariance_warnings;  ///< weak directions
  std::optional<Eigen::Isometry3d> truth_T_base_object;  ///< from a twin truth.yaml
  std::string truth_file;                                ///< where the truth came from
};

/// Writes `record` as OpenCV FileStorage YAML, atomically. Throws InputError when it cannot.
void writePoseFile(const std::filesystem::path& path, const PoseRecord& record);

/// Reads a pose.yaml. Throws InputError naming the file and key on a missing file or key, a wrong
/// format tag, or a T_base_object that is not rigid.
PoseRecord readPoseFile(const std::filesystem::path& path);

/// T_base_object of a twin truth.yaml (`lscan simulate scan`). Throws InputError when the file is
/// unreadable or lacks a rigid 4x4 T_base_object.
Eigen::Isometry3d readTruthObjectPose(const std::filesystem::path& truth_yaml);

}  // namespace lscan::apps
