# Google Benchmark kernels. Run e.g.
#   build/bin/extract_bench --benchmark_repetitions=5 --benchmark_report_aggregates_only=true
find_package(benchmark REQUIRED)

add_executable(extract_bench extract_bench.cpp)
target_link_libraries(extract_bench PRIVATE lscan::pipeline benchmark::benchmark)
lscan_set_warnings(extract_bench)
