# The real cell's inputs on loopback: the clock fit, the robot line stream's parser, UR RTDE
# against the emulator in sim/ (the twin's poses and scan signal), and every robot-stream fault
# caused on purpose (refused, lost, stalled, time going backwards, malformed); line.yaml's camera:
# and robot: sections; `lscan record` round-tripping through `lscan run --source` and `lscan scan`.
lscan_add_test(test_cell_io
  SOURCES clock_fit_test.cpp line_stream_test.cpp rtde_test.cpp robot_link_test.cpp
          device_config_test.cpp record_cli_test.cpp
  LIBS lscan::line lscan::sim
  LABELS cell_io tsan)
target_compile_definitions(test_cell_io PRIVATE LSCAN_BIN="$<TARGET_FILE:lscan>")
add_dependencies(test_cell_io lscan)

# GenicamSource against Aravis' fake GigE Vision camera (arv-fake-gv-camera-0.8 from
# aravis-tools, started by the tests), and a whole line through GigE Vision and RTDE on loopback
# (`lscan simulate cell --serve` and `lscan run`): GVCP's port 3956 on 127.0.0.1 is one per
# machine, so these tests never run at the same time as each other (resource lock "gvcp").
add_executable(test_genicam genicam_test.cpp mono_pixels_test.cpp cell_loopback_test.cpp)
target_precompile_headers(test_genicam REUSE_FROM lscan_test_pch)
target_compile_options(test_genicam PRIVATE ${lscan_test_optimization})
target_link_libraries(test_genicam PRIVATE lscan::line lscan::sim_camera GTest::gtest GTest::gtest_main)
target_include_directories(test_genicam PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_compile_definitions(test_genicam PRIVATE LSCAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}"
                                                LSCAN_BIN="$<TARGET_FILE:lscan>")
add_dependencies(test_genicam lscan)
set_target_properties(test_genicam PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
lscan_set_warnings(test_genicam)
# They also run alone (RUN_SERIAL): the fake camera renders the twin on its own thread, and beside
# another test on two cores a sweep gets a fraction of its frames (in one such run a part of 49
# frames did not converge in ICP's 60 iterations).
gtest_discover_tests(test_genicam DISCOVERY_TIMEOUT 60 DISCOVERY_MODE PRE_TEST
                     PROPERTIES RESOURCE_LOCK gvcp RUN_SERIAL TRUE)
lscan_label_tests(test_genicam LABELS cell_io tsan)
