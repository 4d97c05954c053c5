# ego4o_model: libtorch models (see docs/ARCHITECTURE.md). VQ-VAE: vqvae_*.{h,cpp} and recover.{h,cpp}.
# vqvae_config, vqvae_parts and lr_schedule are libtorch-free; the torch translation units are kept few (each ~20 s to compile).
add_library(ego4o_model STATIC
  vqvae_parts.cpp
  vqvae_config.cpp
  lr_schedule.cpp
  vqvae_modules.cpp
  vqvae_io.cpp
  vqvae_train.cpp
  train_support.cpp
  recover.cpp
  threads.cpp
)
target_include_directories(ego4o_model PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ego4o_model PUBLIC ego4o_core "${TORCH_LIBRARIES}" nlohmann_json::nlohmann_json spdlog::spdlog ${CMAKE_DL_LIBS})
target_compile_options(ego4o_model PRIVATE ${EGO4O_WARNINGS})
