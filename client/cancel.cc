// `triax cancel ID`: cancels a queued or running job; prints its state afterwards.
// `triax info [--json]`: the daemon's version, workers and queue.
#include <grpcpp/grpcpp.h>

#include <cstdio>

#include "client/remote.h"

namespace triax::client {

int RunCancel(const RemoteOptions& o, const std::string& id) {
  auto stub = MakeStub(o);
  grpc::ClientContext ctx;
  PrepareContext(&ctx, o);
  v1::CancelJobRequest req;
  req.set_id(id);
  v1::Job j;
  grpc::Status st = stub->CancelJob(&ctx, req, &j);
  if (!st.ok()) return PrintError(st);
  std::printf("%s %s\n", j.id().c_str(), StateName(j.state()).c_str());
  return 0;
}

int RunInfo(const RemoteOptions& o, bool json) {
  auto stub = MakeStub(o);
  grpc::ClientContext ctx;
  PrepareContext(&ctx, o);
  v1::ServerInfo info;
  grpc::Status st = stub->GetServerInfo(&ctx, v1::GetServerInfoRequest(), &info);
  if (!st.ok()) return PrintError(st);
  if (json) {
    std::printf("%s\n", MessageToJson(info).c_str());
    return 0;
  }
  std::printf("triaxd %s: %d workers x %d threads, %d running, %d queued, database %s\n",
              info.version().c_str(), info.workers(), info.threads_per_job(), info.running(),
              info.queued(), info.database().c_str());
  return 0;
}

}  // namespace triax::client
