configure_file(version.h.in ${CMAKE_CURRENT_BINARY_DIR}/daemon/version.h @ONLY)

# Everything of the daemon except main(), so tests can link it.
add_library(ego4o_daemon_lib STATIC
  daemon_config.cpp
)
target_include_directories(ego4o_daemon_lib PUBLIC ${PROJECT_SOURCE_DIR} ${CMAKE_CURRENT_BINARY_DIR})
target_link_libraries(ego4o_daemon_lib PUBLIC ego4o_core)
target_compile_options(ego4o_daemon_lib PRIVATE ${EGO4O_WARNINGS})

add_executable(ego4o
  main.cpp
  cmd_doctor.cpp
  cmd_dataset.cpp
  cmd_train.cpp
  cmd_eval.cpp
  capture_estimator.cpp
  tensors.cpp
)
target_link_libraries(ego4o PRIVATE ego4o_daemon_lib ego4o_dataset ego4o_model ego4o_capture "${TORCH_LIBRARIES}" cppzmq CLI11::CLI11 ${CMAKE_DL_LIBS})
target_compile_options(ego4o PRIVATE ${EGO4O_WARNINGS})

# The capture daemon: its runtime library (no libtorch) and the serve/tap/record/replay subcommands.
add_subdirectory(runtime)
target_sources(ego4o PRIVATE cmd_serve.cpp cmd_tap.cpp cmd_record.cpp cmd_replay.cpp cmd_control.cpp cmd_bench.cpp)
# `ego4o bench` finds configs/model/ from the working directory, else from the source tree.
set_source_files_properties(cmd_bench.cpp PROPERTIES COMPILE_DEFINITIONS EGO4O_SOURCE_DIR="${PROJECT_SOURCE_DIR}")
target_link_libraries(ego4o PRIVATE ego4o_runtime)
