# The clock offset (issue 21 part 1): the estimator on synthetic back-and-forth sweeps with a known
# offset (pipeline/clock_offset.hpp), the twin's sweep kinds and hidden offsets
# (sim/scan_generator.hpp), and `lscan timing` end to end on twin recordings with its bad inputs.
lscan_add_test(test_timing
  SOURCES clock_offset_test.cpp sweep_kinds_test.cpp
  LIBS lscan::pipeline lscan::sim lscan::calib)
add_test(NAME cli.timing_round_trip_and_bad_inputs
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/timing_cli_test.sh $<TARGET_FILE:lscan>)
set_tests_properties(cli.timing_round_trip_and_bad_inputs PROPERTIES TIMEOUT 900 LABELS cli)
