# Wire schema (protobuf) of poses, IMU frames, status and control: target ego4o_proto.
# Generated code lands in <build>/proto/, included as "proto/ego4o.pb.h" (repo-rooted includes).
add_library(ego4o_proto STATIC ego4o.proto)
protobuf_generate(TARGET ego4o_proto LANGUAGE cpp PROTOC_OUT_DIR ${CMAKE_CURRENT_BINARY_DIR})
target_include_directories(ego4o_proto PUBLIC ${PROJECT_SOURCE_DIR} ${PROJECT_BINARY_DIR})
target_link_libraries(ego4o_proto PUBLIC protobuf::libprotobuf)
# No EGO4O_WARNINGS here: protoc's output is not ours to keep -Wpedantic-clean.
