#include "apps/experiment/scene_experiment.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <map>
#include <memory>
#include <mutex>
#include <sstream>

#include "apps/cli_common.hpp"
#include "apps/experiment/twin_scan_source.hpp"
#include "calib/input_error.hpp"
#include "calib/pose.hpp"
#include "pipeline/frame_pipeline.hpp"
#include "pipeline/point_cloud.hpp"
#include "registration/mesh.hpp"
#include "registration/model_symmetry.hpp"
#include "sim/part_models.hpp"
#include "sim/random.hpp"

namespace lscan::experiment {
namespace {

constexpr std::uint64_t kStreamScene = 301;

registration::TriangleMesh toTriangleMesh(const sim::Mesh& m) {
  registration::TriangleMesh t;
  t.vertices_mm = m.vertices_mm;
  t.faces = m.faces;
  return t;
}

Eigen::Vector3d meanCameraPosition(const TwinSweep& sweep, const calib::SensorModel& sensor) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const calib::RobotSample& r : sweep.robot) {
    sum += (r.T_base_end * sensor.T_end_cam).translation();
  }
  return sum / static_cast<double>(std::max<std::size_t>(1, sweep.robot.size()));
}

std::string fmt(const char* format, double v) {
  char buf[64];
  std::snprintf(buf, sizeof buf, format, v);
  return buf;
}

}  // namespace

std::vector<SceneKind> standardSceneKinds() {
  std::vector<SceneKind> kinds;
  const auto add = [&](std::string name, std::string description, sim::ScanScene scene,
                       bool must) {
    kinds.push_back({std::move(name), std::move(description), scene, must});
  };
  sim::ScanScene s;
  add("platform", "prism alone on the whole platform, swept from before to after it", s, true);

  s = {};
  s.support = sim::SupportKind::kBelt;
  s.belt_width_mm = 30.0;
  s.sweep_start_mm = -20.0;
  s.sweep_length_mm = 80.0;
  add("belt-start-on-part",
      "prism on a 30 mm belt (narrower than the prism), the sweep starting on the prism 20 mm "
      "before its centre: the support seen behind it only",
      s, true);

  s = {};
  s.part = sim::PartKind::kBox;
  s.support = sim::SupportKind::kBelt;
  s.belt_width_mm = 30.0;
  add("belt-box", "box on a 30 mm belt: the support seen in front of and behind it only", s,
      true);

  s = {};
  s.part = sim::PartKind::kBracket;
  s.support = sim::SupportKind::kPalletEdge;
  s.pallet_edge_mm = 10.0;
  add("pallet-edge", "bracket overhanging a pallet's edge: the support seen on one side", s,
      true);

  s = {};
  s.clamps = 2;
  add("clamps", "prism with two clamp blocks touching it", s, true);

  s = {};
  s.part = sim::PartKind::kBox;
  s.neighbour = true;
  s.clamps = 1;
  add("neighbour", "box with a clamp and a cylinder 10 mm beside it", s, true);

  s = {};
  s.sweep_start_mm = -12.0;
  s.sweep_length_mm = 70.0;
  add("cut-by-sweep", "prism, the sweep starting 12 mm before its centre (a third of it unseen)",
      s, true);

  s = {};
  s.line_length_mm = 100.0;
  s.part_offset_x_mm = 32.0;
  add("line-end", "prism partly beyond the end of a 100 mm laser line", s, true);

  s = {};
  s.part_present = false;
  s.clamps = 2;
  s.neighbour = true;
  add("clutter-only", "no part: clamps and a cylinder only (must be refused)", s, false);

  s = {};
  s.sweep_start_mm = -40.0;
  s.sweep_length_mm = 14.0;
  add("sliver", "prism, the sweep crossing only its edge (must be refused)", s, false);

  s = {};
  s.part = sim::PartKind::kCylinder;
  add("cylinder",
      "cylinder: symmetric, its pose is measured up to the rotation about its axis (named as the "
      "free axis)",
      s, true);
  return kinds;
}

