# ego4o_dataset: source discovery, splitting, the dataset builder and loader (docs/DATA.md).
add_library(ego4o_dataset STATIC
  catalog.cpp
  builder.cpp
  load_clip.cpp
  dataset.cpp
  inspect.cpp
  sha256.cpp
)
target_include_directories(ego4o_dataset PUBLIC ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR}/daemon)
target_link_libraries(ego4o_dataset PUBLIC ego4o_core ego4o_mocap ego4o_features ego4o_imu nlohmann_json::nlohmann_json)
target_compile_options(ego4o_dataset PRIVATE ${EGO4O_WARNINGS})
