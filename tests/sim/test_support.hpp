#pragma once
// Shared by the twin's tests: one renderer per scenario variant (its ray table takes ~0.1 s), and
// OpenCV's projection of target points as the independent reference.
#include <Eigen/Core>
#include <memory>
#include <opencv2/calib3d.hpp>
#include <opencv2/core.hpp>
#include <opencv2/core/eigen.hpp>
#include <vector>

#include "calib/image.hpp"
#include "sim/image_renderer.hpp"
#include "sim/scenario.hpp"

namespace lscan::sim::test {

/// OpenCV projection of camera-frame points (ignores the 0.005 skew: < 0.002 px here).
inline std::vector<cv::Point2d> projectCamPointsCv(const Scenario& s,
                                                   const std::vector<cv::Point3d>& pts_cam) {
  const auto& m = s.camera.model;
  const cv::Mat K = (cv::Mat_<double>(3, 3) << m.fx, 0, m.cx, 0, m.fy, m.cy, 0, 0, 1);
  const cv::Mat dist = (cv::Mat_<double>(1, 5) << m.distortion[0], m.distortion[1], m.distortion[2],
                        m.distortion[3], m.distortion[4]);
  std::vector<cv::Point2d> uv;
  if (pts_cam.empty()) return uv;
  cv::projectPoints(pts_cam, cv::Vec3d(0, 0, 0), cv::Vec3d(0, 0, 0), K, dist, uv);
  return uv;
}

/// The true pixel of every inner corner, row by row (corner 0 = target origin).
inline std::vector<cv::Point2d> trueCorners(const Scenario& s,
                                            const Eigen::Isometry3d& T_cam_target) {
  std::vector<cv::Point3d> pts;
  for (int r = 0; r < s.board.square_rows - 1; ++r) {
    for (int c = 0; c < s.board.square_cols - 1; ++c) {
      const Eigen::Vector3d p =
          T_cam_target * Eigen::Vector3d(c * s.board.square_mm, r * s.board.square_mm, 0.0);
      pts.emplace_back(p.x(), p.y(), p.z());
    }
  }
  return projectCamPointsCv(s, pts);
}

inline cv::Mat asMat(const GrayImage& image) {
  return cv::Mat(image.height, image.width, CV_8U, const_cast<std::uint8_t*>(image.pixels.data()));
}

}  // namespace lscan::sim::test
