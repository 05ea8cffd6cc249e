find_package(benchmark REQUIRED)
add_executable(bench_session bench_session.cpp)
target_link_libraries(bench_session PRIVATE surfmap::session benchmark::benchmark)
target_compile_definitions(bench_session PRIVATE SURFMAP_SOURCE_DIR="${SURFMAP_SOURCE_DIR}")

# SurfaceMap against plain per-ray OctoMap insertRay on the same rays.
add_executable(bench_mapping bench_mapping.cpp)
target_link_libraries(bench_mapping PRIVATE surfmap::mapping ${OCTOMAP_LIBRARIES}
                                            benchmark::benchmark)
target_include_directories(bench_mapping SYSTEM PRIVATE ${OCTOMAP_INCLUDE_DIRS})
target_compile_options(bench_mapping PRIVATE ${SURFMAP_WARNINGS})

# Reconstruction per method on a synthetic barrel band (25k-100k points) and evaluation against
# the committed barrel.
add_executable(bench_reconstruction bench_reconstruction.cpp)
target_link_libraries(bench_reconstruction PRIVATE surfmap::reconstruction surfmap::evaluation
                                                   surfmap::scene benchmark::benchmark)
target_compile_definitions(bench_reconstruction PRIVATE SURFMAP_SOURCE_DIR="${SURFMAP_SOURCE_DIR}")
target_compile_options(bench_reconstruction PRIVATE ${SURFMAP_WARNINGS})
