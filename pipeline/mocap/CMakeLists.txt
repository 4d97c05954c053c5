# ego4o_mocap: importers of ASF/AMC, BVH and exp-map CSV motion, and retargeting to SMPL-22 (docs/DATA-importers.md).
add_library(ego4o_mocap STATIC
  text.cpp
  asf_amc.cpp
  bvh.cpp
  expmap_csv.cpp
  load_motion.cpp
  joint_maps.cpp
  retarget.cpp
)
target_link_libraries(ego4o_mocap PUBLIC ego4o_core PRIVATE nlohmann_json::nlohmann_json spdlog::spdlog)
target_compile_options(ego4o_mocap PRIVATE ${EGO4O_WARNINGS})
