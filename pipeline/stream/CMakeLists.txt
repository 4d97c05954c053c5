# ego4o_stream: samples, ring buffers, resampling, stillness, calibration, tokenizer, the estimator seam (no libtorch, no ZeroMQ).
find_package(Threads REQUIRED)
add_library(ego4o_stream STATIC
  frame_pool.cpp
  resampler.cpp
  seq_tracker.cpp
  stillness.cpp
  calibration.cpp
  tokenizer.cpp
  estimator.cpp
)
target_include_directories(ego4o_stream PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ego4o_stream PUBLIC ego4o_core Threads::Threads)
target_compile_options(ego4o_stream PRIVATE ${EGO4O_WARNINGS})
