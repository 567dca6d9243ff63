// The one conversion between triax::Status and grpc::Status (STYLE §5.4): a cast between
// canonical codes; INTERNAL messages are replaced by a generic one (details are logged);
// every message is cut to 1024 characters.
#pragma once

#include <grpcpp/support/status.h>

#include "core/status.h"

namespace triax::server {

grpc::Status ToGrpcStatus(const Status& s);

}  // namespace triax::server
