# triax-worker: the standalone worker a cluster scheduler (Slurm) runs on the nodes.
# It talks to triaxd's TriaxWorker service (worker.proto) and runs the protocol in-process.
add_executable(triax-worker main.cc remote_worker.cc)
target_include_directories(triax-worker PRIVATE ${CMAKE_SOURCE_DIR})
target_link_libraries(triax-worker PRIVATE triax_proto triax_protocol CLI11::CLI11 spdlog::spdlog)
