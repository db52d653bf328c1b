// `lscan compare A.yaml B.yaml`: two sensor models side by side with their differences, e.g. a
// calibration against the twin's truth.yaml, or today's calibration against last week's.
#include <CLI/CLI.hpp>

#include <cmath>
#include <cstdio>
#include <iostream>
#include <sstream>

#include "apps/cli_common.hpp"
#include "calib/pose.hpp"
#include "calib/sensor_model_io.hpp"

namespace lscan::apps {
namespace {

struct CompareOptions {
  std::string a;
  std::string b;
  bool json = false;
};

struct Row {
  std::string name;
  double a, b, diff;
};

std::vector<Row> compareModels(const calib::SensorModel& a, const calib::SensorModel& b) {
  std::vector<Row> rows;
  auto add = [&](const std::string& name, double x, double y) { rows.push_back({name, x, y, x - y}); };
  add("fx_px", a.camera.fx, b.camera.fx);
  add("fy_px", a.camera.fy, b.camera.fy);
  add("cx_px", a.camera.cx, b.camera.cx);
  add("cy_px", a.camera.cy, b.camera.cy);
  add("skew", a.camera.skew, b.camera.skew);
  const char* dist_names[8] = {"k1", "k2", "p1", "p2", "k3", "k4", "k5", "k6"};
  const int nd = std::max(a.camera.distortionCount(), b.camera.distortionCount());
  for (int i = 0; i < nd; ++i) add(dist_names[i], a.camera.distortion[i], b.camera.distortion[i]);
  if (a.has_laser_plane && b.has_laser_plane) {
    for (int i = 0; i < 3; ++i) {
      add(std::string("laser_plane_n") + "xyz"[i], a.laser_plane.normal_cam[i],
          b.laser_plane.normal_cam[i]);
    }
    add("laser_plane_distance_mm", a.laser_plane.distance_mm, b.laser_plane.distance_mm);
    rows.push_back({"laser_plane_angle_deg", 0, 0,
                    radToDeg(calib::angleBetweenRad(a.laser_plane, b.laser_plane))});
  }
  if (!a.has_hand_eye || !b.has_hand_eye) return rows;
  for (int i = 0; i < 3; ++i) {
    add(std::string("T_end_cam_t") + "xyz"[i] + "_mm", a.T_end_cam.translation()[i],
        b.T_end_cam.translation()[i]);
  }
  const Eigen::Vector3d ea = eulerZyxFromRotation(a.T_end_cam.linear());
  const Eigen::Vector3d eb = eulerZyxFromRotation(b.T_end_cam.linear());
  for (int i = 0; i < 3; ++i) {
    add(std::string("T_end_cam_euler_r") + "xyz"[i] + "_deg", radToDeg(ea[i]), radToDeg(eb[i]));
  }
  const PoseDifference d = poseDifference(a.T_end_cam, b.T_end_cam);
  rows.push_back({"T_end_cam_translation_error_mm", 0, 0, d.translation_mm});
  rows.push_back({"T_end_cam_rotation_error_deg", 0, 0, radToDeg(d.rotation_rad)});
  return rows;
}

}  // namespace

void registerCompareCommand(CLI::App& app) {
  auto opts = std::make_shared<CompareOptions>();
  CLI::App* cmd = app.add_subcommand(
      "compare",
      "Compare two sensor models (calib.yaml files, or a twin's truth.yaml): every parameter of "
      "each and their difference; for the laser plane the angle between the normals, for "
      "T_end_cam the translation distance and rotation angle between them.\n"
      "Example: lscan compare build/demo/calib.yaml build/demo/calibration/truth.yaml");
  cmd->add_option("a", opts->a, "first sensor model (YAML)")->required();
  cmd->add_option("b", opts->b, "second sensor model (YAML)")->required();
  cmd->add_flag("--json", opts->json, "print one JSON object");
  cmd->callback([opts]() {
    // Partial models (camera only, no hand-eye) compare on the parts both have.
    const calib::SensorModelRequirement any{false, false};
    const calib::LoadedSensorModel a = calib::readSensorModel(opts->a, any);
    const calib::LoadedSensorModel b = calib::readSensorModel(opts->b, any);
    const std::vector<Row> rows = compareModels(a.model, b.model);
    if (opts->json) {
      std::ostringstream j;
      j.precision(12);
      j << "{\"a\": \"" << jsonEscape(opts->a) << "\", \"b\": \"" << jsonEscape(opts->b)
        << "\", \"parameters\": {";
      for (std::size_t i = 0; i < rows.size(); ++i) {
        j << (i ? ", " : "") << "\"" << rows[i].name << "\": {\"a\": " << rows[i].a
          << ", \"b\": " << rows[i].b << ", \"a_minus_b\": " << rows[i].diff << "}";
      }
      j << "}}";
      std::cout << j.str() << "\n";
      return;
    }
    std::printf("%-32s %16s %16s %14s\n", "parameter", "A", "B", "A - B");
    for (const Row& r : rows) {
      if (r.a == 0 && r.b == 0 && r.name.find("error") != std::string::npos) {
        std::printf("%-32s %16s %16s %14.6g\n", r.name.c_str(), "", "", r.diff);
      } else if (r.name == "laser_plane_angle_deg") {
        std::printf("%-32s %16s %16s %14.6g\n", r.name.c_str(), "", "", r.diff);
      } else {
        std::printf("%-32s %16.8g %16.8g %14.6g\n", r.name.c_str(), r.a, r.b, r.diff);
      }
    }
    std::printf("A: %s\nB: %s\n", opts->a.c_str(), opts->b.c_str());
  });
}

}  // namespace lscan::apps
