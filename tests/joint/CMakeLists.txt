lscan_add_test(test_joint_refinement
  SOURCES joint_refinement_test.cpp
  LIBS lscan::calib Ceres::ceres)
