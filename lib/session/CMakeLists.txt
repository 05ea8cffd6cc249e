surfmap_library(session
  SOURCES src/session.cpp src/metrics.cpp src/report.cpp src/planner.cpp src/products.cpp src/bench.cpp src/replay.cpp
  PUBLIC surfmap::io surfmap::mapping surfmap::evaluation surfmap::reconstruction surfmap::control surfmap::robot surfmap::scene
  PRIVATE nlohmann_json::nlohmann_json fmt::fmt yaml-cpp)
target_compile_definitions(surfmap_session PRIVATE SURFMAP_SOURCE_DIR="${SURFMAP_SOURCE_DIR}")
