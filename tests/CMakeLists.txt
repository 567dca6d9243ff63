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
triax_test_folder(client_tests client triax_report triax_protocol)  # reports, charts, VTK files
if(TARGET client_tests)
  target_compile_definitions(client_tests PRIVATE TRIAX_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
endif()

# The service (server/): store, jobs, rpc over an in-process channel, e2e with real processes.
triax_test_folder(store_tests store triax_store SQLite::SQLite3)
triax_test_folder(jobs_tests jobs triax_jobs triax_report)  # report: the CLI's progress tracker
if(TARGET jobs_tests)
  target_compile_definitions(jobs_tests PRIVATE TRIAX_SOURCE_DIR="${CMAKE_SOURCE_DIR}")  # archives
endif()
triax_test_folder(rpc_tests rpc triax_rpc)
triax_test_folder(e2e_tests e2e triax_proto SQLite::SQLite3)  # sqlite3: integrity checks
if(TARGET e2e_tests)
  target_compile_definitions(e2e_tests PRIVATE TRIAXD_PATH="$<TARGET_FILE:triaxd>"
                                               TRIAX_CLI_PATH="$<TARGET_FILE:triax>"
                                               TRIAX_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(e2e_tests triaxd triax)
endif()

# The service benchmark (not a test): build/tests/service_bench
add_executable(service_bench bench/service_bench.cc)
target_include_directories(service_bench PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
target_link_libraries(service_bench PRIVATE triax_store triax_jobs triax_proto)
target_compile_definitions(service_bench PRIVATE TRIAXD_PATH="$<TARGET_FILE:triaxd>")
add_dependencies(service_bench triaxd)

# Slurm (label `slurm`): triaxd --executor slurm on a one-node test cluster, which the ctest
# fixture slurm_cluster starts and stops (deploy/slurm/test-cluster.sh; needs root and the
# Slurm packages). If the cluster cannot start, the fixture fails and so do these tests.
file(GLOB TRIAX_SLURM_TEST_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/slurm/*_test.cc)
if(TRIAX_SLURM_TEST_SOURCES)
  set(TRIAX_SLURM_TEST_DIR /tmp/triax-slurm)
  add_executable(slurm_tests ${TRIAX_SLURM_TEST_SOURCES})
  target_include_directories(slurm_tests PRIVATE ${CMAKE_CURRENT_SOURCE_DIR})
  target_link_libraries(slurm_tests PRIVATE triax_proto GTest::gtest_main)
  target_compile_definitions(slurm_tests PRIVATE TRIAXD_PATH="$<TARGET_FILE:triaxd>"
                                                 TRIAX_CLI_PATH="$<TARGET_FILE:triax>"
                                                 TRIAX_WORKER_PATH="$<TARGET_FILE:triax-worker>"
                                                 TRIAX_SOURCE_DIR="${CMAKE_SOURCE_DIR}")
  add_dependencies(slurm_tests triaxd triax triax-worker)
  gtest_discover_tests(slurm_tests DISCOVERY_TIMEOUT 60 PROPERTIES
    LABELS slurm FIXTURES_REQUIRED slurm_cluster RESOURCE_LOCK slurm_node TIMEOUT 240
    ENVIRONMENT "SLURM_CONF=${TRIAX_SLURM_TEST_DIR}/slurm.conf;TRIAX_SLURM_DIR=${TRIAX_SLURM_TEST_DIR}")
  add_test(NAME slurm_cluster_start
           COMMAND bash ${CMAKE_SOURCE_DIR}/deploy/slurm/test-cluster.sh start)
  add_test(NAME slurm_cluster_stop
           COMMAND bash ${CMAKE_SOURCE_DIR}/deploy/slurm/test-cluster.sh stop)
  set_tests_properties(slurm_cluster_start PROPERTIES FIXTURES_SETUP slurm_cluster LABELS slurm
    ENVIRONMENT "TRIAX_SLURM_DIR=${TRIAX_SLURM_TEST_DIR}")
  set_tests_properties(slurm_cluster_stop PROPERTIES FIXTURES_CLEANUP slurm_cluster LABELS slurm
    ENVIRONMENT "TRIAX_SLURM_DIR=${TRIAX_SLURM_TEST_DIR}")
endif()

# The spec/campaign parsers' fuzz target (not a test; deploy/fuzz.sh builds and runs it with
# clang in build-fuzz/): the two parsers' sources, without the engine.
if(TRIAX_FUZZ)
  add_executable(spec_campaign_fuzz fuzz/spec_campaign_fuzz.cc
                 ${CMAKE_SOURCE_DIR}/src/triaxial/job_spec.cc ${CMAKE_SOURCE_DIR}/src/triaxial/campaign.cc
                 ${CMAKE_SOURCE_DIR}/src/triaxial/spec_fields.cc)
  target_include_directories(spec_campaign_fuzz PRIVATE ${CMAKE_SOURCE_DIR}/src)
  target_link_libraries(spec_campaign_fuzz PRIVATE triax_core triax_proto_msgs fmt::fmt)
  target_link_options(spec_campaign_fuzz PRIVATE -fsanitize=fuzzer)
endif()
# The browser view in a real browser (label `browser`): headless Chromium + Selenium against
# a triaxd with --http-listen (tests/browser/browser_test.py; Debian chromium,
# chromium-driver, python3-selenium).
add_test(NAME browser_e2e
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/browser/browser_test.py
                 --triaxd $<TARGET_FILE:triaxd> --triax $<TARGET_FILE:triax>)
set_tests_properties(browser_e2e PROPERTIES LABELS browser TIMEOUT 600)

# The Python client (client/python/triax, assembled with its generated stubs in
# build/python by the triax_python target) against a real triaxd (label `python`), and the
# worked example docs/examples/s2_csl.py (a five-job N = 200 campaign, its CSL chart).
add_test(NAME python_client
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/client_test.py
                 --triaxd $<TARGET_FILE:triaxd> --triax $<TARGET_FILE:triax>)
add_test(NAME python_example_s2_csl
         COMMAND /usr/bin/python3 ${CMAKE_CURRENT_SOURCE_DIR}/python/example_test.py
                 --triaxd $<TARGET_FILE:triaxd> --example ${CMAKE_SOURCE_DIR}/docs/examples/s2_csl.py)
set_tests_properties(python_client python_example_s2_csl PROPERTIES
  LABELS python TIMEOUT 300 ENVIRONMENT "PYTHONPATH=${CMAKE_BINARY_DIR}/python")
