// TriaxWorkerServiceImpl: the gRPC shell of worker.proto over SlurmExecutor (callback API,
// unary calls). Authentication is the per-job credential each request carries (checked by
// the executor), not the daemon's bearer token: a worker on a node never holds that token.
//
// Lifetime: the grpc::Server must be shut down (Shutdown + Wait) before this is destroyed.
#pragma once

#include "server/jobs/slurm_executor.h"
#include "triax/v1/worker.grpc.pb.h"

namespace triax::server {

class TriaxWorkerServiceImpl final : public v1::TriaxWorker::CallbackService {
 public:
  // `executor` is borrowed.
  explicit TriaxWorkerServiceImpl(SlurmExecutor* executor) : executor_(executor) {}

  grpc::ServerUnaryReactor* FetchJob(grpc::CallbackServerContext* ctx,
                                     const v1::FetchJobRequest* req,
                                     v1::FetchJobResponse* resp) override;
  grpc::ServerUnaryReactor* PushSamples(grpc::CallbackServerContext* ctx,
                                        const v1::PushSamplesRequest* req,
                                        v1::PushSamplesResponse* resp) override;
  grpc::ServerUnaryReactor* SaveCheckpoint(grpc::CallbackServerContext* ctx,
                                           const v1::SaveCheckpointRequest* req,
                                           v1::SaveCheckpointResponse* resp) override;
  grpc::ServerUnaryReactor* Finish(grpc::CallbackServerContext* ctx, const v1::FinishRequest* req,
                                   v1::FinishResponse* resp) override;
  grpc::ServerUnaryReactor* PutSnapshot(grpc::CallbackServerContext* ctx,
                                        const v1::PutSnapshotRequest* req,
                                        v1::PutSnapshotResponse* resp) override;
  grpc::ServerUnaryReactor* Heartbeat(grpc::CallbackServerContext* ctx,
                                      const v1::HeartbeatRequest* req,
                                      v1::HeartbeatResponse* resp) override;

 private:
  SlurmExecutor* executor_;
};

}  // namespace triax::server
