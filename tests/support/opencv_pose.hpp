#pragma once
// A rigid transform as the rotation matrix and translation vector OpenCV's hand-eye solvers
// (calibrateHandEye, calibrateRobotWorldHandEye) take and return, for the cross-checks against
// them (units as given: mm here).

#include <Eigen/Geometry>
#include <opencv2/core.hpp>

namespace lscan::test {

/// The 3x3 rotation of `T` as a CV_64F matrix.
inline cv::Mat rotationCv(const Eigen::Isometry3d& T) {
  cv::Mat R(3, 3, CV_64F);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 3; ++c) R.at<double>(r, c) = T.linear()(r, c);
  return R;
}

/// The translation of `T` as a 3x1 CV_64F matrix.
inline cv::Mat translationCv(const Eigen::Isometry3d& T) {
  cv::Mat t(3, 1, CV_64F);
  for (int r = 0; r < 3; ++r) t.at<double>(r, 0) = T.translation()(r);
  return t;
}

/// The transform of OpenCV's rotation `R` (3x3) and translation `t` (3x1), both CV_64F.
inline Eigen::Isometry3d isometryFromCv(const cv::Mat& R, const cv::Mat& t) {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) T.linear()(r, c) = R.at<double>(r, c);
    T.translation()(r) = t.at<double>(r, 0);
  }
  return T;
}

}  // namespace lscan::test
