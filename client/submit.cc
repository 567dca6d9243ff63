// `triax submit [SPEC.json] [--FIELD VALUE]... [--watch] [--dry-run]`: stores a job on the
// daemon, prints its id. The flags are the spec fields of spec_fields.h (the same as `run
// --local`). --dry-run prints the resolved spec (WithDefaults, as the daemon stores it) and
// submits nothing; a submit with neither a file nor a flag says first that it queues the
// study's full test.
#include <google/protobuf/util/json_util.h>
#include <grpcpp/grpcpp.h>

#include <iostream>

#include "client/remote.h"
#include "client/spec_input.h"
#include "triax/v1/json.h"
#include "triaxial/runner.h"

namespace triax::client {

int RunSubmit(const RemoteOptions& o, const SubmitArgs& a) {
  auto spec = LoadJobSpec(a.spec_file, a.sets);
  if (!spec.ok()) {
    std::cerr << "triax: " << spec.status().message() << "\n";
    return 2;
  }
  if (a.dry_run) {
    // What the daemon would store and run: the defaults filled in, then its validation
    // (without the daemon's own limits, --max-clumps and --threads-per-job).
    const v1::JobSpec resolved = protocol::WithDefaults(*spec);
    auto opt = v1::JsonOptions();
    opt.add_whitespace = true;
    std::string json;
    if (!google::protobuf::util::MessageToJsonString(resolved, &json, opt).ok()) {
      std::cerr << "triax: cannot print the spec\n";
      return 1;
    }
    std::cout << json;
    if (json.empty() || json.back() != '\n') std::cout << "\n";
    if (Status s = protocol::ValidateJobSpec(resolved); !s.ok()) {
      std::cerr << "triax: " << s.message() << "\n";
      return 2;
    }
    std::cerr << "triax: --dry-run: nothing submitted\n";
    return 0;
  }
  if (a.spec_file.empty() && a.sets.empty()) {
    const v1::JobSpec full = protocol::WithDefaults(*spec);
    std::cerr << "triax: no spec file and no spec flag: submitting the study's full test, N = "
              << full.num_clumps() << " clumps at P_c = " << full.confining_pressure_pa() / 1e3
              << " kPa to eps_ax = " << full.shear().stop_strain()
              << " (hours on one core); `triax submit --dry-run` prints a spec without "
                 "submitting, `triax cancel ID` stops it\n";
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
