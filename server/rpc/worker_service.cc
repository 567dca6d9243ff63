#include "server/rpc/worker_service.h"

#include "server/rpc/raw_call.h"

namespace triax::server {
namespace {

template <typename Resp, typename R>
Status Take(R&& r, Resp* resp) {
  if (!r.ok()) return r.status();
  *resp = std::move(*r);
  return Status::Ok();
}

}  // namespace

// No bearer token (""): the per-attempt credential in each request is checked by the
// executor.

grpc::ServerUnaryReactor* TriaxWorkerServiceImpl::FetchJob(grpc::CallbackServerContext* ctx,
                                                           const grpc::ByteBuffer* wire_req,
                                                           grpc::ByteBuffer* wire_resp) {
  return RawUnary<v1::FetchJobRequest, v1::FetchJobResponse>(
      ctx, "", wire_req, wire_resp,
      [&](const v1::FetchJobRequest& req, v1::FetchJobResponse* resp) {
        return Take(executor_->Fetch(req), resp);
      });
}

grpc::ServerUnaryReactor* TriaxWorkerServiceImpl::PushSamples(grpc::CallbackServerContext* ctx,
                                                              const grpc::ByteBuffer* wire_req,
                                                              grpc::ByteBuffer* wire_resp) {
  return RawUnary<v1::PushSamplesRequest, v1::PushSamplesResponse>(
      ctx, "", wire_req, wire_resp,
      [&](const v1::PushSamplesRequest& req, v1::PushSamplesResponse* resp) {
        return Take(executor_->PushSamples(req), resp);
      });
}

grpc::ServerUnaryReactor* TriaxWorkerServiceImpl::SaveCheckpoint(grpc::CallbackServerContext* ctx,
                                                                 const grpc::ByteBuffer* wire_req,
                                                                 grpc::ByteBuffer* wire_resp) {
  return RawUnary<v1::SaveCheckpointRequest, v1::SaveCheckpointResponse>(
      ctx, "", wire_req, wire_resp,
      [&](const v1::SaveCheckpointRequest& req, v1::SaveCheckpointResponse* resp) {
        return Take(executor_->SaveCheckpoint(req), resp);
      });
}

grpc::ServerUnaryReactor* TriaxWorkerServiceImpl::Finish(grpc::CallbackServerContext* ctx,
                                                         const grpc::ByteBuffer* wire_req,
                                                         grpc::ByteBuffer* wire_resp) {
  return RawUnary<v1::FinishRequest, v1::FinishResponse>(
      ctx, "", wire_req, wire_resp,
      [&](const v1::FinishRequest& req, v1::FinishResponse*) { return executor_->Finish(req); });
}

grpc::ServerUnaryReactor* TriaxWorkerServiceImpl::PutSnapshot(grpc::CallbackServerContext* ctx,
                                                              const grpc::ByteBuffer* wire_req,
                                                              grpc::ByteBuffer* wire_resp) {
  return RawUnary<v1::PutSnapshotRequest, v1::PutSnapshotResponse>(
      ctx, "", wire_req, wire_resp,
      [&](const v1::PutSnapshotRequest& req, v1::PutSnapshotResponse*) {
        return executor_->PutSnapshot(req);
      });
}

grpc::ServerUnaryReactor* TriaxWorkerServiceImpl::Heartbeat(grpc::CallbackServerContext* ctx,
                                                            const grpc::ByteBuffer* wire_req,
                                                            grpc::ByteBuffer* wire_resp) {
  return RawUnary<v1::HeartbeatRequest, v1::HeartbeatResponse>(
      ctx, "", wire_req, wire_resp, [&](const v1::HeartbeatRequest& req, v1::HeartbeatResponse*) {
        return executor_->Heartbeat(req);
      });
}

}  // namespace triax::server
