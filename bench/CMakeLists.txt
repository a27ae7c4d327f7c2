# Google Benchmark targets. Their results are recorded in docs/performance.md, never asserted in tests.
add_executable(r2r_bench operation_bench.cpp)
target_link_libraries(r2r_bench PRIVATE r2r::r2r r2r_warnings benchmark::benchmark benchmark::benchmark_main)
