# ego4o_features: HumanML3D 263-d features and their inverse, the 6-part split, statistics, mirroring.
# No libtorch: the dataset builder and the tools use it on the CPU.
add_library(ego4o_features STATIC
  layout.cpp
  humanml3d.cpp
  stats.cpp
  mirror.cpp
)
target_link_libraries(ego4o_features PUBLIC ego4o_core PRIVATE nlohmann_json::nlohmann_json)
target_compile_options(ego4o_features PRIVATE ${EGO4O_WARNINGS})
