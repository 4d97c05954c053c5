# ego4o_refine: runtime refinement of the decoder's latent against the IMU signals (seed 6.2.3; libtorch).
add_library(ego4o_refine STATIC refine.cpp)
# Only the dataset's header-only raw layout (dataset.h) is used; the dataset library itself is not linked.
target_include_directories(ego4o_refine PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ego4o_refine PUBLIC ego4o_imu ego4o_core "${TORCH_LIBRARIES}" nlohmann_json::nlohmann_json)
target_compile_options(ego4o_refine PRIVATE ${EGO4O_WARNINGS})
