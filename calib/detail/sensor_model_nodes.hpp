#pragma once
/// The sensor model's FileStorage keys, shared by calib/sensor_model_io.cpp and the digital twin's
/// truth.yaml writer. Include ONLY from .cpp files (it pulls in OpenCV).
/// Keys (docs/formats.md, "Sensor model"): image_width, image_height, camera_matrix,
/// distortion_coefficients, laser_plane (when representable), laser_plane_normal,
/// laser_plane_distance_mm, T_end_cam.

#include <opencv2/core/persistence.hpp>
#include <string>

#include "calib/sensor_model.hpp"

namespace lscan::calib {

/// Writes the model's keys into an open FileStorage (at the current map level).
void writeSensorModelNodes(cv::FileStorage& fs, const SensorModel& model);

/// Reads the model's keys from a map node. Throws InputError(file_for_errors, 0, KEY, reason) on a
/// missing key, a malformed or wrong-size matrix, a non-finite value, an unsupported distortion
/// count, a non-rigid T_end_cam or disagreeing plane forms. Missing plane keys or T_end_cam give
/// has_laser_plane / has_hand_eye = false when `require` allows it.
SensorModel readSensorModelNodes(const cv::FileNode& root, const std::string& file_for_errors,
                                 const SensorModelRequirement& require = {});

}  // namespace lscan::calib
