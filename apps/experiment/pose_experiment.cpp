#include "apps/experiment/pose_experiment.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <mutex>
#include <optional>

#include "apps/experiment/twin_scan_source.hpp"
#include "apps/pose_uncertainty.hpp"
#include "calib/pose.hpp"
#include "pipeline/frame_pipeline.hpp"
#include "pipeline/point_cloud.hpp"
#include "registration/registration_model.hpp"
#include "sim/random.hpp"
#include "sim/scan_scene.hpp"

namespace lscan::experiment {
namespace {

constexpr std::uint64_t kStreamPosition = 201;
constexpr std::uint64_t kStreamCoverage = 211;

registration::TriangleMesh toTriangleMesh(const sim::Mesh& m) {
  registration::TriangleMesh t;
  t.vertices_mm = m.vertices_mm;
  t.faces = m.faces;
  return t;
}

/// What a position's covariance needs beyond the sweep.
struct CovarianceSettings {
  registration::RobotPoseNoise robot;
  std::map<std::string, double> calibration_sigmas;
};

double secondsSince(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}

std::string positionFileName(int position) {
  char name[32];
  std::snprintf(name, sizeof name, "position_%02d.ply", position);
  return name;
}

/// Mean camera position of the sweep from the robot stream and the calibrated hand-eye (base
/// frame): where the sensor looked from.
Eigen::Vector3d meanCameraPosition(const TwinSweep& sweep, const calib::SensorModel& sensor) {
  Eigen::Vector3d sum = Eigen::Vector3d::Zero();
  for (const calib::RobotSample& r : sweep.robot) sum += (r.T_base_end * sensor.T_end_cam).translation();
  return sum / static_cast<double>(std::max<std::size_t>(1, sweep.robot.size()));
}

/// One position: sweep -> pipeline -> cloud -> pose measurement.
PositionMeasurement measurePosition(const sim::Scenario& scenario, const sim::ScanSpec& spec,
                                    std::uint64_t seed, int position,
                                    const calib::SensorModel& sensor,
                                    const pipeline::FramePipeline& frame_pipeline,
                                    const apps::PoseMeasurer& measurer,
                                    const PoseExperimentOptions& options,
                                    const CovarianceSettings& covariance,
                                    const sim::ScanScene& scene = {}) {
  PositionMeasurement m;
  m.position = position;
  m.platform_angle_rad = degToRad(spec.platform_angle_deg);
  const auto t0 = std::chrono::steady_clock::now();
  const TwinSweep sweep = planTwinSweep(scenario, spec, seed, scene);
  m.T_base_object_true = sweep.plan.T_base_object;
  if (!sweep.plan.valid) {
    m.reason = "sweep: " + sweep.plan.reason;
    return m;
  }
  TwinScanSource source(sweep);
  const pipeline::RobotTrajectory trajectory(sweep.robot, spec.robot_clock_offset_ns,
                                             frame_pipeline.options().pose);
  pipeline::PointCloud cloud;
  const pipeline::FramePipelineStats stats = frame_pipeline.run(source, trajectory, cloud);
  m.frames = stats.frames;
  m.cloud_points = static_cast<long>(cloud.size());
  m.scan_seconds = secondsSince(t0);
  if (!options.clouds_directory.empty()) {
    m.cloud_file = options.clouds_directory / positionFileName(position);
    pipeline::writePointCloud(m.cloud_file, cloud, pipeline::CloudFormat::kPly);
  }
  if (cloud.empty()) {
    m.reason = "frame pipeline: the cloud is empty (" + std::to_string(stats.frames) + " frames)";
    return m;
  }

  const auto t1 = std::chrono::steady_clock::now();
  const Eigen::Vector3d viewpoint = meanCameraPosition(sweep, sensor);
  m.measurement = measurer.measure(cloud.points_base_mm, viewpoint);
  m.registration_seconds = secondsSince(t1);
  m.registered = m.measurement.registered;
  if (!m.registered) {
    m.reason = "registration: " + m.measurement.reason;
    return m;
  }
  m.T_base_object = m.measurement.T_base_object;
  {
    // Each frame's flange pose as the pipeline mapped it (the reported stream, interpolated).
    std::vector<Eigen::Isometry3d> T_base_end(sweep.plan.frame_t_ns.size(),
                                              Eigen::Isometry3d::Identity());
    for (std::size_t f = 0; f < T_base_end.size(); ++f) {
      const pipeline::InterpolatedPose pose = trajectory.at(sweep.plan.frame_t_ns[f]);
      if (pose.status == pipeline::PoseQueryStatus::kOk) T_base_end[f] = pose.T_base_end;
    }
    apps::PoseUncertaintyInput input;
    input.points_base_mm = cloud.points_base_mm;
    input.frame = cloud.frame;
    input.line = cloud.line;
    input.T_base_end_by_frame = T_base_end;
    input.frame_t_ns = sweep.plan.frame_t_ns;
    input.viewpoint_base_mm = viewpoint;
    input.sensor = &sensor;
    input.sigmas = covariance.calibration_sigmas;
    input.robot = covariance.robot;
    m.covariance =
        apps::measurementCovariance(measurer, options.measurement, m.measurement, input);
  }
  if (!options.keep_object_points) return m;
  std::vector<Eigen::Vector3d> points = cloud.points_base_mm;
  apps::cropSupportPlane(points, viewpoint, options.measurement.support);
  const Eigen::Isometry3d T_object_base = m.T_base_object.inverse();
  const registration::RegistrationModel& model = measurer.model();
  m.object_points_object_mm.reserve(points.size());
  m.object_distances_mm.reserve(points.size());
  for (const Eigen::Vector3d& p : points) {
    const Eigen::Vector3d q = T_object_base * p;
    const int nearest = model.closestPoint(q);
    m.object_points_object_mm.push_back(q);
    m.object_distances_mm.push_back(nearest < 0 ? std::numeric_limits<double>::quiet_NaN()
                                                : (model.points_mm()[nearest] - q).norm());
  }
  return m;
}

}  // namespace

registration::RobotPoseNoise twinRobotPoseNoise(const sim::Scenario& scenario) {
  registration::RobotPoseNoise noise;
  if (scenario.imaging.noise_free) return noise;
  noise.drift_translation_sigma_mm = scenario.scan.robot_drift_mm / std::sqrt(2.0);
  noise.drift_rotation_sigma_rad = degToRad(scenario.scan.robot_drift_deg) / std::sqrt(2.0);
  noise.drift_period_s = scenario.scan.robot_drift_period_s;
  noise.jitter_translation_sigma_mm = scenario.scan.robot_jitter_mm;
  noise.jitter_rotation_sigma_rad = degToRad(scenario.scan.robot_jitter_deg);
  return noise;
}

void addCoverageCase(CoverageTable& table, const registration::Vector6d& error,
                     const registration::Vector6d& sigma) {
  ++table.cases;
  bool all = true;
  for (int a = 0; a < 6; ++a) {
    const bool in = std::abs(error(a)) <= 2.0 * sigma(a);
    table.inside[static_cast<std::size_t>(a)] += in;
    all = all && in;
  }
  table.inside_all += all;
}

void finishCoverage(CoverageTable& table, std::span<const registration::Vector6d> errors,
                    std::span<const registration::Vector6d> sigmas) {
  if (table.cases <= 0) return;
  for (std::size_t a = 0; a < 6; ++a) {
    table.share[a] = static_cast<double>(table.inside[a]) / table.cases;
    double z2 = 0.0;
    std::vector<double> s;
    for (std::size_t k = 0; k < errors.size(); ++k) {
      const double sa = sigmas[k](static_cast<int>(a));
      z2 += sa > 0.0 ? std::pow(errors[k](static_cast<int>(a)) / sa, 2)
                     : std::numeric_limits<double>::infinity();
      s.push_back(sa);
    }
    table.rms_z[a] = std::sqrt(z2 / static_cast<double>(std::max<std::size_t>(1, errors.size())));
    if (!s.empty()) {
      std::nth_element(s.begin(), s.begin() + static_cast<std::ptrdiff_t>(s.size() / 2), s.end());
      table.median_sigma[a] = s[s.size() / 2];
    }
  }
}

CoverageTable coverageOf(std::span<const PositionMeasurement> positions) {
  CoverageTable table;
  std::vector<registration::Vector6d> errors, sigmas;
  for (const PositionMeasurement& p : positions) {
    if (!p.registered || !p.covariance.valid) continue;
    errors.push_back(registration::poseErrorVector(p.T_base_object, p.T_base_object_true));
    sigmas.push_back(p.covariance.sigma);
    addCoverageCase(table, errors.back(), sigmas.back());
  }
  finishCoverage(table, errors, sigmas);
  return table;
}

std::vector<RelativeTrial> compareConsecutivePositions(
    std::span<const PositionMeasurement> positions) {
  std::vector<RelativeTrial> trials;
  for (std::size_t k = 0; k + 1 < positions.size(); ++k) {
    const PositionMeasurement& a = positions[k];
    const PositionMeasurement& b = positions[k + 1];
    if (!a.registered || !b.registered) continue;
    RelativeTrial t;
    t.position_a = a.position;
    t.position_b = b.position;
    t.T_a_b_measured = registration::relativePose(a.T_base_object, b.T_base_object);
    t.T_a_b_true = registration::relativePose(a.T_base_object_true, b.T_base_object_true);
    t.error = registration::relativePoseError(t.T_a_b_measured, t.T_a_b_true);
    trials.push_back(t);
  }
  return trials;
}

PoseExperimentResult runPoseExperiment(const sim::Scenario& scenario,
                                       const calib::SensorModel& sensor,
                                       const registration::TriangleMesh& object_model,
                                       const PoseExperimentOptions& options,
                                       const PositionProgress& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  PoseExperimentResult result;
  result.trials_requested = options.trials;
  const int count = std::max(0, options.trials) + 1;

  const apps::PoseMeasurer measurer(object_model, options.model_file, options.measurement);

  // One pipeline for all positions (its ray table is built once); each position runs it serially
  // and the positions run in parallel.
  pipeline::FramePipelineOptions pipeline_options;
  pipeline_options.execution = pipeline::Execution::kSerial;
  const pipeline::FramePipeline frame_pipeline(sensor, pipeline_options);

  const CovarianceSettings covariance{options.robot_noise.value_or(twinRobotPoseNoise(scenario)),
                                      options.calibration_sigmas};
  const double start_rad = std::isnan(options.start_angle_rad)
                               ? degToRad(scenario.scan.platform_angle_deg)
                               : options.start_angle_rad;
  result.positions.resize(count);
  std::mutex progress_mutex;
  int done = 0;
  tbb::parallel_for(0, count, [&](int k) {
    sim::ScanSpec spec = scenario.scan;
    spec.platform_angle_deg = radToDeg(start_rad + k * options.step_rad);
    if (options.sweep_speed_mm_s > 0) spec.sweep_speed_mm_s = options.sweep_speed_mm_s;
    result.positions[k] =
        measurePosition(scenario, spec, sim::deriveSeed(options.seed, kStreamPosition, k), k,
                        sensor, frame_pipeline, measurer, options, covariance);
    if (progress) {
      const std::lock_guard<std::mutex> lock(progress_mutex);
      progress(++done, count);
    }
  });

  result.trials = compareConsecutivePositions(result.positions);
  std::vector<registration::RelativePoseError> errors;
  for (const RelativeTrial& t : result.trials) errors.push_back(t.error);
  result.summary = registration::summarizeRelativePoseErrors(errors);

  int registered = 0;
  for (const PositionMeasurement& p : result.positions) {
    if (!p.registered) {
      if (result.reason.empty()) {
        result.reason = "position " + std::to_string(p.position) + ": " + p.reason;
      }
      continue;
    }
    const PoseDifference d = poseDifference(p.T_base_object, p.T_base_object_true);
    result.mean_absolute_translation_mm += d.translation_mm;
    result.mean_absolute_rotation_rad += d.rotation_rad;
    result.max_absolute_translation_mm = std::max(result.max_absolute_translation_mm,
                                                  d.translation_mm);
    result.max_absolute_rotation_rad = std::max(result.max_absolute_rotation_rad, d.rotation_rad);
    ++registered;
  }
  if (registered > 0) {
    result.mean_absolute_translation_mm /= registered;
    result.mean_absolute_rotation_rad /= registered;
  }
  result.coverage = coverageOf(result.positions);
  result.complete = registered == count && static_cast<int>(result.trials.size()) == count - 1;
  if (!result.complete && result.reason.empty()) result.reason = "no trial measured";
  result.seconds = secondsSince(t0);
  return result;
}

CoverageBenchResult runCoverageBench(const sim::Scenario& scenario,
                                     const calib::SensorModel& sensor,
                                     const CoverageBenchOptions& options,
                                     const PositionProgress& progress) {
  const auto t0 = std::chrono::steady_clock::now();
  CoverageBenchResult result;
  result.robot_noise = options.robot_noise.value_or(twinRobotPoseNoise(scenario));
  const CovarianceSettings covariance{result.robot_noise, options.calibration_sigmas};
  PoseExperimentOptions position_options;
  position_options.measurement = options.measurement;
  std::map<sim::PartKind, std::unique_ptr<apps::PoseMeasurer>> measurers;
  for (const sim::PartKind part : options.parts) {
    auto& m = measurers[part];
    if (!m) {
      m = std::make_unique<apps::PoseMeasurer>(toTriangleMesh(sim::partMesh(part)),
                                               std::string("<") + sim::partKindName(part) +
                                                   " model>",
                                               options.measurement);
    }
  }
  pipeline::FramePipelineOptions pipeline_options;
  pipeline_options.execution = pipeline::Execution::kSerial;
  const pipeline::FramePipeline frame_pipeline(sensor, pipeline_options);

  const int angles = std::max(1, options.angles), seeds = std::max(1, options.seeds);
  const int per_part = angles * seeds;
  const int total = static_cast<int>(options.parts.size()) * per_part;
  result.cases.resize(static_cast<std::size_t>(total));
  std::mutex progress_mutex;
  int done = 0;
  tbb::parallel_for(0, total, [&](int index) {
    CoverageCase& c = result.cases[static_cast<std::size_t>(index)];
    c.part = options.parts[static_cast<std::size_t>(index / per_part)];
    const int within = index % per_part;
    const int angle = within / seeds;
    c.seed_index = within % seeds;
    sim::ScanSpec spec = scenario.scan;
    if (options.sweep_speed_mm_s > 0) spec.sweep_speed_mm_s = options.sweep_speed_mm_s;
    // Angles spread over the turn, offset per seed so that no two scans share one.
    spec.platform_angle_deg = 11.0 + 360.0 * (angle + c.seed_index / static_cast<double>(seeds)) /
                                         angles;
    sim::ScanScene scene;
    scene.part = c.part;
    c.measurement = measurePosition(
        scenario, spec, sim::deriveSeed(options.seed, kStreamCoverage, static_cast<std::uint64_t>(index)),
        index, sensor, frame_pipeline, *measurers.at(c.part), position_options, covariance, scene);
    if (progress) {
      const std::lock_guard<std::mutex> lock(progress_mutex);
      progress(++done, total);
    }
  });
  std::vector<PositionMeasurement> all;
  for (const CoverageCase& c : result.cases) {
    all.push_back(c.measurement);
    result.not_registered += !c.measurement.registered;
  }
  result.table = coverageOf(all);
  for (const sim::PartKind part : options.parts) {
    std::vector<PositionMeasurement> of_part;
    for (const CoverageCase& c : result.cases)
      if (c.part == part) of_part.push_back(c.measurement);
    result.per_part.emplace_back(part, coverageOf(of_part));
  }
  result.seconds = secondsSince(t0);
  return result;
}

}  // namespace lscan::experiment
