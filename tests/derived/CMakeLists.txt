lscan_add_test(test_derived
  SOURCES derived_constants_test.cpp
  LIBS lscan::sim lscan::calib lscan::pipeline ${OpenCV_LIBS})
target_include_directories(test_derived SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
