// The measurement chain's bias, stage by stage, on the noise-free twin: each scan of the coverage
// bench's parts and angles runs through the frame pipeline and the pose measurement as
// `lscan experiment pose --coverage` does, and every cloud point is matched with the stripe sample
// the twin drew for it (same frame, same image column, the nearest surface point), so that each
// stage is compared with the truth:
//   stripe   v of the triangulated point re-projected (the stripe centre the pipeline used) minus
//            the drawn v (px)
//   camera   the point in the camera frame of the pose the pipeline used minus the true surface
//            point (camera frame, mm; triangulation and stripe centre together)
//   flange   the pose the pipeline used (interpolated robot stream * T_end_cam) minus the true
//            camera pose, applied to the true point (base frame, mm)
//   base     the cloud point minus the true surface point (base frame, mm)
// then the pose measured from the cloud and the pose measured from the matched true points (the
// registration's own bias: model, crop, ICP) against the true pose, [t_true - t] in mm and
// rotation in mdeg as registration::poseErrorVector gives them.
// Run:  build/bin/pose_bias_stages [--angles N] [--parts prism,box,bracket] [--speed MM_S]
#include <Eigen/Geometry>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <string>
#include <vector>

#include "apps/experiment/pose_experiment.hpp"
#include "apps/experiment/twin_scan_source.hpp"
#include "apps/pose_measurement.hpp"
#include "calib/camera_model.hpp"
#include "calib/pose.hpp"
#include "pipeline/frame_pipeline.hpp"
#include "pipeline/point_cloud.hpp"
#include "registration/icp.hpp"
#include "registration/pose_covariance.hpp"
#include "sim/part_models.hpp"
#include "sim/scan_generator.hpp"
#include "sim/scan_scene.hpp"
#include "sim/scenario.hpp"

namespace {

using namespace lscan;

struct Mean3 {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  long n = 0;
  void add(const Eigen::Vector3d& e) {
    sum += e;
    ++n;
  }
  Eigen::Vector3d mean() const { return n > 0 ? Eigen::Vector3d(sum / n) : Eigen::Vector3d::Zero(); }
};

registration::TriangleMesh toTriangleMesh(const sim::Mesh& m) {
  registration::TriangleMesh t;
  t.vertices_mm = m.vertices_mm;
  t.faces = m.faces;
  return t;
}

void printPoseError(const char* what, const apps::PoseMeasurement& m, const Eigen::Isometry3d& T_true) {
  if (!m.registered) {
    std::printf("    %-22s not registered: %s\n", what, m.reason.c_str());
    return;
  }
  const registration::Vector6d e = registration::poseErrorVector(m.T_base_object, T_true);
  std::printf("    %-22s t_true - t  %+8.4f %+8.4f %+8.4f mm   rot %+7.2f %+7.2f %+7.2f mdeg\n",
              what, e(0), e(1), e(2), 1e3 * radToDeg(e(3)), 1e3 * radToDeg(e(4)),
              1e3 * radToDeg(e(5)));
}

}  // namespace

