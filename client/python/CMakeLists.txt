# The Python client (client/python/triax): the package is assembled in build/python/triax from
# these sources and the stubs that protoc generates from proto/ here, at build time (Debian's
# protoc and its grpc_python_plugin, the same compilers as the C++ stubs: no copy of the
# messages by hand). Use it with PYTHONPATH=build/python /usr/bin/python3 (python3-grpcio,
# python3-protobuf, python3-pandas). Nothing is fetched.
set(TRIAX_PY_OUT ${CMAKE_BINARY_DIR}/python)
set(TRIAX_PROTO_DIR ${CMAKE_SOURCE_DIR}/proto)
set(TRIAX_PY_PROTOS triax.proto analysis.proto lab.proto worker.proto)
find_program(TRIAX_GRPC_PYTHON_PLUGIN grpc_python_plugin REQUIRED)

set(py_stubs)
set(proto_files)
foreach(p ${TRIAX_PY_PROTOS})
  get_filename_component(stem ${p} NAME_WE)
  list(APPEND py_stubs ${TRIAX_PY_OUT}/triax/v1/${stem}_pb2.py)
  list(APPEND proto_files ${TRIAX_PROTO_DIR}/triax/v1/${p})
endforeach()
list(APPEND py_stubs ${TRIAX_PY_OUT}/triax/v1/triax_pb2_grpc.py)
# google.rpc.Status and BadRequest (proto/google/rpc, wire-compatible copies: Debian ships
# neither for Python), which errors.py decodes the status details with. build/python/google
# has no __init__.py: a namespace package beside Debian's google.protobuf.
set(rpc_protos ${TRIAX_PROTO_DIR}/google/rpc/status.proto
               ${TRIAX_PROTO_DIR}/google/rpc/error_details.proto)
set(rpc_stubs ${TRIAX_PY_OUT}/google/rpc/status_pb2.py ${TRIAX_PY_OUT}/google/rpc/error_details_pb2.py)
add_custom_command(
  OUTPUT ${py_stubs} ${rpc_stubs} ${TRIAX_PY_OUT}/triax/v1/__init__.py
  COMMAND ${CMAKE_COMMAND} -E make_directory ${TRIAX_PY_OUT}/triax/v1
  COMMAND protobuf::protoc -I ${TRIAX_PROTO_DIR} --python_out=${TRIAX_PY_OUT} ${proto_files}
          ${rpc_protos}
  COMMAND protobuf::protoc -I ${TRIAX_PROTO_DIR} --grpc_python_out=${TRIAX_PY_OUT}
          --plugin=protoc-gen-grpc_python=${TRIAX_GRPC_PYTHON_PLUGIN}
          ${TRIAX_PROTO_DIR}/triax/v1/triax.proto
  COMMAND ${CMAKE_COMMAND} -E touch ${TRIAX_PY_OUT}/triax/v1/__init__.py
  DEPENDS ${proto_files} ${rpc_protos}
  COMMENT "Python stubs of proto/triax/v1 (build/python/triax/v1)"
  VERBATIM)

file(GLOB TRIAX_PY_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/triax/*.py)
set(py_copies)
foreach(src ${TRIAX_PY_SOURCES})
  get_filename_component(name ${src} NAME)
  add_custom_command(OUTPUT ${TRIAX_PY_OUT}/triax/${name}
                     COMMAND ${CMAKE_COMMAND} -E copy ${src} ${TRIAX_PY_OUT}/triax/${name}
                     DEPENDS ${src} VERBATIM)
  list(APPEND py_copies ${TRIAX_PY_OUT}/triax/${name})
endforeach()
add_custom_target(triax_python ALL DEPENDS ${py_stubs} ${py_copies})
