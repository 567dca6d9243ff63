// `triax cancel ID`: cancels a queued or running job; prints its state afterwards.
// `triax info [--json]`: the daemon's version, workers and queue.
#include <grpcpp/grpcpp.h>

#include <chrono>
#include <cstdio>
#include <thread>

#include "client/remote.h"

namespace triax::client {

int RunCancel(const RemoteOptions& o, const std::string& id) {
  auto stub = MakeStub(o);
  v1::Job j;
  {
    grpc::ClientContext ctx;
    PrepareContext(&ctx, o);
    v1::CancelJobRequest req;
    req.set_id(id);
    grpc::Status st = stub->CancelJob(&ctx, req, &j);
    if (!st.ok()) return PrintError(st);
  }
  // CancelJob returns at once; a running job stops within about a second: wait for it here.
  const auto deadline = std::chrono::steady_clock::now() + kCancelWait;
  while (!IsFinal(j.state()) && std::chrono::steady_clock::now() < deadline) {
    std::this_thread::sleep_for(std::chrono::milliseconds(50));
    grpc::ClientContext ctx;
    PrepareContext(&ctx, o);
    v1::GetJobRequest req;
    req.set_id(id);
    v1::Job now;
    if (grpc::Status st = stub->GetJob(&ctx, req, &now); !st.ok()) return PrintError(st);
    j = std::move(now);
  }
  std::printf("%s %s%s\n", j.id().c_str(), StateName(j.state()).c_str(),
              IsFinal(j.state()) ? "" : " (stop requested; it ends CANCELLED)");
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