SceneExperimentResult runSceneExperiment(const sim::Scenario& scenario,
                                         const calib::SensorModel& sensor,
                                         const std::vector<SceneKind>& kinds,
                                         const SceneExperimentOptions& options,
                                         const SceneProgress& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  SceneExperimentResult result;
  result.kinds = kinds;
  // One measurer per part model (prepared once).
  std::map<sim::PartKind, std::unique_ptr<apps::PoseMeasurer>> measurers;
  for (const SceneKind& k : kinds) {
    auto& m = measurers[k.scene.part];
    if (!m) {
      m = std::make_unique<apps::PoseMeasurer>(toTriangleMesh(sim::partMesh(k.scene.part)),
                                               std::string("<") +
                                                   sim::partKindName(k.scene.part) + " model>",
                                               options.measurement);
    }
  }
  pipeline::FramePipelineOptions pipeline_options;
  pipeline_options.execution = pipeline::Execution::kSerial;
  const pipeline::FramePipeline frame_pipeline(sensor, pipeline_options);

  const int poses = std::max(1, options.poses);
  const int total = static_cast<int>(kinds.size()) * poses;
  result.trials.resize(static_cast<std::size_t>(total));
  std::mutex progress_mutex;
  int done = 0;
  tbb::parallel_for(0, total, [&](int index) {
    SceneTrial& t = result.trials[static_cast<std::size_t>(index)];
    t.kind = index / poses;
    t.pose = index % poses;
    const SceneKind& kind = kinds[static_cast<std::size_t>(t.kind)];
    sim::ScanSpec spec = scenario.scan;
    spec.sweep_speed_mm_s = options.sweep_speed_mm_s;
    // Angles spread over the turn, offset per kind so that kinds do not share them.
    spec.platform_angle_deg = 17.0 + 360.0 * t.pose / poses + 7.0 * t.kind;
    t.platform_angle_rad = degToRad(spec.platform_angle_deg);
    const std::uint64_t seed =
        sim::deriveSeed(options.seed, kStreamScene, static_cast<std::uint64_t>(index));
    const TwinSweep sweep = planTwinSweep(scenario, spec, seed, kind.scene);
    t.T_base_object_true = sweep.plan.T_base_object;
    if (!sweep.plan.valid) {
      t.reason = "sweep: " + sweep.plan.reason;
    } else {
      TwinScanSource source(sweep);
      const pipeline::RobotTrajectory trajectory(sweep.robot, spec.robot_clock_offset_ns,
                                                 frame_pipeline.options().pose);
      pipeline::PointCloud cloud;
      frame_pipeline.run(source, trajectory, cloud);
      t.cloud_points = static_cast<long>(cloud.size());
      const auto t1 = std::chrono::steady_clock::now();
      const apps::PoseMeasurement m = measurers.at(kind.scene.part)
                                          ->measure(cloud.points_base_mm,
                                                    meanCameraPosition(sweep, sensor));
      t.registration_seconds =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - t1).count();
      t.registered = m.registered;
      t.reason = m.reason;
      t.fitness = m.icp.fitness;
      t.coverage = m.coverage.share();
      t.seen_share = m.coverage.seen_share();
      t.weak_share = m.icp.weak_share;
      t.condition_ratio = m.icp.condition_ratio;
      t.runner_up = m.runner_up_fitness;
      t.symmetry = m.symmetry.name();
      if (m.registered) {
        // Against the truth up to the part's symmetry (the same as poseDifference without one).
        const registration::SymmetricDifference d = registration::differenceUpToSymmetry(
            m.symmetry, m.T_base_object, t.T_base_object_true, Eigen::Vector3d::Zero());
        t.translation_error_mm = d.translation_mm;
        t.rotation_error_rad = d.rotation_rad;
        t.wrong = !kind.scene.part_present ||
                  d.translation_mm > options.wrong_translation_mm ||
                  d.rotation_rad > options.wrong_rotation_rad;
      }
    }
    if (progress) {
      const std::lock_guard<std::mutex> lock(progress_mutex);
      progress(++done, total);
    }
  });

  int must_trials = 0, must_registered = 0, right = 0;
  for (std::size_t k = 0; k < kinds.size(); ++k) {
    SceneKindSummary s;
    s.name = kinds[k].name;
    s.must_register = kinds[k].must_register;
    int right_here = 0;
    for (const SceneTrial& t : result.trials) {
      if (t.kind != static_cast<int>(k)) continue;
      ++s.trials;
      s.registered += t.registered;
      s.wrong += t.wrong;
      if (t.registered && !t.wrong) {
        ++right_here;
        s.mean_translation_mm += t.translation_error_mm;
        s.mean_rotation_rad += t.rotation_error_rad;
        s.max_translation_mm = std::max(s.max_translation_mm, t.translation_error_mm);
        s.max_rotation_rad = std::max(s.max_rotation_rad, t.rotation_error_rad);
      }
    }
    if (s.must_register) {
      must_trials += s.trials;
      must_registered += s.registered - s.wrong;
      result.mean_translation_mm += s.mean_translation_mm;
      result.mean_rotation_rad += s.mean_rotation_rad;
      right += right_here;
    }
    if (right_here > 0) {
      s.mean_translation_mm /= right_here;
      s.mean_rotation_rad /= right_here;
    }
    result.wrong += s.wrong;
    result.summaries.push_back(s);
  }
  if (right > 0) {
    result.mean_translation_mm /= right;
    result.mean_rotation_rad /= right;
  }
  result.registered_share =
      must_trials > 0 ? static_cast<double>(must_registered) / must_trials : 0.0;
  result.seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  return result;
}

