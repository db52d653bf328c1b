# lscan run, the production line: the scan signal, line.yaml, the calibration limits, the live twin
# cell, the first sweep's part detector, the measurement workspace, and the command end to end
# (on-site calibration, poses against the twin's truth, SIGTERM, bad inputs).
lscan_add_test(test_line
  SOURCES scan_signal_test.cpp line_config_test.cpp line_calibration_test.cpp live_cell_test.cpp
          run_cli_test.cpp part_swept_detector_test.cpp measurement_workspace_test.cpp
  LIBS lscan::line
  LABELS line tsan)
target_compile_definitions(test_line PRIVATE LSCAN_BIN="$<TARGET_FILE:lscan>")
add_dependencies(test_line lscan)
