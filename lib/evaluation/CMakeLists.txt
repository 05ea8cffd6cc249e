surfmap_library(evaluation
  SOURCES src/series.cpp
  PUBLIC surfmap::geometry surfmap::scene Eigen3::Eigen)
