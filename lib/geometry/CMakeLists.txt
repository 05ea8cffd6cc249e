surfmap_library(geometry
  SOURCES src/angles.cpp src/paper.cpp src/line_fit.cpp
  PUBLIC Eigen3::Eigen)
