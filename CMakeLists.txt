cmake_minimum_required(VERSION 3.18)
# C is needed as well as CXX: Debian's VTK config (pulled in by PCL) names MPI::MPI_C.
project(surfmap VERSION 0.1.0 LANGUAGES C CXX)

set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
set(CMAKE_CXX_EXTENSIONS OFF)
set(CMAKE_EXPORT_COMPILE_COMMANDS ON)
if(NOT CMAKE_BUILD_TYPE AND NOT CMAKE_CONFIGURATION_TYPES)
  set(CMAKE_BUILD_TYPE Release CACHE STRING "Build type" FORCE)
endif()

option(SURFMAP_BUILD_TESTS "Build the GoogleTest suite" ON)
option(SURFMAP_BUILD_BENCH "Build the Google Benchmark suite" ON)

# ---- dependencies: Debian 12 packages only (scripts/install-deps.sh) ----
find_package(Eigen3 3.3 REQUIRED NO_MODULE)
find_package(MPI COMPONENTS C)
find_package(PCL 1.12 REQUIRED COMPONENTS common io features kdtree search octree)
find_package(octomap REQUIRED)
find_package(CGAL REQUIRED)
find_package(assimp REQUIRED)
find_package(orocos_kdl REQUIRED)
find_package(urdfdom REQUIRED)
# urdfdom's parse errors come through console_bridge (a dependency of liburdfdom-dev).
find_package(console_bridge REQUIRED)
find_package(yaml-cpp REQUIRED)
find_package(CLI11 REQUIRED)
find_package(nlohmann_json 3 REQUIRED)
find_package(fmt REQUIRED)
find_package(spdlog REQUIRED)
find_package(Threads REQUIRED)
find_program(GNUPLOT_EXECUTABLE gnuplot)
if(NOT GNUPLOT_EXECUTABLE)
  message(WARNING "gnuplot not found: runs will write plot scripts but no figures")
endif()

set(SURFMAP_WARNINGS -Wall -Wextra -Wpedantic)

# One library target per lib/ folder. Public headers live in lib/<name>/include/surfmap/<name>/.
function(surfmap_library name)
  cmake_parse_arguments(ARG "" "" "SOURCES;PUBLIC;PRIVATE" ${ARGN})
  add_library(surfmap_${name} STATIC ${ARG_SOURCES})
  add_library(surfmap::${name} ALIAS surfmap_${name})
  target_include_directories(surfmap_${name} PUBLIC ${CMAKE_CURRENT_SOURCE_DIR}/include)
  target_link_libraries(surfmap_${name} PUBLIC ${ARG_PUBLIC} PRIVATE ${ARG_PRIVATE})
  target_compile_options(surfmap_${name} PRIVATE ${SURFMAP_WARNINGS})
endfunction()

# The repository root, so tests and the default scenario find meshes/ and datasets/.
set(SURFMAP_SOURCE_DIR ${CMAKE_CURRENT_SOURCE_DIR})

# In dependency order: a module uses only the modules above it.
add_subdirectory(lib/geometry)
add_subdirectory(lib/scene)
add_subdirectory(lib/robot)
add_subdirectory(lib/control)
add_subdirectory(lib/mapping)
add_subdirectory(lib/reconstruction)
add_subdirectory(lib/evaluation)
add_subdirectory(lib/io)
add_subdirectory(lib/session)
add_subdirectory(app)

if(SURFMAP_BUILD_TESTS)
  enable_testing()
  add_subdirectory(tests)
endif()
