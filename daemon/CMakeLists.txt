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
)
target_link_libraries(ego4o PRIVATE ego4o_daemon_lib "${TORCH_LIBRARIES}" cppzmq CLI11::CLI11 ${CMAKE_DL_LIBS})
target_compile_options(ego4o PRIVATE ${EGO4O_WARNINGS})
