# The service: store (SQLite), jobs (queue, workers, fan-out), rpc (gRPC shell), triaxd.
# Arrows: rpc -> jobs -> store; jobs -> triax_protocol (runner.h). Only rpc sees grpcpp.

# triax_store: Store interface + SqliteStore. Needs: core, proto messages, sqlite3.
file(GLOB TRIAX_STORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/store/*.cc)
add_library(triax_store STATIC ${TRIAX_STORE_SOURCES})
target_include_directories(triax_store PUBLIC ${CMAKE_SOURCE_DIR})
find_package(OpenSSL REQUIRED)  # SHA-256: checkpoints bound to their job's spec
find_package(ZLIB REQUIRED)  # snapshots are stored compressed
target_link_libraries(triax_store PUBLIC triax_core triax_proto_msgs PRIVATE SQLite::SQLite3 spdlog::spdlog OpenSSL::Crypto ZLIB::ZLIB)

# triax_jobs: JobQueue, WorkerPool, ProgressHub, WatchCursor, JobService. No gRPC.
file(GLOB TRIAX_JOBS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/jobs/*.cc)
add_library(triax_jobs STATIC ${TRIAX_JOBS_SOURCES})
# OpenSSL (found above): SHA-256 and RAND_bytes for the Slurm workers' credentials.
target_link_libraries(triax_jobs PUBLIC triax_store triax_protocol triax_analysis Threads::Threads PRIVATE spdlog::spdlog OpenSSL::Crypto)

# triax_rpc: TriaxServiceImpl, status conversion, token check.
file(GLOB TRIAX_RPC_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/rpc/*.cc)
add_library(triax_rpc STATIC ${TRIAX_RPC_SOURCES})
target_link_libraries(triax_rpc PUBLIC triax_jobs triax_proto PRIVATE spdlog::spdlog)

# triax_http: the browser view (cpp-httplib, SSE), beside rpc, fed by JobService and its hub.
set(TRIAX_HTTP_ASSETS app.js app.css jobs.html job.html campaign.html login.html
    vendor/uplot-1.6.30/uPlot.iife.min.js vendor/uplot-1.6.30/uPlot.min.css
    vendor/uplot-1.6.30/LICENSE)
list(TRANSFORM TRIAX_HTTP_ASSETS PREPEND ${CMAKE_CURRENT_SOURCE_DIR}/http/assets/)
add_custom_command(
  OUTPUT ${CMAKE_CURRENT_BINARY_DIR}/http_assets.cc
  COMMAND ${CMAKE_COMMAND} -DSRC=${CMAKE_CURRENT_SOURCE_DIR}/http/assets
          -DOUT=${CMAKE_CURRENT_BINARY_DIR}/http_assets.cc -P ${CMAKE_CURRENT_SOURCE_DIR}/http/embed.cmake
  DEPENDS ${TRIAX_HTTP_ASSETS} ${CMAKE_CURRENT_SOURCE_DIR}/http/embed.cmake
  COMMENT "Embedding the browser view's files")
add_library(triax_http STATIC http/http_server.cc ${CMAKE_CURRENT_BINARY_DIR}/http_assets.cc)
# Debian's libcpp-httplib-dev is a compiled library; its .pc file carries the defines it was
# built with (OpenSSL, zlib, brotli), which the header must see too.
find_package(PkgConfig REQUIRED)
pkg_check_modules(HTTPLIB REQUIRED IMPORTED_TARGET cpp-httplib)
target_link_libraries(triax_http PUBLIC triax_jobs PRIVATE triax_rpc spdlog::spdlog PkgConfig::HTTPLIB)

add_executable(triaxd triaxd.cc)
target_link_libraries(triaxd PRIVATE triax_http triax_rpc triax_jobs triax_store CLI11::CLI11 spdlog::spdlog)
