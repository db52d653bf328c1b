lscan_add_test(test_calib_model
  SOURCES pose_test.cpp camera_model_test.cpp laser_plane_test.cpp triangulation_test.cpp
  LIBS lscan::calib ${OpenCV_LIBS})
# OpenCV only for cross-checks (cv::projectPoints, cv::undistortPoints).
target_include_directories(test_calib_model SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
