lscan_add_test(test_pose_set
  SOURCES pose_set_check_test.cpp
  LIBS lscan::calib lscan::sim)
