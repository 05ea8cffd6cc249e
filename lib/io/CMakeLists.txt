surfmap_library(io
  SOURCES src/scenario.cpp src/csv.cpp src/plot.cpp src/run_folder.cpp src/interrupt.cpp
    src/nearest.cpp
  PUBLIC surfmap::geometry surfmap::robot surfmap::control surfmap::mapping surfmap::reconstruction surfmap::evaluation Eigen3::Eigen
  PRIVATE yaml-cpp fmt::fmt)
target_compile_definitions(surfmap_io PRIVATE SURFMAP_DATA_DIR="${SURFMAP_SOURCE_DIR}")
