surfmap_library(evaluation
  SOURCES src/series.cpp src/reconstruction_metrics.cpp
  PUBLIC surfmap::geometry surfmap::scene Eigen3::Eigen Threads::Threads
  PRIVATE CGAL::CGAL nlohmann_json::nlohmann_json)
