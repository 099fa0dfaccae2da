# Google Benchmark of the stages and queries (not part of the default test run).
add_executable(maskle_bench_queries bench_queries.cpp)
target_link_libraries(maskle_bench_queries PRIVATE maskle::core benchmark::benchmark)
target_include_directories(maskle_bench_queries PRIVATE ${PROJECT_SOURCE_DIR}/tests)
