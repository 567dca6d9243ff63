// TriaxWorkerServiceImpl: the gRPC shell of worker.proto over SlurmExecutor (callback API,
// unary calls). Authentication is the per-job credential each request carries (checked by
// the executor), not the daemon's bearer token: a worker on a node never holds that token.
//
// Lifetime: the grpc::Server must be shut down (Shutdown + Wait) before this is destroyed.
#pragma once

#include "server/jobs/slurm_executor.h"
#include "triax/v1/worker.grpc.pb.h"

namespace triax::server {

// Raw methods (server/rpc/raw_call.h): a request that does not parse is INVALID_ARGUMENT.
using RawTriaxWorkerService = v1::TriaxWorker::WithRawCallbackMethod_FetchJob<
    v1::TriaxWorker::WithRawCallbackMethod_PushSamples<
        v1::TriaxWorker::WithRawCallbackMethod_SaveCheckpoint<
            v1::TriaxWorker::WithRawCallbackMethod_Finish<
                v1::TriaxWorker::WithRawCallbackMethod_PutSnapshot<
                    v1::TriaxWorker::WithRawCallbackMethod_Heartbeat<v1::TriaxWorker::Service>>>>>>;

class TriaxWorkerServiceImpl final : public RawTriaxWorkerService {
 public:
  // `executor` is borrowed.
  explicit TriaxWorkerServiceImpl(SlurmExecutor* executor) : executor_(executor) {}

  grpc::ServerUnaryReactor* FetchJob(grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* req,
                                     grpc::ByteBuffer* resp) override;
  grpc::ServerUnaryReactor* PushSamples(grpc::CallbackServerContext* ctx,
                                        const grpc::ByteBuffer* req,
                                        grpc::ByteBuffer* resp) override;
  grpc::ServerUnaryReactor* SaveCheckpoint(grpc::CallbackServerContext* ctx,
                                           const grpc::ByteBuffer* req,
                                           grpc::ByteBuffer* resp) override;
  grpc::ServerUnaryReactor* Finish(grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* req,
                                   grpc::ByteBuffer* resp) override;
  grpc::ServerUnaryReactor* PutSnapshot(grpc::CallbackServerContext* ctx,
                                        const grpc::ByteBuffer* req,
                                        grpc::ByteBuffer* resp) override;
  grpc::ServerUnaryReactor* Heartbeat(grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* req,
                                      grpc::ByteBuffer* resp) override;

 private:
  SlurmExecutor* executor_;
};

}  // namespace triax::server
