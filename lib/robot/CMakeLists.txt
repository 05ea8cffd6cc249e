file(GLOB ROBOT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/src/*.cpp)
surfmap_library(robot
  SOURCES ${ROBOT_SOURCES}
  PUBLIC surfmap::geometry surfmap::scene Eigen3::Eigen
  PRIVATE orocos-kdl urdfdom::urdfdom_model console_bridge::console_bridge)
