surfmap_library(control
  SOURCES src/clock.cpp src/trajectory.cpp src/platform_controller.cpp src/paper_controller.cpp
          src/map_controller.cpp
  PUBLIC surfmap::geometry Eigen3::Eigen)
