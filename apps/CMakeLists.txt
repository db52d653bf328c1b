# The one binary, build/bin/lscan, with one source file per subcommand.
# lscan::cli_common — what every command shares (ProgressBar, jsonEscape, number formatting,
# atomic output files): one library for the executable, lscan::experiment and the tests.
add_library(lscan_cli_common STATIC cli_common.cpp)
add_library(lscan::cli_common ALIAS lscan_cli_common)
target_include_directories(lscan_cli_common PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lscan_cli_common PUBLIC lscan::errors)
lscan_set_warnings(lscan_cli_common)

add_executable(lscan
  main.cpp
  cmd_info.cpp
  cmd_poses.cpp
  cmd_simulate.cpp
  cmd_calibrate.cpp
  cmd_scan.cpp
  cmd_compare.cpp
  cmd_verify.cpp
)
target_link_libraries(lscan PRIVATE lscan::calib lscan::pipeline lscan::registration lscan::sim
                                    lscan::version lscan::cli_common CLI11::CLI11)
lscan_set_warnings(lscan)
# CLI11 is header-only and every command includes it: parsed once (README, "Build time").
target_precompile_headers(lscan PRIVATE <CLI/CLI.hpp> <Eigen/Core> <Eigen/Geometry> <filesystem>
                                        <iostream> <string> <vector>)
set_target_properties(lscan PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 9)

