lscan_add_test(test_frame_pipeline
  SOURCES frame_pipeline_test.cpp point_cloud_io_test.cpp synthetic_scan.cpp
  LIBS lscan::pipeline lscan::calib
  LABELS tsan)
