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
