# ego4o_recording: the recording file format (recording.h), written by `ego4o serve --record` and read by replays.
add_library(ego4o_recording STATIC
  byte_io.cpp
  recording.cpp
)
target_include_directories(ego4o_recording PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ego4o_recording PUBLIC ego4o_stream ego4o_core spdlog::spdlog)
target_compile_options(ego4o_recording PRIVATE ${EGO4O_WARNINGS})

# ego4o_drv_replay: the `replay` driver (replay_source.h), a recording played as a live source.
add_library(ego4o_drv_replay STATIC replay_source.cpp)
target_link_libraries(ego4o_drv_replay PUBLIC ego4o_drv_api ego4o_recording PRIVATE spdlog::spdlog)
target_compile_options(ego4o_drv_replay PRIVATE ${EGO4O_WARNINGS})
