lscan_add_test(test_calibration
  SOURCES hand_eye_test.cpp eye_to_hand_test.cpp plane_fit_test.cpp camera_calibration_test.cpp
  LIBS lscan::calib ${OpenCV_LIBS})
target_include_directories(test_calibration SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
