lscan_add_test(test_calib_model
  SOURCES pose_test.cpp camera_model_test.cpp laser_plane_test.cpp triangulation_test.cpp
  LIBS lscan::calib)
