# ego4o_imu: synthetic IMUs from SMPL motion and the sensor noise model (no libtorch); see docs/ARCHITECTURE.md
add_library(ego4o_imu STATIC
  sites.cpp
  tracks.cpp
  synthesize.cpp
  resample.cpp
  noise.cpp
)
target_link_libraries(ego4o_imu PUBLIC ego4o_core)
target_compile_options(ego4o_imu PRIVATE ${EGO4O_WARNINGS})
