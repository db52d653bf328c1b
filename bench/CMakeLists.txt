# Google Benchmark kernels. Run e.g.
#   build/bin/extract_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
find_package(benchmark REQUIRED)

add_executable(extract_bench extract_bench.cpp)
target_link_libraries(extract_bench PRIVATE lscan::pipeline benchmark::benchmark)
lscan_set_warnings(extract_bench)

add_executable(twin_bench twin_bench.cpp)
target_link_libraries(twin_bench PRIVATE lscan::sim benchmark::benchmark)
lscan_set_warnings(twin_bench)

# Calibration accuracy, 2-sigma honesty and compute time on the twin against a plain OpenCV
# baseline of the paper's method (issue 4): bench/calibration_accuracy.sh
add_executable(calibration_accuracy calibration_accuracy.cpp)
target_link_libraries(calibration_accuracy PRIVATE lscan::pipeline lscan::sim lscan::calib ${OpenCV_LIBS} TBB::tbb)
target_include_directories(calibration_accuracy SYSTEM PRIVATE ${OpenCV_INCLUDE_DIRS})
lscan_set_warnings(calibration_accuracy)
# Registration (issue 6): lscan's ICP against PCL's IterativeClosestPoint(WithNormals) and, if
# Open3D is installed (libopen3d-dev), its point-to-plane ICP, on the same clouds and starts; then
# 200 global alignments from uniformly random poses and scans of other objects. Run:
#   build/bin/registration_bench [--runs N] [--global-trials N] [--other-trials N]
find_package(Open3D QUIET)
add_executable(registration_bench registration_bench.cpp)
target_include_directories(registration_bench PRIVATE ${PROJECT_SOURCE_DIR}/tests)
target_link_libraries(registration_bench PRIVATE lscan::registration lscan::pcl_icp_reference
                                                 lscan::sim TBB::tbb)
if(Open3D_FOUND)
  target_compile_definitions(registration_bench PRIVATE LSCAN_BENCH_OPEN3D)
  target_link_libraries(registration_bench PRIVATE Open3D::Open3D)
endif()
lscan_set_warnings(registration_bench)

# A GenICam camera's sustained rate and losses as lscan's line receives them 
# bench/camera_rates.sh runs it against Aravis' fake GigE Vision camera.
add_executable(genicam_rate genicam_rate.cpp)
target_link_libraries(genicam_rate PRIVATE lscan::line CLI11::CLI11)
lscan_set_warnings(genicam_rate)

# The measurement chain's bias stage by stage on the noise-free twin (stripe centre, camera-frame
# point, flange pose, base-frame point, the pose from the cloud and from the true points). Run:
#   build/bin/pose_bias_stages [--angles N] [--parts prism,box,bracket] [--speed MM_S]
add_executable(pose_bias_stages pose_bias_stages.cpp)
target_link_libraries(pose_bias_stages PRIVATE lscan::experiment)
lscan_set_warnings(pose_bias_stages)
