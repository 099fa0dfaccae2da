# Google Benchmark of the stages and queries (not part of the default test run).
add_executable(maskle_bench_queries bench_queries.cpp)
target_link_libraries(maskle_bench_queries PRIVATE maskle::core benchmark::benchmark)
target_include_directories(maskle_bench_queries PRIVATE ${PROJECT_SOURCE_DIR}/tests)

# Performance at every size (docs/performance.md, bench/perf.sh). Not part of the tests.
# make_dense_face: denser versions of a face (flat 1 -> k^2 split, markers carried over).
add_executable(maskle_make_dense_face make_dense_face.cpp)
target_link_libraries(maskle_make_dense_face PRIVATE maskle::core nlohmann_json::nlohmann_json)

# io_floor: load_face + write_unchanged, the I/O floor that `maskle fit` is compared against.
# The floor gets the CLI's allocator (src/cli/huge_pages.cpp), so that it is the fit's own I/O.
add_executable(maskle_io_floor io_floor.cpp ${PROJECT_SOURCE_DIR}/src/cli/huge_pages.cpp)
target_link_libraries(maskle_io_floor PRIVATE maskle::core)

# bench_stages: Google Benchmark of the fit's stages on the example face and denser versions.
add_executable(maskle_bench_stages bench_stages.cpp)
target_link_libraries(maskle_bench_stages PRIVATE maskle::core benchmark::benchmark nlohmann_json::nlohmann_json TBB::tbb)
target_compile_definitions(maskle_bench_stages PRIVATE MASKLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")

# markers_bench: the automatic marker search against the given markers (docs/algorithms/find-markers.md).
add_executable(maskle_markers_bench markers_bench.cpp)
target_link_libraries(maskle_markers_bench PRIVATE maskle::core)
target_compile_definitions(maskle_markers_bench PRIVATE MASKLE_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
