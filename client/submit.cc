// `triax submit [SPEC.json] [--FIELD VALUE]... [--watch]`: stores a job on the daemon, prints
// its id. The flags are the spec fields of spec_fields.h (the same as `run --local`).
#include <grpcpp/grpcpp.h>

#include <iostream>

#include "client/remote.h"
#include "client/spec_input.h"

namespace triax::client {

int RunSubmit(const RemoteOptions& o, const SubmitArgs& a) {
  auto spec = LoadJobSpec(a.spec_file, a.sets);
  if (!spec.ok()) {
    std::cerr << "triax: " << spec.status().message() << "\n";
    return 2;
  }

  auto stub = MakeStub(o);
  grpc::ClientContext ctx;
  PrepareContext(&ctx, o);
  v1::SubmitJobRequest req;
  *req.mutable_spec() = std::move(*spec);
  v1::SubmitJobResponse resp;
  grpc::Status st = stub->SubmitJob(&ctx, req, &resp);
  if (!st.ok()) return PrintError(st);
  std::cout << resp.id() << std::endl;
  if (!a.watch) return 0;
  WatchArgs w;
  w.id = resp.id();
  return RunWatch(o, w);
}

}  // namespace triax::client
