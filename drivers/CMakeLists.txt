# Driver plugins: one folder per driver, listed in one explicit registry (drivers/registry.h).

# ego4o_drv_api: the interfaces every driver implements (driver.h) and the shared clocks.
add_library(ego4o_drv_api STATIC driver.cpp)
target_include_directories(ego4o_drv_api PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ego4o_drv_api PUBLIC ego4o_stream ego4o_core yaml-cpp)
target_compile_options(ego4o_drv_api PRIVATE ${EGO4O_WARNINGS})

add_subdirectory(replay)  # ego4o_recording (the file format) and ego4o_drv_replay (the `replay` driver)
add_subdirectory(sim)     # ego4o_drv_sim: the simulated wearer and camera

# ego4o_drivers: the registry (what the daemon links): every driver above.
add_library(ego4o_drivers STATIC registry.cpp)
target_link_libraries(ego4o_drivers PUBLIC ego4o_drv_api ego4o_drv_sim ego4o_drv_replay)
target_compile_options(ego4o_drivers PRIVATE ${EGO4O_WARNINGS})
