#pragma once
// The paper's rig as plain values for tests that need no twin: the camera of eq. (18) with the
// twin's lens, the laser plane of eq. (19), the hand-eye transform of eq. (20) made orthonormal.
// (The twin's own defaults, sim::defaultScenario(), hold the same values.)

#include <array>

#include <Eigen/Geometry>
#include <Eigen/SVD>

#include "calib/camera_model.hpp"
#include "calib/laser_plane.hpp"

namespace lscan::test {

/// The twin's lens: k1 -0.08, k2 0.12, p1 0.0005, p2 -0.0003.
inline constexpr std::array<double, 8> kPaperLensDistortion = {-0.08, 0.12, 0.0005, -0.0003,
                                                               0.0,   0.0,  0.0,    0.0};

/// Eq. (18): 1280 x 1024, fx 2545.694, fy 2545.396, cx 637.162, cy 509.826, skew 0.005.
inline calib::CameraModel paperCamera(const std::array<double, 8>& distortion = kPaperLensDistortion,
                                      double skew = 0.005,
                                      calib::DistortionModel model =
                                          calib::DistortionModel::kRadialTangential5) {
  calib::CameraModel camera;
  camera.width = 1280;
  camera.height = 1024;
  camera.fx = 2545.694;
  camera.fy = 2545.396;
  camera.cx = 637.162;
  camera.cy = 509.826;
  camera.skew = skew;
  camera.distortion_model = model;
  camera.distortion = distortion;
  return camera;
}

/// Eq. (19): z = 0.020 x + 5.269 y + 167.335 (mm), camera frame.
inline calib::LaserPlane paperLaserPlane() {
  return calib::planeFromPaperForm({0.020, 5.269, 167.335});
}

/// Eq. (20), the rotation projected onto SO(3) (the paper prints 4 digits).
inline Eigen::Isometry3d paperHandEye() {
  Eigen::Matrix3d R;
  R << -0.7009, -0.7132, 0.0132, 0.7130, -0.7010, -0.0149, 0.0199, -0.0011, 0.9998;
  const Eigen::JacobiSVD<Eigen::Matrix3d> svd(R, Eigen::ComputeFullU | Eigen::ComputeFullV);
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = svd.matrixU() * svd.matrixV().transpose();
  T.translation() = Eigen::Vector3d(141.8965, 75.8074, 51.6516);
  return T;
}

}  // namespace lscan::test
