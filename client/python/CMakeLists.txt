# The Python client (package ferret): its protobuf and gRPC stubs generated from proto/ into
# build/<preset>/python with Debian's python3-grpc-tools, so that the package runs from the
# tree (PYTHONPATH=client/python:build/<preset>/python) and its pytest suite runs in ctest
# against a real ferretd. `pip install client/python` generates its own copy (setup.py).
# Debian's interpreter, where python3-grpcio and python3-grpc-tools are installed.
find_program(FERRET_SYSTEM_PYTHON python3 PATHS /usr/bin NO_DEFAULT_PATH REQUIRED)
execute_process(COMMAND ${FERRET_SYSTEM_PYTHON} -c "import grpc, grpc_tools, numpy"
                RESULT_VARIABLE ferret_python_ok OUTPUT_QUIET ERROR_QUIET)
if(NOT ferret_python_ok EQUAL 0)
  message(FATAL_ERROR "ferret: the Python client needs python3-grpcio, python3-grpc-tools and "
                      "python3-numpy (scripts/install-deps.sh installs them)")
endif()

set(ferret_python_out ${CMAKE_BINARY_DIR}/python)
file(GLOB ferret_protos CONFIGURE_DEPENDS ${PROJECT_SOURCE_DIR}/proto/ferret/v1/*.proto)
set(ferret_python_stubs)
foreach(proto ${ferret_protos})
  get_filename_component(name ${proto} NAME_WE)
  list(APPEND ferret_python_stubs ${ferret_python_out}/ferret/v1/${name}_pb2.py
                                  ${ferret_python_out}/ferret/v1/${name}_pb2_grpc.py)
endforeach()
add_custom_command(
  OUTPUT ${ferret_python_stubs} ${ferret_python_out}/ferret/v1/__init__.py
  COMMAND ${CMAKE_COMMAND} -E make_directory ${ferret_python_out}/ferret/v1
  COMMAND ${FERRET_SYSTEM_PYTHON} -m grpc_tools.protoc -I${PROJECT_SOURCE_DIR}/proto
          --python_out=${ferret_python_out} --grpc_python_out=${ferret_python_out}
          ${ferret_protos}
  COMMAND ${CMAKE_COMMAND} -E touch ${ferret_python_out}/ferret/v1/__init__.py
  DEPENDS ${ferret_protos}
  COMMENT "Generating the Python client's stubs")
add_custom_target(ferret_python_stubs ALL DEPENDS ${ferret_python_stubs})

if(FERRET_BUILD_TESTS)
  add_test(NAME python_client
           COMMAND ${FERRET_SYSTEM_PYTHON} -m pytest -q -p no:cacheprovider
                   ${CMAKE_CURRENT_SOURCE_DIR}/tests)
  set_tests_properties(python_client PROPERTIES
    ENVIRONMENT "PYTHONPATH=${CMAKE_CURRENT_SOURCE_DIR}:${ferret_python_out};FERRETD=$<TARGET_FILE:ferretd>;FERRET_WORLD=$<TARGET_FILE:ferret-world>;FERRET_SOURCE_DIR=${PROJECT_SOURCE_DIR};FERRET_BENCH=$<TARGET_FILE:ferret-bench>"
    TIMEOUT 300)
  add_test(NAME python_client_pip_install COMMAND ${CMAKE_CURRENT_SOURCE_DIR}/tests/pip_install.sh)
  set_tests_properties(python_client_pip_install PROPERTIES TIMEOUT 120)
endif()
