# The calibration stage end to end on datasets rendered by the digital twin (truth known).
lscan_add_test(test_calibration_stage
  SOURCES calibration_stage_test.cpp eye_to_hand_stage_test.cpp
  LIBS lscan::pipeline lscan::sim lscan::calib ${OpenCV_LIBS})
target_include_directories(test_calibration_stage SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
