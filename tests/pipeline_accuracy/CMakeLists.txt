# The per-frame stages against the twin's truth: accuracy of the points, reflection removal and
# true-point loss of the profile filter, the cloud filter on known outliers (and against PCL's
# own outlier-removal classes, from libpcl_filters).
set(CMAKE_DISABLE_FIND_PACKAGE_VTK TRUE)
find_package(PCL 1.13 REQUIRED COMPONENTS common kdtree search filters)
lscan_add_test(test_pipeline_accuracy
  SOURCES pipeline_accuracy_test.cpp cloud_filter_test.cpp
  LIBS lscan::pipeline lscan::sim lscan::calib ${PCL_LIBRARIES})
target_include_directories(test_pipeline_accuracy SYSTEM PRIVATE ${PCL_INCLUDE_DIRS})
target_compile_definitions(test_pipeline_accuracy PRIVATE ${PCL_DEFINITIONS})
