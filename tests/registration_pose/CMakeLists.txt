# lscan::pose (apps/pose_measurement, pose_file, cloud_input): the support-plane crop, the unit
# check, pose measurement of twin-like scenes, wrong objects, pose.yaml and cloud file input.
lscan_add_test(test_registration_pose
  SOURCES pose_measurement_test.cpp pose_file_test.cpp cloud_input_test.cpp pose_covariance_test.cpp
          scene_handling_test.cpp
  LIBS lscan::pose lscan::pipeline lscan::registration)
