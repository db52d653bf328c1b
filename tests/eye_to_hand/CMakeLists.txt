# Eye-to-hand outside the calibration math: the mount in the files (sensor model, dataset.yaml),
# and a fixed sensor over a part the robot carries: a twin recording through `lscan scan`, the
# cloud in the flange frame against the drawn stripe's truth.
lscan_add_test(test_eye_to_hand
  SOURCES eye_to_hand_scan_test.cpp eye_to_hand_formats_test.cpp
  LIBS lscan::sim lscan::calib)
target_compile_definitions(test_eye_to_hand PRIVATE LSCAN_BIN="$<TARGET_FILE:lscan>")
add_dependencies(test_eye_to_hand lscan)
