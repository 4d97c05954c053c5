# ego4o_runtime: the capture daemon's runtime (threads, queues, sockets, recording), without libtorch.
add_library(ego4o_runtime STATIC
  config_map.cpp
  daemon_run.cpp
  control.cpp
  estimators.cpp
  ingest.cpp
  latency.cpp
  messages.cpp
  publisher.cpp
  recorder.cpp
  runtime.cpp
  signals.cpp
  zmq_util.cpp
)
target_include_directories(ego4o_runtime PUBLIC ${PROJECT_SOURCE_DIR})
target_link_libraries(ego4o_runtime PUBLIC
  ego4o_daemon_lib ego4o_stream ego4o_recording ego4o_drivers ego4o_proto
  cppzmq spdlog::spdlog nlohmann_json::nlohmann_json)
target_compile_options(ego4o_runtime PRIVATE ${EGO4O_WARNINGS})

# The Python protobuf module for examples/python/subscribe.py, generated into the build dir (never committed).
find_program(EGO4O_PROTOC protoc)
if(EGO4O_PROTOC)
  set(EGO4O_PY_PROTO_DIR ${PROJECT_BINARY_DIR}/python CACHE INTERNAL "where ego4o_pb2.py is generated")
  add_custom_command(
    OUTPUT ${EGO4O_PY_PROTO_DIR}/ego4o_pb2.py
    COMMAND ${CMAKE_COMMAND} -E make_directory ${EGO4O_PY_PROTO_DIR}
    COMMAND ${EGO4O_PROTOC} --proto_path=${PROJECT_SOURCE_DIR}/proto --python_out=${EGO4O_PY_PROTO_DIR}
            ${PROJECT_SOURCE_DIR}/proto/ego4o.proto
    DEPENDS ${PROJECT_SOURCE_DIR}/proto/ego4o.proto
    COMMENT "protoc --python_out: ego4o_pb2.py for the Python examples")
  add_custom_target(ego4o_python_proto ALL DEPENDS ${EGO4O_PY_PROTO_DIR}/ego4o_pb2.py)
endif()
