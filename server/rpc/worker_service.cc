#include "server/rpc/worker_service.h"

#include "server/rpc/status_conversion.h"

namespace triax::server {
namespace {

template <typename F>
grpc::ServerUnaryReactor* Unary(grpc::CallbackServerContext* ctx, F&& body) {
  auto* reactor = ctx->DefaultReactor();
  reactor->Finish(ToGrpcStatus(body()));
  return reactor;
}

template <typename Resp, typename R>
Status Take(R&& r, Resp* resp) {
  if (!r.ok()) return r.status();
  *resp = std::move(*r);
  return Status::Ok();
}

}  // namespace

grpc::ServerUnaryReactor* TriaxWorkerServiceImpl::FetchJob(grpc::CallbackServerContext* ctx,
                                                           const v1::FetchJobRequest* req,
                                                           v1::FetchJobResponse* resp) {
  return Unary(ctx, [&] { return Take(executor_->Fetch(*req), resp); });
}

grpc::ServerUnaryReactor* TriaxWorkerServiceImpl::PushSamples(grpc::CallbackServerContext* ctx,
                                                              const v1::PushSamplesRequest* req,
                                                              v1::PushSamplesResponse* resp) {
  return Unary(ctx, [&] { return Take(executor_->PushSamples(*req), resp); });
}

grpc::ServerUnaryReactor* TriaxWorkerServiceImpl::SaveCheckpoint(
    grpc::CallbackServerContext* ctx, const v1::SaveCheckpointRequest* req,
    v1::SaveCheckpointResponse* resp) {
  return Unary(ctx, [&] { return Take(executor_->SaveCheckpoint(*req), resp); });
}

grpc::ServerUnaryReactor* TriaxWorkerServiceImpl::Finish(grpc::CallbackServerContext* ctx,
                                                         const v1::FinishRequest* req,
                                                         v1::FinishResponse*) {
  return Unary(ctx, [&] { return executor_->Finish(*req); });
}

grpc::ServerUnaryReactor* TriaxWorkerServiceImpl::PutSnapshot(grpc::CallbackServerContext* ctx,
                                                              const v1::PutSnapshotRequest* req,
                                                              v1::PutSnapshotResponse*) {
  return Unary(ctx, [&] { return executor_->PutSnapshot(*req); });
}

grpc::ServerUnaryReactor* TriaxWorkerServiceImpl::Heartbeat(grpc::CallbackServerContext* ctx,
                                                            const v1::HeartbeatRequest* req,
                                                            v1::HeartbeatResponse*) {
  return Unary(ctx, [&] { return executor_->Heartbeat(*req); });
}

}  // namespace triax::server
