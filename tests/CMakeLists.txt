find_package(GTest REQUIRED)
include(GoogleTest)

# surfmap_test(<name> <source> LIBS <targets...>): one gtest executable per module.
function(surfmap_test name source)
  cmake_parse_arguments(ARG "" "" "LIBS" ${ARGN})
  add_executable(${name} ${source})
  target_link_libraries(${name} PRIVATE ${ARG_LIBS} GTest::gtest GTest::gtest_main)
  target_compile_options(${name} PRIVATE ${SURFMAP_WARNINGS})
  target_compile_definitions(${name} PRIVATE SURFMAP_SOURCE_DIR="${SURFMAP_SOURCE_DIR}"
                                             SURFMAP_EXE="$<TARGET_FILE:surfmap>")
  gtest_discover_tests(${name} WORKING_DIRECTORY ${CMAKE_CURRENT_BINARY_DIR}
                       DISCOVERY_TIMEOUT 60 PROPERTIES TIMEOUT 900)
endfunction()

surfmap_test(test_geometry test_geometry.cpp LIBS surfmap::geometry)
surfmap_test(test_scene test_scene.cpp LIBS surfmap::scene)
surfmap_test(test_arm test_arm.cpp LIBS surfmap::robot)
surfmap_test(test_robot test_robot.cpp LIBS surfmap::robot)
surfmap_test(test_control test_control.cpp LIBS surfmap::control)
surfmap_test(test_mapping test_mapping.cpp LIBS surfmap::mapping)
# RayBatch's byte-equality test against OctoMap needs the module's private header.
target_include_directories(test_mapping PRIVATE ${PROJECT_SOURCE_DIR}/lib/mapping/src)
surfmap_test(test_reconstruction test_reconstruction.cpp LIBS surfmap::reconstruction)
# The clean-up's own test needs the module's private header.
target_include_directories(test_reconstruction PRIVATE ${PROJECT_SOURCE_DIR}/lib/reconstruction/src)
surfmap_test(test_evaluation test_evaluation.cpp LIBS surfmap::evaluation surfmap::scene)
surfmap_test(test_io test_io.cpp LIBS surfmap::io)
surfmap_test(test_session test_session.cpp LIBS surfmap::session)
surfmap_test(test_following test_following.cpp LIBS surfmap::session)
surfmap_test(test_bench test_bench.cpp LIBS surfmap::session nlohmann_json::nlohmann_json)
add_dependencies(test_bench surfmap)
surfmap_test(test_cli test_cli.cpp LIBS)
add_dependencies(test_cli surfmap)

if(SURFMAP_BUILD_BENCH)
  add_subdirectory(bench)
endif()
