#include "synthetic_scan.hpp"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <string>

#include "calib/camera_model.hpp"
#include "calib/laser_plane.hpp"

namespace lscan::test {
namespace {

calib::CameraModel paperCamera(int binning) {
  // The paper's K (1280 x 1024), binned: pixel centres map as u' = (u + 0.5) / b - 0.5.
  const double b = binning;
  calib::CameraModel c;
  c.width = 1280 / binning;
  c.height = 1024 / binning;
  c.fx = 2545.694 / b;
  c.fy = 2545.396 / b;
  c.cx = (637.162 + 0.5) / b - 0.5;
  c.cy = (509.826 + 0.5) / b - 0.5;
  c.distortion = {-0.08, 0.12, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0};  // the twin's lens
  return c;
}

Eigen::Isometry3d trueEndCam() {
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = Eigen::AngleAxisd(0.3, Eigen::Vector3d(1.0, 2.0, 3.0).normalized()).matrix();
  T.translation() = Eigen::Vector3d(25.0, -40.0, 95.0);
  return T;
}

}  // namespace

Eigen::Isometry3d trueBaseCam(const SyntheticScanSpec& spec, std::int64_t t_cam_ns) {
  // Camera 170 mm above the base's z = 0, looking down (cam z = -base z), slightly tilted,
  // moving along base y at constant speed through y = 0 at the scan's middle.
  const double mid_ns = spec.first_frame_ns + 0.5 * (spec.frame_count - 1) * spec.frame_period_ns;
  const double s = (static_cast<double>(t_cam_ns) - mid_ns) * 1e-9;
  Eigen::Isometry3d T = Eigen::Isometry3d::Identity();
  T.linear() = (Eigen::AngleAxisd(M_PI, Eigen::Vector3d::UnitX()) *
                Eigen::AngleAxisd(0.04, Eigen::Vector3d::UnitY()))
                   .matrix();
  T.translation() = Eigen::Vector3d(10.0, spec.speed_mm_per_s * s, 170.0);
  return T;
}

void renderStripe(const SyntheticScan& scan, const Eigen::Isometry3d& T_base_cam,
                  GrayImage& image) {
  const calib::CameraModel& cam = scan.model.camera;
  image = GrayImage(cam.width, cam.height, 0);
  // Surface in the camera frame: n_c . p = d_c.
  const Eigen::Vector3d n_c = T_base_cam.linear().transpose() * scan.surface_normal_base;
  const double d_c =
      scan.surface_distance_mm - scan.surface_normal_base.dot(T_base_cam.translation());
  const Eigen::Vector3d n_l = scan.model.laser_plane.normal_cam;
  const double d_l = scan.model.laser_plane.distance_mm;
  // Points of the line for x_cam on a fine grid: solve the two plane equations for (y, z).
  Eigen::Matrix2d A;
  A << n_l.y(), n_l.z(), n_c.y(), n_c.z();
  const Eigen::Matrix2d A_inv = A.inverse();
  std::vector<Eigen::Vector2d> uv;
  for (double x = -80.0; x <= 80.0; x += 0.005) {
    const Eigen::Vector2d yz = A_inv * Eigen::Vector2d(d_l - n_l.x() * x, d_c - n_c.x() * x);
    const auto p = calib::project(cam, Eigen::Vector3d(x, yz.x(), yz.y()));
    if (p) uv.push_back(*p);
  }
  constexpr double kSigma = 1.5, kAmplitude = 220.0;
  for (std::size_t i = 1; i < uv.size(); ++i) {
    const Eigen::Vector2d a = uv[i - 1], b = uv[i];
    // Columns u with a.x <= u < b.x (u increases with x for this camera and plane).
    for (int u = static_cast<int>(std::ceil(a.x())); u < b.x(); ++u) {
      if (u < 0 || u >= cam.width) continue;
      const double vc = a.y() + (b.y() - a.y()) * (u - a.x()) / (b.x() - a.x());
      const int v0 = std::max(0, static_cast<int>(vc - 8 * kSigma));
      const int v1 = std::min(cam.height - 1, static_cast<int>(vc + 8 * kSigma) + 1);
      for (int v = v0; v <= v1; ++v) {
        const double g = kAmplitude * std::exp(-0.5 * (v - vc) * (v - vc) / (kSigma * kSigma));
        image.row(v)[u] = static_cast<std::uint8_t>(std::lround(g));
      }
    }
  }
}

SyntheticScan writeSyntheticScan(const std::filesystem::path& directory,
                                 const SyntheticScanSpec& spec) {
  SyntheticScan scan;
  scan.model.camera = paperCamera(spec.binning);
  scan.model.laser_plane = calib::planeFromPaperForm({0.020, 5.269, 167.335});
  scan.model.T_end_cam = trueEndCam();
  // Flat surface z = 0.05 x + 0.2 y - 2 (mm) in the base frame.
  const Eigen::Vector3d n(-0.05, -0.2, 1.0);
  scan.surface_normal_base = n.normalized();
  scan.surface_distance_mm = -2.0 / n.norm();
  scan.robot_clock_offset_ns = spec.robot_clock_offset_ns;

  calib::SequenceInfo info;
  info.width = scan.model.camera.width;
  info.height = scan.model.camera.height;
  info.frame_rate_hz = 1e9 / static_cast<double>(spec.frame_period_ns);
  info.robot_clock_offset_ns = spec.robot_clock_offset_ns;
  calib::ScanRecordingWriter writer(directory, info);
  GrayImage image;
  for (int i = 0; i < spec.frame_count; ++i) {
    const std::int64_t t = spec.first_frame_ns + i * spec.frame_period_ns;
    renderStripe(scan, trueBaseCam(spec, t), image);
    writer.addFrame(image.view(), t);
    scan.frame_t_ns.push_back(t);
  }
  const Eigen::Isometry3d T_cam_end = scan.model.T_end_cam.inverse();
  for (std::int64_t t = spec.robot_start_cam_ns; t <= spec.robot_end_cam_ns;
       t += spec.robot_period_ns) {
    if (t > spec.gap_begin_cam_ns && t < spec.gap_end_cam_ns) continue;
    calib::RobotSample s;
    s.t_ns = t - spec.robot_clock_offset_ns;
    s.T_base_end = trueBaseCam(spec, t) * T_cam_end;
    writer.addRobotSample(s);
    scan.robot.push_back(s);
  }
  writer.finish();
  return scan;
}

}  // namespace lscan::test
