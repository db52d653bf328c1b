#include "apps/scan_to_cloud.hpp"

#include <string>

#include "apps/cli_common.hpp"
#include "calib/input_error.hpp"

namespace lscan::apps {

ScanToCloudResult scanToCloud(const calib::LoadedSensorModel& model,
                              const std::filesystem::path& calib_path,
                              const calib::ScanRecording& recording,
                              const ScanToCloudOptions& options) {
  const calib::CameraModel& camera = model.model.camera;
  if (camera.width != recording.info.width || camera.height != recording.info.height) {
    throw InputError(calib_path.string(), 0, "image_width",
                     "the model's camera is " + std::to_string(camera.width) + "x" +
                         std::to_string(camera.height) + " but the recording's frames are " +
                         std::to_string(recording.info.width) + "x" +
                         std::to_string(recording.info.height));
  }
  ScanToCloudResult result;
  const pipeline::FramePipeline frame_pipeline(model.model, options.pipeline);
  const pipeline::RobotTrajectory trajectory(recording.robot, recording.info.robot_clock_offset_ns,
                                             options.pipeline.pose);
  pipeline::RecordingSource source(recording);
  ProgressBar bar("scan", recording.info.frame_count, !options.show_progress);
  result.stats = frame_pipeline.run(source, trajectory, result.cloud,
                                    [&bar](long done) { bar.update(done); });
  bar.finish();
  // The cloud filter's neighbour searches run on the pipeline's threads (one for --serial).
  pipeline::CloudFilterOptions cloud_filter = options.cloud_filter;
  cloud_filter.threads = options.pipeline.execution == pipeline::Execution::kSerial
                             ? 1
                             : options.pipeline.threads;
  result.cloud_filter = pipeline::filterCloud(result.cloud, cloud_filter);
  for (const calib::RobotSample& s : recording.robot) {
    // A fixed sensor: the camera in the cloud's (flange) frame at each sample.
    const Eigen::Isometry3d T_cloud_cam = model.model.mount == calib::Mount::kEyeToHand
                                              ? s.T_base_end.inverse() * model.model.T_base_cam
                                              : s.T_base_end * model.model.T_end_cam;
    result.mean_camera_base_mm += T_cloud_cam.translation();
  }
  if (!recording.robot.empty()) {
    result.mean_camera_base_mm /= static_cast<double>(recording.robot.size());
  }
  return result;
}

}  // namespace lscan::apps
