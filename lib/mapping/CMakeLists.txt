surfmap_library(mapping
  SOURCES src/surface_map.cpp src/surface_map_io.cpp src/surface_map_align.cpp src/ray_batch.cpp
  PUBLIC surfmap::geometry Eigen3::Eigen
  PRIVATE ${PCL_LIBRARIES} ${OCTOMAP_LIBRARIES})
# PCL and OctoMap stay private: the public header exposes only Eigen and the module's structs.
target_include_directories(surfmap_mapping SYSTEM PRIVATE ${PCL_INCLUDE_DIRS} ${OCTOMAP_INCLUDE_DIRS})
target_link_directories(surfmap_mapping PRIVATE ${PCL_LIBRARY_DIRS})
target_compile_definitions(surfmap_mapping PRIVATE ${PCL_DEFINITIONS})
