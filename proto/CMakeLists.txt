# Generated code of the covplan.v1 API in its own target: messages and gRPC stubs.
set(COVPLAN_PROTO ${CMAKE_CURRENT_SOURCE_DIR}/covplan/v1/covplan.proto)
set(COVPLAN_PROTO_OUT ${CMAKE_CURRENT_BINARY_DIR}/gen)
set(COVPLAN_PROTO_SRCS
  ${COVPLAN_PROTO_OUT}/covplan/v1/covplan.pb.cc ${COVPLAN_PROTO_OUT}/covplan/v1/covplan.pb.h
  ${COVPLAN_PROTO_OUT}/covplan/v1/covplan.grpc.pb.cc ${COVPLAN_PROTO_OUT}/covplan/v1/covplan.grpc.pb.h)
file(MAKE_DIRECTORY ${COVPLAN_PROTO_OUT})
add_custom_command(
  OUTPUT ${COVPLAN_PROTO_SRCS}
  COMMAND protobuf::protoc
  ARGS -I ${CMAKE_CURRENT_SOURCE_DIR} --cpp_out ${COVPLAN_PROTO_OUT} --grpc_out ${COVPLAN_PROTO_OUT}
       --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin> ${COVPLAN_PROTO}
  DEPENDS ${COVPLAN_PROTO}
  COMMENT "protoc covplan/v1/covplan.proto")

# gRPC server reflection v1 (gRPC 1.51 serves only v1alpha itself).
set(REFLECTION_PROTO ${CMAKE_CURRENT_SOURCE_DIR}/grpc/reflection/v1/reflection.proto)
set(REFLECTION_PROTO_SRCS
  ${COVPLAN_PROTO_OUT}/grpc/reflection/v1/reflection.pb.cc ${COVPLAN_PROTO_OUT}/grpc/reflection/v1/reflection.pb.h
  ${COVPLAN_PROTO_OUT}/grpc/reflection/v1/reflection.grpc.pb.cc ${COVPLAN_PROTO_OUT}/grpc/reflection/v1/reflection.grpc.pb.h)
add_custom_command(
  OUTPUT ${REFLECTION_PROTO_SRCS}
  COMMAND protobuf::protoc
  ARGS -I ${CMAKE_CURRENT_SOURCE_DIR} --cpp_out ${COVPLAN_PROTO_OUT} --grpc_out ${COVPLAN_PROTO_OUT}
       --plugin=protoc-gen-grpc=$<TARGET_FILE:gRPC::grpc_cpp_plugin> ${REFLECTION_PROTO}
  DEPENDS ${REFLECTION_PROTO}
  COMMENT "protoc grpc/reflection/v1/reflection.proto")

add_library(covplan_proto ${COVPLAN_PROTO_SRCS} ${REFLECTION_PROTO_SRCS})
add_library(covplan::proto ALIAS covplan_proto)
target_include_directories(covplan_proto SYSTEM PUBLIC ${COVPLAN_PROTO_OUT})
target_link_libraries(covplan_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_compile_options(covplan_proto PRIVATE -Wno-unused-parameter)
