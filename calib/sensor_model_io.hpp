#pragma once
/// The sensor model as OpenCV FileStorage YAML (docs/formats.md, "Sensor model"). The camera keys
/// are those OpenCV's calibration sample writes, so cv::FileStorage and OpenCV tools read our file:
///   image_width, image_height, camera_matrix (3x3), distortion_coefficients (5x1 or 8x1),
///   laser_plane (3x1: l1, l2, l3 of z = l1 x + l2 y + l3; omitted when not representable),
///   laser_plane_normal (3x1), laser_plane_distance_mm, T_end_cam (4x4, mm) — the plane keys and
///   T_end_cam only when the model has them (SensorModel::has_laser_plane, has_hand_eye); a fixed
///   sensor has `mount: eye_to_hand` and T_base_cam (4x4, mm) instead of T_end_cam,
/// and metadata: calibration_date, lscan_version, source, residuals, sigmas, warnings.

#include <filesystem>

#include "calib/sensor_model.hpp"

namespace lscan::calib {

struct LoadedSensorModel {
  SensorModel model;
  CalibrationInfo info;
};

/// Writes atomically (a temporary file beside `path`, then rename). Throws InputError when the
/// file cannot be written.
void writeSensorModel(const std::filesystem::path& path, const SensorModel& model,
                      const CalibrationInfo& info = {});

/// Reads a sensor model. laser_plane_normal + laser_plane_distance_mm win over laser_plane when both
/// are present; they must then agree (to 1e-6). Throws InputError naming the file and the key on a
/// missing key, a matrix of the wrong size, a non-finite value or an invalid rotation. A model
/// without laser plane keys (or without T_end_cam) is read with has_laser_plane (has_hand_eye)
/// false when `require` allows it, and is an error otherwise. An eye_to_hand model is an error
/// naming `mount` unless require.eye_to_hand or !require.hand_eye.
LoadedSensorModel readSensorModel(const std::filesystem::path& path,
                                  const SensorModelRequirement& require = {});

}  // namespace lscan::calib
