# The API. Generated code is a build output (build/proto/triax/v1/*.pb.*).
# triax_proto_msgs: the messages only (libprotobuf): what the engine-side protocol library and
# the local runner use. triax_proto: adds the gRPC service stubs (only server/rpc and the
# client's remote commands link it).
# triax/v1/json.cc: the one JSON convention (protobuf's printer, one set of options).
# google/rpc: wire-compatible copies of googleapis' Status and BadRequest (Debian ships neither
# for C++), for the field violations an INVALID_ARGUMENT carries in its status details.
add_library(triax_proto_msgs STATIC triax/v1/triax.proto triax/v1/worker.proto triax/v1/analysis.proto triax/v1/lab.proto
            google/rpc/status.proto google/rpc/error_details.proto
            triax/v1/json.cc)
target_link_libraries(triax_proto_msgs PUBLIC protobuf::libprotobuf)
target_include_directories(triax_proto_msgs PUBLIC ${CMAKE_CURRENT_BINARY_DIR} ${CMAKE_CURRENT_SOURCE_DIR})
protobuf_generate(TARGET triax_proto_msgs LANGUAGE cpp)
# Generated code is not ours to fix: no -Werror there.
target_compile_options(triax_proto_msgs PRIVATE -Wno-error)

add_library(triax_proto STATIC triax/v1/triax.proto triax/v1/worker.proto)
target_link_libraries(triax_proto PUBLIC triax_proto_msgs gRPC::grpc++)
target_include_directories(triax_proto PUBLIC ${CMAKE_CURRENT_BINARY_DIR})
protobuf_generate(TARGET triax_proto LANGUAGE grpc
  GENERATE_EXTENSIONS .grpc.pb.h .grpc.pb.cc
  PLUGIN "protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin>")
target_compile_options(triax_proto PRIVATE -Wno-error)
