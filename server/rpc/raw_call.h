// Raw (ByteBuffer) callback methods, so that a request that does not parse is answered
// INVALID_ARGUMENT with a message saying so. gRPC's typed callback handlers (1.51) drop the
// deserialization status and answer UNIMPLEMENTED with an empty message
// (grpcpp/impl/codegen/server_callback_handlers.h: "if deserialization or reactor creator
// failed"), which reads as a missing method; a raw method parses the bytes itself.
//
// Thread safety: pure functions.
#pragma once

#include <grpcpp/grpcpp.h>
#include <grpcpp/impl/codegen/proto_utils.h>

#include <string>

#include "core/status.h"
#include "server/rpc/auth.h"
#include "server/rpc/status_conversion.h"

namespace triax::server {

// The request's bytes as a Req; InvalidArgument "request: ... could not be parsed ..." when
// they are not one (truncated, a bad tag, a string field that is not UTF-8, ...).
template <typename Req>
Status ParseRequest(const grpc::ByteBuffer& wire, Req* req) {
  grpc::ByteBuffer copy(wire);  // Deserialize consumes its buffer; the copy shares the slices
  const size_t bytes = copy.Length();
  if (grpc::SerializationTraits<Req>::Deserialize(&copy, req).ok()) return Status::Ok();
  return Status::InvalidArgument("request: the " + std::to_string(bytes) +
                                 " bytes received could not be parsed as a " +
                                 Req::descriptor()->full_name());
}

// Serializes a message into the reply's buffer. Internal on failure (never for triax's).
template <typename Msg>
Status SerializeReply(const Msg& m, grpc::ByteBuffer* wire) {
  bool own = false;
  grpc::Status st = grpc::SerializationTraits<Msg>::Serialize(m, wire, &own);
  if (st.ok()) return Status::Ok();
  return Status::Internal("reply could not be serialized: " + st.error_message());
}

// One raw unary call: the token (`token` empty: none), then the request parsed as Req, then
// `body(const Req&, Resp*) -> Status`, then the reply serialized; finished at once.
template <typename Req, typename Resp, typename F>
grpc::ServerUnaryReactor* RawUnary(grpc::CallbackServerContext* ctx, const std::string& token,
                                   const grpc::ByteBuffer* wire_req, grpc::ByteBuffer* wire_resp,
                                   F&& body) {
  auto* reactor = ctx->DefaultReactor();
  Status st = CheckToken(*ctx, token);
  Req req;
  Resp resp;
  if (st.ok()) st = ParseRequest(*wire_req, &req);
  if (st.ok()) st = body(req, &resp);
  if (st.ok()) st = SerializeReply(resp, wire_resp);
  reactor->Finish(ToGrpcStatus(st));
  return reactor;
}

}  // namespace triax::server
