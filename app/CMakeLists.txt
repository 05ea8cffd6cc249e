file(GLOB SURFMAP_APP_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cpp)
add_executable(surfmap ${SURFMAP_APP_SOURCES})
target_link_libraries(surfmap PRIVATE surfmap::session surfmap::reconstruction surfmap::scene surfmap::io CLI11::CLI11)
target_compile_options(surfmap PRIVATE ${SURFMAP_WARNINGS})
# `surfmap --version` prints the project's VERSION (the top-level project() call).
target_compile_definitions(surfmap PRIVATE SURFMAP_SOURCE_DIR="${SURFMAP_SOURCE_DIR}"
                                           SURFMAP_VERSION="${PROJECT_VERSION}")
