# Generated code of the covplan.v1 API in its own target: messages and gRPC stubs, and the
# vendored gRPC reflection v1 protocol (gRPC 1.51 serves only v1alpha itself).
set(COVPLAN_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${COVPLAN_PROTO_OUT})

# Appends to `sources` the C++ messages and gRPC stubs protoc makes of `proto` (path under this
# directory, without ".proto").
function(covplan_protoc sources proto)
  set(out ${COVPLAN_PROTO_OUT}/${proto}.pb.cc ${COVPLAN_PROTO_OUT}/${proto}.pb.h
          ${COVPLAN_PROTO_OUT}/${proto}.grpc.pb.cc ${COVPLAN_PROTO_OUT}/${proto}.grpc.pb.h)
  add_custom_command(
    OUTPUT ${out}
    COMMAND protobuf::protoc
    ARGS -I ${CMAKE_CURRENT_SOURCE_DIR} --cpp_out ${COVPLAN_PROTO_OUT} --grpc_out ${COVPLAN_PROTO_OUT}
         --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin> ${CMAKE_CURRENT_SOURCE_DIR}/${proto}.proto
    DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${proto}.proto
    COMMENT "protoc ${proto}.proto")
  set(${sources} ${${sources}} ${out} PARENT_SCOPE)
endfunction()

set(COVPLAN_PROTO_SRCS)
covplan_protoc(COVPLAN_PROTO_SRCS covplan/v1/covplan)
covplan_protoc(COVPLAN_PROTO_SRCS grpc/reflection/v1/reflection)
# Internal: what the replicas of one store say to each other over Redis.
covplan_protoc(COVPLAN_PROTO_SRCS covplan/relay/relay)

add_library(covplan_proto ${COVPLAN_PROTO_SRCS})
add_library(covplan::proto ALIAS covplan_proto)
target_include_directories(covplan_proto SYSTEM PUBLIC ${COVPLAN_PROTO_OUT})
target_link_libraries(covplan_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_compile_options(covplan_proto PRIVATE -Wno-unused-parameter)