# lscan::report — PNG plots (OpenCV drawing, private) and a tiny HTML page builder for reports.
add_library(lscan_report report/plot.cpp report/html.cpp)
add_library(lscan::report ALIAS lscan_report)
target_include_directories(lscan_report PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lscan_report PUBLIC lscan::errors PRIVATE opencv_core opencv_imgproc opencv_imgcodecs)
target_include_directories(lscan_report SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
lscan_set_warnings(lscan_report)
target_link_libraries(lscan PRIVATE lscan::report)
# lscan::app_config — config/pipeline.yaml and config/registration.yaml read into the option structs
# (apps/config/; yaml-cpp private), and `lscan config show`.
add_library(lscan_app_config config/config_entry.cpp config/pipeline_config.cpp config/registration_config.cpp)
add_library(lscan::app_config ALIAS lscan_app_config)
target_include_directories(lscan_app_config PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lscan_app_config PUBLIC lscan::pipeline lscan::registration PRIVATE yaml-cpp)
lscan_set_warnings(lscan_app_config)
target_sources(lscan PRIVATE cmd_config.cpp)
target_link_libraries(lscan PRIVATE lscan::app_config)
add_subdirectory(experiment)  # lscan::experiment and `lscan experiment` (apps/experiment/CMakeLists.txt)
# lscan pose (apps/cloud_input.cmake: its sources and their PCL io / OpenCV dependencies).
include(${CMAKE_CURRENT_SOURCE_DIR}/cloud_input.cmake)
# lscan timing: the clock offset from a back-and-forth recording (pipeline/clock_offset.hpp).
target_sources(lscan PRIVATE cmd_timing.cpp)
# lscan::line — the production line behind `lscan run` (apps/line/): line.yaml, the scan signal,
# on-site calibration, the live cell source and the line's loop; also linked by tests/line.
add_library(lscan_line STATIC line/line_config.cpp line/cell_source.cpp line/scan_signal.cpp
                              line/part_swept_detector.cpp
                              line/line_calibration.cpp line/line_runner.cpp)
# The real cell's robot stream (docs/formats.md, "Robot streams"): sockets, the clock fit, the
# link that keeps the connection, UR's RTDE and the generic CSV line stream.
target_sources(lscan_line PRIVATE line/net_socket.cpp line/robot_link.cpp
                                  line/rtde_client.cpp line/line_stream.cpp
                                  line/device_cell_source.cpp)
# lscan::genicam — a GenICam camera through Aravis (apps/line/genicam_source.*: the only source
# that includes arv.h; Aravis and GLib stay private to it).
find_package(PkgConfig REQUIRED)
pkg_check_modules(ARAVIS REQUIRED IMPORTED_TARGET aravis-0.8)
add_library(lscan_genicam STATIC line/genicam_source.cpp line/mono_pixels.cpp line/clock_fit.cpp)
add_library(lscan::genicam ALIAS lscan_genicam)
target_include_directories(lscan_genicam PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lscan_genicam PUBLIC lscan::pipeline PRIVATE PkgConfig::ARAVIS)
lscan_set_warnings(lscan_genicam)
target_link_libraries(lscan_line PUBLIC lscan::genicam)
# lscan::line_outputs — where the line's parts go (apps/line/): the SQLite part log, MQTT
# (libmosquitto) and a Modbus TCP server (libmodbus), each library private to its one file.
pkg_check_modules(SQLITE3 REQUIRED IMPORTED_TARGET sqlite3)
pkg_check_modules(MOSQUITTO REQUIRED IMPORTED_TARGET libmosquitto)
pkg_check_modules(MODBUS REQUIRED IMPORTED_TARGET libmodbus)
add_library(lscan_line_outputs STATIC line/part_log.cpp line/part_message.cpp
                                      line/mqtt_publisher.cpp line/mqtt_forwarder.cpp
                                      line/modbus_server.cpp line/line_outputs.cpp)
add_library(lscan::line_outputs ALIAS lscan_line_outputs)
target_include_directories(lscan_line_outputs PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lscan_line_outputs PUBLIC lscan::line PRIVATE PkgConfig::SQLITE3
                                               PkgConfig::MOSQUITTO PkgConfig::MODBUS)
lscan_set_warnings(lscan_line_outputs)
add_library(lscan::line ALIAS lscan_line)
target_include_directories(lscan_line PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lscan_line PUBLIC lscan::calib lscan::pipeline lscan::sim lscan::pose
                                        lscan::cli_common lscan::version PRIVATE yaml-cpp TBB::tbb)
lscan_set_warnings(lscan_line)
target_sources(lscan PRIVATE cmd_run.cpp cmd_results.cpp)  # lscan run, lscan results
target_sources(lscan PRIVATE cmd_devices.cpp)  # lscan devices (the GenICam cameras Aravis sees)
# lscan simulate cell --serve: the twin as a GigE Vision camera and an RTDE controller.
target_sources(lscan PRIVATE cmd_simulate_cell.cpp)
target_sources(lscan PRIVATE cmd_record.cpp)  # lscan record (a live cell into a scan recording)
# Compiled on their own, outside the unity batches (which stay as they were without them).
set_source_files_properties(cmd_devices.cpp cmd_simulate_cell.cpp cmd_record.cpp
                            PROPERTIES SKIP_UNITY_BUILD_INCLUSION ON)
target_link_libraries(lscan PRIVATE lscan::sim_camera)
target_link_libraries(lscan PRIVATE lscan::line lscan::line_outputs)
# lscan::line_web — the line's web page (apps/line/web_server: the only user of cpp-httplib), its
# board and live view; the page's files (apps/web/) are copied beside the executable's bin/ as
# share/lscan/web, where `lscan run` serves them from.
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET GLOBAL cpp-httplib)  # tests/web uses its client
add_library(lscan_line_web STATIC line/line_board.cpp line/live_view.cpp line/web_server.cpp)
add_library(lscan::line_web ALIAS lscan_line_web)
target_include_directories(lscan_line_web PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lscan_line_web PUBLIC lscan::calib lscan::pipeline lscan::registration
                                            lscan::cli_common PRIVATE PkgConfig::HTTPLIB Threads::Threads)
lscan_set_warnings(lscan_line_web)
file(GLOB lscan_web_files CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/web/*)
set(lscan_web_root ${CMAKE_BINARY_DIR}/share/lscan/web)
add_custom_command(OUTPUT ${lscan_web_root}/.copied
                   COMMAND ${CMAKE_COMMAND} -E make_directory ${lscan_web_root}
                   COMMAND ${CMAKE_COMMAND} -E copy ${lscan_web_files} ${lscan_web_root}
                   COMMAND ${CMAKE_COMMAND} -E touch ${lscan_web_root}/.copied
                   DEPENDS ${lscan_web_files} COMMENT "Copying the line's web page")
add_custom_target(lscan_web_files ALL DEPENDS ${lscan_web_root}/.copied)
add_dependencies(lscan lscan_web_files)
target_link_libraries(lscan PRIVATE lscan::line_web)
target_sources(lscan PRIVATE cmd_bench.cpp bench_baseline.cpp)  # lscan bench; the naive OpenCV baseline:
target_link_libraries(lscan PRIVATE opencv_core opencv_imgproc opencv_calib3d)  # bench_baseline.cpp
target_sources(lscan PRIVATE calibration_report.cpp)  # lscan calibrate --report
