# ego4o_capture: multi-modal encoder, IMUPoser baseline, their training, capture evaluation (docs/ARCHITECTURE.md).
# imu_setups and capture_config are libtorch-free; the torch translation units are kept few (each ~20 s to compile).
add_library(ego4o_capture STATIC
  imu_setups.cpp
  capture_config.cpp
  inputs.cpp
  encoder.cpp
  baseline.cpp
  capture_model.cpp
  train_capture.cpp
  capture_eval.cpp
)
target_include_directories(ego4o_capture PUBLIC ${PROJECT_SOURCE_DIR})
# Only the dataset's header-only types (dataset.h) are used; the dataset library itself is not linked.
target_link_libraries(ego4o_capture PUBLIC ego4o_model ego4o_refine ego4o_features ego4o_core "${TORCH_LIBRARIES}" nlohmann_json::nlohmann_json
                      spdlog::spdlog yaml-cpp)
target_compile_options(ego4o_capture PRIVATE ${EGO4O_WARNINGS})

# Developer tool: preset speeds on synthetic windows, and train/evaluate runs on a built dataset (not built by
# default; the product commands are `ego4o train|eval` in daemon/). Only this tool links the dataset loader.
if(TARGET ego4o_dataset)
  add_executable(ego4o_capture_bench EXCLUDE_FROM_ALL tools/capture_bench.cpp)
  target_link_libraries(ego4o_capture_bench PRIVATE ego4o_capture ego4o_dataset)
  target_compile_definitions(ego4o_capture_bench PRIVATE EGO4O_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
  target_compile_options(ego4o_capture_bench PRIVATE ${EGO4O_WARNINGS})
endif()
