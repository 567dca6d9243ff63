# The triax CLI. Local commands (lab) call the engine directly; remote ones need triax_proto.
# triax_report: analysis reports as text, JSON and gnuplot charts (no gRPC; tests link it).
file(GLOB TRIAX_REPORT_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/report/*.cc)
add_library(triax_report STATIC ${TRIAX_REPORT_SOURCES})
target_include_directories(triax_report PUBLIC ${CMAKE_SOURCE_DIR})
target_link_libraries(triax_report PUBLIC triax_analysis triax_protocol triax_proto_msgs PRIVATE fmt::fmt)

file(GLOB TRIAX_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
if(TRIAX_CLI_SOURCES)
  add_executable(triax ${TRIAX_CLI_SOURCES})
  target_include_directories(triax PRIVATE ${CMAKE_SOURCE_DIR})
  target_link_libraries(triax PRIVATE triax_proto triax_report triax_analysis triax_protocol triax_dem CLI11::CLI11 spdlog::spdlog)
endif()
add_subdirectory(python)
