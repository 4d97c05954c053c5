add_library(ego4o_core STATIC
  clock.cpp
  rotation.cpp
  skeleton.cpp
  metrics.cpp
  config.cpp
  npy.cpp
  paths.cpp
  utf8.cpp
)
target_include_directories(ego4o_core PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ego4o_core PUBLIC Eigen3::Eigen yaml-cpp spdlog::spdlog)
target_compile_options(ego4o_core PRIVATE ${EGO4O_WARNINGS})
target_compile_definitions(ego4o_core PRIVATE EGO4O_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
