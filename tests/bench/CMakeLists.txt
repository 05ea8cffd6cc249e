find_package(benchmark REQUIRED)
add_executable(bench_session bench_session.cpp)
target_link_libraries(bench_session PRIVATE surfmap::session benchmark::benchmark)
target_compile_definitions(bench_session PRIVATE SURFMAP_SOURCE_DIR="${SURFMAP_SOURCE_DIR}")
