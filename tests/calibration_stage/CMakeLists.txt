# The calibration stage end to end on datasets rendered by the digital twin (truth known).
lscan_add_test(test_calibration_stage
  SOURCES calibration_stage_test.cpp
  LIBS lscan::pipeline lscan::sim lscan::calib)
