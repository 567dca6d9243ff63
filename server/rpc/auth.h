// Bearer-token check for every call: metadata "authorization: Bearer <token>", compared in
// constant time. An empty expected token disables the check (loopback without --token-file).
#pragma once

#include <grpcpp/server_context.h>

#include <string>

#include "core/status.h"

namespace triax::server {

// True when a and b are equal; the time depends only on their lengths.
bool ConstantTimeEquals(const std::string& a, const std::string& b);

// OK, or UNAUTHENTICATED when `expected` is set and the call does not carry it.
Status CheckToken(const grpc::ServerContextBase& ctx, const std::string& expected);

// True for addresses that stay on this machine: 127.0.0.0/8, ::1, localhost, unix sockets.
bool IsLoopbackAddress(const std::string& listen);

}  // namespace triax::server
