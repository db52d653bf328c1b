include(GoogleTest)

# Test sources compile at -O1 in Release builds. They drive the libraries, which stay at -O3, and
# hold little hot code of their own. At -O1 they compile about 16 % faster (measured on
# tests/calibration/hand_eye_test.cpp: 7.1 s -> 6.0 s of CPU). The precompiled header must be
# built with the same level. GCC 12 at -O1 reports -Warray-bounds false positives inside
# libstdc++'s std::string copies (char_traits.h, as at -O3 in cmake/LscanTarget.cmake notes), so
# that warning is off for test sources in Release.
set(lscan_test_optimization $<$<CONFIG:Release>:-O1 -Wno-array-bounds>)

# One precompiled header for every test executable: GoogleTest, Eigen and the standard library are
# parsed once instead of in each of the ~70 test sources (README, "Build time").
add_library(lscan_test_pch OBJECT ${CMAKE_CURRENT_SOURCE_DIR}/support/precompiled.cpp)
target_link_libraries(lscan_test_pch PRIVATE GTest::gtest Eigen3::Eigen)
target_precompile_headers(lscan_test_pch PRIVATE
  <gtest/gtest.h> <Eigen/Core> <Eigen/Geometry> <algorithm> <cmath> <cstdint> <filesystem>
  <fstream> <map> <memory> <optional> <sstream> <string> <vector>)
target_compile_options(lscan_test_pch PRIVATE ${lscan_test_optimization})
lscan_set_warnings(lscan_test_pch)

# ctest labels for the tests of a gtest executable: LABELS on all of them, plus `asan_slow` on the
# ones named in ASAN_SLOW (Suite.Test: slow accuracy tests that `make test-asan` skips unless
# ASAN_SLOW=1, each with its time under ASan in a comment where it is named). The labels are set
# when ctest lists the tests (a file it includes after the gtest list), because
# gtest_discover_tests passes its PROPERTIES on flattened: a list of two labels would break them.
# Labels used: `tsan` (the threaded tests `make test-tsan` runs), `asan_slow`, and one per area
# (line, cell_io, line_outputs, cli, web).
function(lscan_label_tests target)
  cmake_parse_arguments(ARG "" "" "LABELS;ASAN_SLOW" ${ARGN})
  set(_file ${CMAKE_CURRENT_BINARY_DIR}/${target}_labels.cmake)
  file(WRITE ${_file} "set(_slow \"${ARG_ASAN_SLOW}\")
foreach(_test IN LISTS ${target}_TESTS)
  set(_labels \"${ARG_LABELS}\")
  list(FIND _slow \"\${_test}\" _at)
  if(NOT _at EQUAL -1)
    list(APPEND _labels asan_slow)
  endif()
  set_tests_properties(\"\${_test}\" PROPERTIES LABELS \"\${_labels}\")
endforeach()
")
  set_property(DIRECTORY APPEND PROPERTY TEST_INCLUDE_FILES ${_file})
endfunction()

# One test executable per area.
# lscan_add_test(NAME SOURCES ... LIBS ... [LABELS ...] [ASAN_SLOW Suite.Test ...])
function(lscan_add_test name)
  cmake_parse_arguments(ARG "" "" "SOURCES;LIBS;LABELS;ASAN_SLOW" ${ARGN})
  add_executable(${name} ${ARG_SOURCES})
  target_precompile_headers(${name} REUSE_FROM lscan_test_pch)
  set_target_properties(${name} PROPERTIES UNITY_BUILD ON UNITY_BUILD_BATCH_SIZE 4)
  target_compile_options(${name} PRIVATE ${lscan_test_optimization})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_definitions(${name} PRIVATE LSCAN_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  # Shared test fixtures: #include "support/...".
  target_include_directories(${name} PRIVATE ${PROJECT_SOURCE_DIR}/tests)
  set_target_properties(${name} PROPERTIES RUNTIME_OUTPUT_DIRECTORY ${CMAKE_BINARY_DIR}/tests)
  lscan_set_warnings(${name})
  # Listed when ctest runs (PRE_TEST), not after each link: the build does not start ~25 test
  # executables just to read their test names.
  gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60 DISCOVERY_MODE PRE_TEST)
  lscan_label_tests(${name} LABELS ${ARG_LABELS} ASAN_SLOW ${ARG_ASAN_SLOW})
endfunction()

file(GLOB _lscan_test_areas CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*/CMakeLists.txt)
foreach(_area ${_lscan_test_areas})
  get_filename_component(_dir ${_area} DIRECTORY)
  add_subdirectory(${_dir})
endforeach()
