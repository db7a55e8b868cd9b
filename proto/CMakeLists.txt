# ferret_proto: the generated C++ code of the ferret.v1 wire API (messages, gRPC services and
# gmock stubs). The only library that includes protobuf/gRPC headers besides server/ and client/.

# Paths under proto/, without ".proto". grpc/health/v1/health is the standard health protocol.
set(_proto_files
  ferret/v1/geometry ferret/v1/scene ferret/v1/observation ferret/v1/action ferret/v1/belief
  ferret/v1/session ferret/v1/service grpc/health/v1/health)
set(_gen_dir ${CMAKE_CURRENT_BINARY_DIR}/gen)
file(MAKE_DIRECTORY ${_gen_dir})

set(_srcs "")
set(_hdrs "")
foreach(_name IN LISTS _proto_files)
  set(_proto ${CMAKE_CURRENT_SOURCE_DIR}/${_name}.proto)
  set(_out ${_gen_dir}/${_name})
  add_custom_command(
    OUTPUT ${_out}.pb.cc ${_out}.pb.h ${_out}.grpc.pb.cc ${_out}.grpc.pb.h ${_out}_mock.grpc.pb.h
    COMMAND ${Protobuf_PROTOC_EXECUTABLE}
            --proto_path=${CMAKE_CURRENT_SOURCE_DIR}
            --cpp_out=${_gen_dir}
            --grpc_out=generate_mock_code=true:${_gen_dir}
            --plugin=protoc-gen-grpc=${FERRET_GRPC_CPP_PLUGIN}
            ${_proto}
    DEPENDS ${_proto}
    COMMENT "protoc ${_name}.proto"
    VERBATIM)
  list(APPEND _srcs ${_out}.pb.cc ${_out}.grpc.pb.cc)
  list(APPEND _hdrs ${_out}.pb.h ${_out}.grpc.pb.h ${_out}_mock.grpc.pb.h)
endforeach()

add_library(ferret_proto STATIC ${_srcs} ${_hdrs})
add_library(ferret::proto ALIAS ferret_proto)
# Generated code is not held to the project's warning flags.
target_include_directories(ferret_proto SYSTEM PUBLIC ${_gen_dir})
target_link_libraries(ferret_proto PUBLIC protobuf::libprotobuf gRPC::grpc++)
target_compile_features(ferret_proto PUBLIC cxx_std_20)
