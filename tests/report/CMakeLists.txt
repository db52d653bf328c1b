lscan_add_test(test_report
  SOURCES plot_test.cpp html_test.cpp
  LIBS lscan::report opencv_core opencv_imgcodecs)
target_include_directories(test_report SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
