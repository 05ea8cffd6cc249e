file(GLOB SCENE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
surfmap_library(scene
  SOURCES ${SCENE_SOURCES}
  PUBLIC surfmap::geometry Eigen3::Eigen
  PRIVATE CGAL::CGAL assimp::assimp nlohmann_json::nlohmann_json)
