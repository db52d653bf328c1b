# lscan::pipeline — the per-frame stages: stripe extraction, profile filtering, triangulation of a
# profile, and robot pose interpolation. Pure functions and small stateful helpers; no I/O.
add_library(lscan_pipeline)
add_library(lscan::pipeline ALIAS lscan_pipeline)
target_sources(lscan_pipeline PRIVATE
  coarse_peak.cpp
  stripe_profile.cpp
  stripe_extractor.cpp
  profile_filter.cpp
  pose_interpolation.cpp
  triangulate_profile.cpp
  calibration_stage.cpp
  laser_difference.cpp
  frame_pipeline.cpp
  point_cloud_io.cpp
  verification.cpp
  clock_offset.cpp
)
# The coarse peak search dispatches at run time (never -march=native): SSE2 is the x86-64
# baseline; the AVX2 kernels live in their own translation unit compiled with -mavx2 and are
# called only when __builtin_cpu_supports("avx2") says so. The sub-pixel kernel's body
# (stripe_extractor_kernels.inc) is compiled in stripe_extractor.cpp and its AVX2 and AVX-512
# twins.
if(CMAKE_SYSTEM_PROCESSOR MATCHES "^(x86_64|AMD64|amd64)$")
  target_sources(lscan_pipeline PRIVATE coarse_peak_avx2.cpp stripe_extractor_avx2.cpp
                                        stripe_extractor_avx512.cpp)
  set_source_files_properties(coarse_peak_avx2.cpp stripe_extractor_avx2.cpp
                              PROPERTIES COMPILE_OPTIONS "-mavx2")
  # AVX-512F brings FMA: no contraction, so that the kernel rounds as the baseline does.
  set_source_files_properties(stripe_extractor_avx512.cpp
                              PROPERTIES COMPILE_OPTIONS "-mavx512f;-mavx512bw;-ffp-contract=off")
  target_compile_definitions(lscan_pipeline PRIVATE LSCAN_PIPELINE_HAVE_AVX2_TU=1)
endif()
target_include_directories(lscan_pipeline PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(lscan_pipeline PUBLIC lscan::calib Eigen3::Eigen PRIVATE TBB::tbb)
# verification.cpp: cv::solvePnP (board pose) and cv::FileStorage (truth.yaml).
target_link_libraries(lscan_pipeline PRIVATE ${OpenCV_LIBS})
target_include_directories(lscan_pipeline SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
lscan_set_warnings(lscan_pipeline)
include(${CMAKE_CURRENT_SOURCE_DIR}/cloud_filter.cmake)  # cloud-level filters (FLANN)
