# One test binary per folder; each folder's *_test.cc files are picked up by glob.
function(triax_test_folder name folder)
  file(GLOB srcs CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/${folder}/*_test.cc)
  if(srcs)
    add_executable(${name} ${srcs})
    target_include_directories(${name} PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
    target_link_libraries(${name} PRIVATE ${ARGN} GTest::gtest_main GTest::gmock)
    gtest_discover_tests(${name} DISCOVERY_TIMEOUT 60)
  endif()
endfunction()

triax_test_folder(core_tests core triax_core)
triax_test_folder(dem_tests dem triax_dem)
triax_test_folder(triaxial_tests triaxial triax_protocol)
triax_test_folder(analysis_tests analysis triax_analysis)
triax_test_folder(client_tests client triax_report)  # the CLI's report printing and charts

# The service (server/): store, jobs, rpc over an in-process channel, e2e with real processes.
triax_test_folder(store_tests store triax_store)
triax_test_folder(jobs_tests jobs triax_jobs)
triax_test_folder(rpc_tests rpc triax_rpc)
triax_test_folder(e2e_tests e2e triax_proto)
if(TARGET e2e_tests)
  target_compile_definitions(e2e_tests PRIVATE TRIAXD_PATH="$<TARGET_FILE:triaxd>"
                                               TRIAX_CLI_PATH="$<TARGET_FILE:triax>")
  add_dependencies(e2e_tests triaxd triax)
endif()

# The service benchmark (not a test): build/tests/service_bench
add_executable(service_bench bench/service_bench.cc)
target_include_directories(service_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(service_bench PRIVATE triax_store triax_jobs triax_proto)
target_compile_definitions(service_bench PRIVATE TRIAXD_PATH="$<TARGET_FILE:triaxd>")
add_dependencies(service_bench triaxd)
