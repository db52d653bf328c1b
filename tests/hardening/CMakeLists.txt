# Hardening: every finding of a first fuzzing of the readers (issue 23) and every crash input the
# fuzz targets (fuzz/) found, each a regression test, the decoders of the cell's bytes (robot line
# stream, RTDE packages, Modbus requests) as their fuzz targets drive them, plus a cross-check of lscan's PCD / PLY
# cloud readers against PCL's writers; and faults caused on purpose (a disk that fills, a
# recording truncated while it is read, an unreadable model) through the lscan command.
set(CMAKE_DISABLE_FIND_PACKAGE_VTK TRUE)
find_package(PCL 1.13 REQUIRED COMPONENTS common io)
lscan_add_test(test_hardening
  SOURCES cloud_reader_test.cpp reader_findings_test.cpp file_faults_test.cpp
          protocol_findings_test.cpp
  LIBS lscan::pose lscan::pipeline lscan::registration lscan::calib lscan::app_config lscan::sim
       lscan::line lscan::line_outputs
       ${PCL_LIBRARIES} ${OpenCV_LIBS})
target_include_directories(test_hardening SYSTEM PRIVATE ${PCL_INCLUDE_DIRS} ${OpenCV_INCLUDE_DIRS})
target_compile_definitions(test_hardening PRIVATE ${PCL_DEFINITIONS})
# Faults through the lscan command: a disk that fills (tmpfs, else RLIMIT_FSIZE) while writing a
# cloud, pose.yaml and calib.yaml; frames.raw truncated during lscan scan; an unreadable model.
add_test(NAME hardening.file_faults_cli
         COMMAND bash ${CMAKE_CURRENT_SOURCE_DIR}/faults_cli_test.sh $<TARGET_FILE:lscan> ${PROJECT_SOURCE_DIR})
set_tests_properties(hardening.file_faults_cli PROPERTIES TIMEOUT 600 LABELS cli)
