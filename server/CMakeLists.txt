# The service: store (SQLite), jobs (queue, workers, fan-out), rpc (gRPC shell), triaxd.
# Arrows: rpc -> jobs -> store; jobs -> triax_protocol (runner.h). Only rpc sees grpcpp.

# triax_store: Store interface + SqliteStore. Needs: core, proto messages, sqlite3.
file(GLOB TRIAX_STORE_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/store/*.cc)
add_library(triax_store STATIC ${TRIAX_STORE_SOURCES})
target_include_directories(triax_store PUBLIC ${CMAKE_SOURCE_DIR})
find_package(OpenSSL REQUIRED)  # SHA-256: checkpoints bound to their job's spec
target_link_libraries(triax_store PUBLIC triax_core triax_proto_msgs PRIVATE SQLite::SQLite3 spdlog::spdlog OpenSSL::Crypto)

# triax_jobs: JobQueue, WorkerPool, ProgressHub, WatchCursor, JobService. No gRPC.
file(GLOB TRIAX_JOBS_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/jobs/*.cc)
add_library(triax_jobs STATIC ${TRIAX_JOBS_SOURCES})
# OpenSSL (found above): SHA-256 and RAND_bytes for the Slurm workers' credentials.
target_link_libraries(triax_jobs PUBLIC triax_store triax_protocol triax_analysis Threads::Threads PRIVATE spdlog::spdlog OpenSSL::Crypto)

# triax_rpc: TriaxServiceImpl, status conversion, token check.
file(GLOB TRIAX_RPC_SOURCES CONFIGURE_DEPENDS ${CMAKE_CURRENT_SOURCE_DIR}/rpc/*.cc)
add_library(triax_rpc STATIC ${TRIAX_RPC_SOURCES})
target_link_libraries(triax_rpc PUBLIC triax_jobs triax_proto PRIVATE spdlog::spdlog)

add_executable(triaxd triaxd.cc)
target_link_libraries(triaxd PRIVATE triax_rpc triax_jobs triax_store CLI11::CLI11 spdlog::spdlog)