std::string sceneExperimentText(const SceneExperimentResult& r) {
  std::ostringstream out;
  out << "scene                must   trials  registered  wrong  mean Trans-E  mean Rot   max "
         "Trans-E  max Rot\n";
  for (const SceneKindSummary& s : r.summaries) {
    char line[256];
    std::snprintf(line, sizeof line, "%-20s %-8s %4d  %6d      %4d   %8.4f mm  %7.4f deg  %7.4f mm  %7.4f deg\n",
                  s.name.c_str(), s.must_register ? "register" : "refuse", s.trials,
                  s.registered, s.wrong, s.mean_translation_mm, radToDeg(s.mean_rotation_rad),
                  s.max_translation_mm, radToDeg(s.max_rotation_rad));
    out << line;
  }
  out << "registered (where the seen part fixes the pose): " << fmt("%.1f", 100 * r.registered_share)
      << " %, mean Trans-E " << fmt("%.4f", r.mean_translation_mm) << " mm, mean Rot "
      << fmt("%.4f", radToDeg(r.mean_rotation_rad)) << " deg; wrong poses: " << r.wrong
      << " (over every scene); " << fmt("%.1f", r.seconds) << " s\n";
  // Why the trials that must register did not.
  for (const SceneTrial& t : r.trials) {
    const SceneKind& k = r.kinds[static_cast<std::size_t>(t.kind)];
    if (t.wrong || (k.must_register && !t.registered)) {
      out << "  " << k.name << " #" << t.pose << " (platform "
          << fmt("%.0f", radToDeg(t.platform_angle_rad)) << " deg): "
          << (t.wrong ? "WRONG pose, " + fmt("%.3f", t.translation_error_mm) + " mm / " +
                            fmt("%.3f", radToDeg(t.rotation_error_rad)) + " deg"
                      : "not registered: " + t.reason)
          << " (fitness " << fmt("%.3f", t.fitness) << ", coverage " << fmt("%.3f", t.coverage)
          << ")\n";
    }
  }
  return out.str();
}

std::string sceneExperimentJson(const SceneExperimentResult& r) {
  std::ostringstream j;
  j.precision(8);
  j << "{\"scenes\": [";
  for (std::size_t k = 0; k < r.summaries.size(); ++k) {
    const SceneKindSummary& s = r.summaries[k];
    j << (k ? ", " : "") << "{\"name\": \"" << apps::jsonEscape(s.name)
      << "\", \"description\": \"" << apps::jsonEscape(r.kinds[k].description)
      << "\", \"must_register\": " << (s.must_register ? "true" : "false")
      << ", \"trials\": " << s.trials << ", \"registered\": " << s.registered
      << ", \"wrong\": " << s.wrong << ", \"mean_translation_mm\": " << s.mean_translation_mm
      << ", \"mean_rotation_deg\": " << radToDeg(s.mean_rotation_rad)
      << ", \"max_translation_mm\": " << s.max_translation_mm
      << ", \"max_rotation_deg\": " << radToDeg(s.max_rotation_rad) << "}";
  }
  j << "], \"trials\": [";
  for (std::size_t i = 0; i < r.trials.size(); ++i) {
    const SceneTrial& t = r.trials[i];
    j << (i ? ", " : "") << "{\"scene\": \""
      << apps::jsonEscape(r.kinds[static_cast<std::size_t>(t.kind)].name)
      << "\", \"pose\": " << t.pose
      << ", \"platform_angle_deg\": " << radToDeg(t.platform_angle_rad)
      << ", \"registered\": " << (t.registered ? "true" : "false")
      << ", \"wrong\": " << (t.wrong ? "true" : "false")
      << ", \"symmetry\": \"" << t.symmetry << "\"";
    if (t.registered) {
      j << ", \"translation_error_mm\": " << t.translation_error_mm
        << ", \"rotation_error_deg\": " << radToDeg(t.rotation_error_rad);
    } else {
      j << ", \"reason\": \"" << apps::jsonEscape(t.reason) << "\"";
    }
    j << ", \"fitness\": " << t.fitness << ", \"coverage\": " << t.coverage
      << ", \"seen_share\": " << t.seen_share
      << ", \"weak_share\": " << t.weak_share << ", \"condition_ratio\": " << t.condition_ratio
      << ", \"runner_up_score\": " << t.runner_up
      << ", \"cloud_points\": " << t.cloud_points
      << ", \"registration_s\": " << t.registration_seconds << "}";
  }
  j << "], \"registered_share\": " << r.registered_share
    << ", \"mean_translation_mm\": " << r.mean_translation_mm
    << ", \"mean_rotation_deg\": " << radToDeg(r.mean_rotation_rad) << ", \"wrong\": " << r.wrong
    << ", \"seconds\": " << r.seconds << "}";
  return j.str();
}

}  // namespace lscan::experiment
