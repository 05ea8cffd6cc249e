# Each method in its own source file: CGAL's reconstruction headers take long to compile, and two
# cores can then build them side by side.
surfmap_library(reconstruction
  SOURCES src/reconstruction.cpp src/child_heap.cpp src/cleanup.cpp src/afsr.cpp src/poisson.cpp src/scale_space.cpp
  PUBLIC surfmap::scene Eigen3::Eigen
  PRIVATE CGAL::CGAL)
# Poisson's solver and scale space's PCA use Eigen through CGAL's Eigen3 support switch.
target_compile_definitions(surfmap_reconstruction PRIVATE CGAL_EIGEN3_ENABLED)
