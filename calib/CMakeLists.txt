# lscan::calib — the sensor model (camera, laser plane, hand-eye), pose conversions, the file
# formats (sensor model YAML, calibration dataset, scan recording) and the calibration math.
# Public headers use Eigen only; OpenCV and yaml-cpp stay private.
# lscan::errors — the one exception type of the I/O edge (input_error.hpp), shared by every
# library, including registration, which does not depend on calib.
add_library(lscan_errors input_error.cpp)
add_library(lscan::errors ALIAS lscan_errors)
target_include_directories(lscan_errors PUBLIC ${PROJECT_SOURCE_DIR})
lscan_set_warnings(lscan_errors)

add_library(lscan_calib)
add_library(lscan::calib ALIAS lscan_calib)
target_sources(lscan_calib PRIVATE
  pose.cpp
  robot_pose_format.cpp
  camera_model.cpp
  laser_plane.cpp
  triangulation.cpp
  sensor_model_io.cpp
  detail/opencv_yaml.cpp
  detail/sensor_model_nodes.cpp
  image.cpp
  csv_table.cpp
  calibration_dataset.cpp
  scan_recording.cpp
  # calibration math (issue 4)
  hand_eye.cpp
  eye_to_hand.cpp  # the camera fixed, the board on the flange
  plane_fit.cpp
  camera_calibration.cpp
  camera_file_io.cpp
  charuco_board.cpp  # ChArUco boards (OpenCV aruco)
  joint_refinement.cpp
  dense_solvers.cpp
)
target_include_directories(lscan_calib PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lscan_calib
  PUBLIC Eigen3::Eigen lscan::errors
  PRIVATE ${OpenCV_LIBS} yaml-cpp Ceres::ceres lscan::version)
target_include_directories(lscan_calib SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
lscan_set_warnings(lscan_calib)
target_sources(lscan_calib PRIVATE pose_set_check.cpp)  # pose-set check (issue 4 item 5)
