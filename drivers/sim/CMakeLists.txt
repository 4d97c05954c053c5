# ego4o_drv_sim: the simulated wearer (`sim`) and camera (`sim-camera`); public header sim.h.
add_library(ego4o_drv_sim STATIC
  sim_config.cpp
  motion_source.cpp
  wearer.cpp
  sim_source.cpp
  sim_camera.cpp
)
target_link_libraries(ego4o_drv_sim PUBLIC ego4o_drv_api ego4o_imu ego4o_mocap ego4o_core PRIVATE spdlog::spdlog)
target_compile_options(ego4o_drv_sim PRIVATE ${EGO4O_WARNINGS})
