#include "apps/experiment/pose_experiment.hpp"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>
#include <limits>
#include <mutex>
#include <optional>

#include "apps/experiment/twin_scan_source.hpp"
#include "calib/pose.hpp"
#include "pipeline/frame_pipeline.hpp"
#include "pipeline/point_cloud.hpp"
#include "registration/registration_model.hpp"
#include "sim/random.hpp"

namespace lscan::experiment {
namespace {

constexpr std::uint64_t kStreamPosition = 201;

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
                                    const PoseExperimentOptions& options) {
  PositionMeasurement m;
  m.position = position;
  m.platform_angle_rad = degToRad(spec.platform_angle_deg);
  const auto t0 = std::chrono::steady_clock::now();
  const TwinSweep sweep = planTwinSweep(scenario, spec, seed);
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
                        sensor, frame_pipeline, measurer, options);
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
  result.complete = registered == count && static_cast<int>(result.trials.size()) == count - 1;
  if (!result.complete && result.reason.empty()) result.reason = "no trial measured";
  result.seconds = secondsSince(t0);
  return result;
}

}  // namespace lscan::experiment
