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
// A host (no port; an IPv6 literal with or without brackets) that is this machine's loopback:
// "localhost", or an address literal inet_pton parses into 127.0.0.0/8, ::1 or
// ::ffff:127.x.y.z. A name is never parsed by its text ("127.0.0.1.example.com" is not).
bool IsLoopbackHost(const std::string& host);

}  // namespace triax::server
