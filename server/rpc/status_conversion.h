// The one conversion between triax::Status and grpc::Status (STYLE §5.4): a cast between
// canonical codes; INTERNAL messages are replaced by a generic one (details are logged);
// every message is cut to 1024 characters. A status's field violations go into the gRPC
// status details: a serialized google.rpc.Status whose details hold one google.rpc.BadRequest
// (proto/google/rpc), which any gRPC client decodes (grpc-status-details-bin).
#pragma once

#include <grpcpp/support/status.h>

#include <vector>

#include "core/status.h"

namespace triax::server {

grpc::Status ToGrpcStatus(const Status& s);
// The field violations in a gRPC status's details (those of every google.rpc.BadRequest in
// it, in order); empty when there are none or the details do not parse.
std::vector<FieldViolation> FieldViolationsOf(const grpc::Status& s);

}  // namespace triax::server