int main(int argc, char** argv) {
  int angles = 4;
  double speed = 0.0;
  int model_points = 0;
  std::vector<sim::PartKind> parts = {sim::PartKind::kPrism, sim::PartKind::kBox,
                                      sim::PartKind::kBracket};
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    if (a == "--angles" && i + 1 < argc) {
      angles = std::atoi(argv[++i]);
    } else if (a == "--model-points" && i + 1 < argc) {
      model_points = std::atoi(argv[++i]);
    } else if (a == "--speed" && i + 1 < argc) {
      speed = std::atof(argv[++i]);
    } else if (a == "--parts" && i + 1 < argc) {
      parts.clear();
      std::string list = argv[++i];
      std::size_t start = 0;
      while (start <= list.size()) {
        const std::size_t comma = list.find(',', start);
        const std::string name = list.substr(start, comma - start);
        const auto kind = sim::parsePartKind(name);
        if (!kind) {
          std::fprintf(stderr, "unknown part '%s'\n", name.c_str());
          return 1;
        }
        parts.push_back(*kind);
        if (comma == std::string::npos) break;
        start = comma + 1;
      }
    } else {
      std::fprintf(stderr, "usage: pose_bias_stages [--angles N] [--parts a,b] [--speed MM_S]\n");
      return a == "--help" ? 0 : 1;
    }
  }

  sim::Scenario scenario = sim::defaultScenario();
  scenario.imaging.noise_free = true;
  calib::SensorModel sensor;
  sensor.camera = scenario.camera.model;
  sensor.laser_plane = scenario.laser.plane;
  sensor.T_end_cam = scenario.T_end_cam;
  pipeline::FramePipelineOptions pipeline_options;
  pipeline_options.execution = pipeline::Execution::kSerial;
  const pipeline::FramePipeline frame_pipeline(sensor, pipeline_options);
  apps::PoseMeasurementOptions measurement = experiment::defaultMeasurementOptions();
  if (model_points > 0) measurement.sampling.point_count = model_points;

  std::printf("noise-free twin, true sensor model; per stage the mean error (truth subtracted)\n");
  for (const sim::PartKind part : parts) {
    const apps::PoseMeasurer measurer(toTriangleMesh(sim::partMesh(part)),
                                      std::string("<") + sim::partKindName(part) + " model>",
                                      measurement);
    std::printf("%s model: %zu samples, spacing %.3f mm, %zu next to a crease\n",
                sim::partKindName(part), measurer.model().size(), measurer.model().spacing_mm(),
                measurer.model().creasePointCount());
    for (int k = 0; k < angles; ++k) {
      sim::ScanSpec spec = scenario.scan;
      if (speed > 0) spec.sweep_speed_mm_s = speed;
      spec.platform_angle_deg = 11.0 + 360.0 * k / angles;
      sim::ScanScene scene;
      scene.part = part;
      const experiment::TwinSweep sweep = experiment::planTwinSweep(scenario, spec, 1, scene);
      if (!sweep.plan.valid) {
        std::printf("%s %.1f deg: %s\n", sim::partKindName(part), spec.platform_angle_deg,
                    sweep.plan.reason.c_str());
        continue;
      }
      experiment::TwinScanSource source(sweep);
      const pipeline::RobotTrajectory trajectory(sweep.robot, spec.robot_clock_offset_ns,
                                                 frame_pipeline.options().pose);
      pipeline::PointCloud cloud;
      frame_pipeline.run(source, trajectory, cloud);

      const sim::ScanRenderer renderer(
          scenario, spec,
          sim::layoutScene(scenario, scene, sweep.plan.T_base_platform,
                           degToRad(spec.platform_angle_deg))
              .mesh,
          scene.line_length_mm);
      Mean3 camera_error, flange_error, base_error, base_error_object;
      double stripe_sum = 0.0, stripe_abs = 0.0;
      long unmatched = 0;
      std::vector<Eigen::Vector3d> true_points;
      std::vector<sim::StripeSample> drawn;
      GrayImage image;
      const Eigen::Isometry3d T_object_base = sweep.plan.T_base_object.inverse();
      std::size_t i = 0;
      while (i < cloud.size()) {
        const std::uint32_t f = cloud.frame[i];
        const std::int64_t t = sweep.plan.frame_t_ns[f];
        const Eigen::Isometry3d T_base_cam_true =
            sweep.plan.trueTBaseEnd(t, scenario) * scenario.T_end_cam;
        const Eigen::Isometry3d T_base_cam_used =
            trajectory.at(t).T_base_end * sensor.T_end_cam;
        renderer.render(T_base_cam_true, 0, image, &drawn);
        for (; i < cloud.size() && cloud.frame[i] == f; ++i) {
          const Eigen::Vector3d p_cam = T_base_cam_used.inverse() * cloud.points_base_mm[i];
          const sim::StripeSample* best = nullptr;
          double best_d = 2.0;
          for (const sim::StripeSample& s : drawn) {
            if (!s.per_column || std::lround(s.u) != cloud.line[i]) continue;
            const double d = (s.p_cam_mm - p_cam).norm();
            if (d < best_d) {
              best_d = d;
              best = &s;
            }
          }
          if (!best) {
            ++unmatched;
            continue;
          }
          const auto uv = calib::project(sensor.camera, p_cam);
          if (uv) {
            stripe_sum += uv->y() - best->v;
            stripe_abs += std::abs(uv->y() - best->v);
          }
          const Eigen::Vector3d p_true_base = T_base_cam_true * best->p_cam_mm;
          camera_error.add(p_cam - best->p_cam_mm);
          flange_error.add(T_base_cam_used * best->p_cam_mm - p_true_base);
          base_error.add(cloud.points_base_mm[i] - p_true_base);
          base_error_object.add(T_object_base.linear() * (cloud.points_base_mm[i] - p_true_base));
          true_points.push_back(p_true_base);
        }
      }
      const long n = camera_error.n;
      std::printf("%s %.1f deg: %zu points, %ld matched, %ld unmatched\n",
                  sim::partKindName(part), spec.platform_angle_deg, cloud.size(), n, unmatched);
      const auto row = [](const char* what, const Eigen::Vector3d& e) {
        std::printf("    %-22s %+9.5f %+9.5f %+9.5f mm\n", what, e.x(), e.y(), e.z());
      };
      std::printf("    %-22s %+9.5f px (mean |.| %.5f px)\n", "stripe v", n ? stripe_sum / n : 0.0,
                  n ? stripe_abs / n : 0.0);
      row("camera (cam frame)", camera_error.mean());
      row("flange pose (base)", flange_error.mean());
      row("cloud point (base)", base_error.mean());
      row("cloud point (object)", base_error_object.mean());
      {
        // Where the true points lie on the part: faces facing up (|n_z| > 0.7) or walls.
        const registration::RegistrationModel& model = measurer.model();
        long up = 0, wall = 0, off = 0;
        for (const Eigen::Vector3d& p : true_points) {
          const Eigen::Vector3d x = T_object_base * p;
          const int j = model.planePoint(x, model.closestPoint(x));
          if (j < 0 || (model.points_mm()[static_cast<std::size_t>(j)] - x).norm() > 1.0) {
            ++off;
            continue;
          }
          (std::abs(model.normals()[static_cast<std::size_t>(j)].z()) > 0.7 ? up : wall)++;
        }
        std::printf("    %-22s %ld up, %ld walls, %ld off the part (support)\n", "true points", up,
                    wall, off);
      }
      Eigen::Vector3d viewpoint = Eigen::Vector3d::Zero();
      for (const calib::RobotSample& r : sweep.robot) viewpoint += (r.T_base_end * sensor.T_end_cam).translation();
      viewpoint /= static_cast<double>(std::max<std::size_t>(1, sweep.robot.size()));
      const apps::PoseMeasurement from_cloud = measurer.measure(cloud.points_base_mm, viewpoint);
      printPoseError("pose from the cloud", from_cloud, sweep.plan.T_base_object);
      if (from_cloud.registered) {
        // One Gauss-Newton step at that pose with each point's residual to the plane of its own
        // face (RegistrationModel::planePoint) instead of its nearest sample's plane, with the
        // nearest samples' Jacobians: how much of the error the wrong-face planes at the edges
        // explain.
        const registration::RegistrationModel& model = measurer.model();
        const Eigen::Isometry3d T_model_base = from_cloud.T_base_object.inverse();
        const double gate = std::max(1.0, 2.0 * model.spacing_mm());
        Eigen::Matrix<double, 6, 6> H = Eigen::Matrix<double, 6, 6>::Zero();
        Eigen::Matrix<double, 6, 1> g = Eigen::Matrix<double, 6, 1>::Zero();
        long wrong_face = 0, gated = 0;
        for (const Eigen::Vector3d& p : cloud.points_base_mm) {
          if (from_cloud.support.found &&
              from_cloud.support.normal_base.dot(p) - from_cloud.support.offset_mm <
                  measurement.support.keep_above_mm)
            continue;
          const Eigen::Vector3d x = T_model_base * p;
          const int j = model.closestPoint(x);
          if (j < 0) continue;
          const Eigen::Vector3d& q = model.points_mm()[static_cast<std::size_t>(j)];
          if ((x - q).norm() > gate) continue;
          const Eigen::Vector3d& normal = model.normals()[static_cast<std::size_t>(j)];
          const int own = model.planePoint(x, j);
          const double r = normal.dot(x - q);
          const auto o = static_cast<std::size_t>(own);
          const double r_own = model.normals()[o].dot(x - model.points_mm()[o]);
          const double w = registration::robustWeight(registration::RobustKernel::kTukey, r, 1.0);
          Eigen::Matrix<double, 6, 1> J;
          J.head<3>() = x.cross(normal);
          J.tail<3>() = normal;
          H += w * J * J.transpose();
          g += w * J * r_own;
          ++gated;
          wrong_face += own != j;
        }
        const Eigen::Matrix<double, 6, 1> xi = -H.ldlt().solve(g);
        Eigen::Isometry3d step = Eigen::Isometry3d::Identity();
        if (xi.head<3>().norm() > 0)
          step.linear() = Eigen::AngleAxisd(xi.head<3>().norm(), xi.head<3>().normalized()).toRotationMatrix();
        step.translation() = xi.tail<3>();
        apps::PoseMeasurement corrected = from_cloud;
        corrected.T_base_object = (step * T_model_base).inverse();
        std::printf("    %-22s %ld of %ld gated points matched to another face's sample\n",
                    "edges", wrong_face, gated);
        printPoseError("own-face GN step", corrected, sweep.plan.T_base_object);
      }
      printPoseError("pose from true points", measurer.measure(true_points, viewpoint),
                     sweep.plan.T_base_object);
      printPoseError("true points, ICP only",
                     measurer.measure(true_points, viewpoint, sweep.plan.T_base_object),
                     sweep.plan.T_base_object);
    }
  }
  return 0;
}
