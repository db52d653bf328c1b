lscan_add_test(test_formats
  SOURCES robot_pose_format_test.cpp csv_table_test.cpp sensor_model_io_test.cpp
          calibration_dataset_test.cpp scan_recording_test.cpp image_test.cpp
  LIBS lscan::calib lscan::version ${OpenCV_LIBS})
target_include_directories(test_formats SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
