# The per-frame stages against the twin's truth: accuracy of the points, reflection removal and
# true-point loss of the profile filter, the cloud filter on known outliers.
lscan_add_test(test_pipeline_accuracy
  SOURCES pipeline_accuracy_test.cpp cloud_filter_test.cpp
  LIBS lscan::pipeline lscan::sim lscan::calib)
