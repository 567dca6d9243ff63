# The triax CLI. Local commands (lab) call the engine directly; remote ones need triax_proto.
file(GLOB TRIAX_CLI_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/*.cc)
if(TRIAX_CLI_SOURCES)
  add_executable(triax ${TRIAX_CLI_SOURCES})
  target_include_directories(triax PRIVATE ${CMAKE_SOURCE_DIR})
  target_link_libraries(triax PRIVATE triax_proto triax_analysis triax_protocol triax_dem CLI11::CLI11 spdlog::spdlog)
endif()
