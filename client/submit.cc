// `triax submit [SPEC.json] [flags] [--watch]`: stores a job on the daemon, prints its id.
#include <google/protobuf/util/json_util.h>
#include <grpcpp/grpcpp.h>

#include <fstream>
#include <iostream>
#include <sstream>

#include "client/remote.h"

namespace triax::client {

int RunSubmit(const RemoteOptions& o, const SubmitArgs& a) {
  v1::JobSpec spec;
  if (!a.spec_file.empty()) {
    std::ifstream f(a.spec_file);
    if (!f) {
      std::cerr << "triax: cannot read " << a.spec_file << "\n";
      return 2;
    }
    std::stringstream ss;
    ss << f.rdbuf();
    google::protobuf::util::JsonParseOptions opt;
    opt.ignore_unknown_fields = false;
    auto st = google::protobuf::util::JsonStringToMessage(ss.str(), &spec, opt);
    if (!st.ok()) {
      std::cerr << "triax: " << a.spec_file << " is not a valid job spec: " << st.message() << "\n";
      return 2;
    }
  }
  if (!a.name.empty()) spec.set_name(a.name);
  if (a.clumps) spec.set_num_clumps(*a.clumps);
  if (a.pressure_pa) spec.set_confining_pressure_pa(*a.pressure_pa);
  if (a.inertial_number) spec.mutable_shear()->set_inertial_number(*a.inertial_number);
  if (a.stop_strain) spec.mutable_shear()->set_stop_strain(*a.stop_strain);
  if (a.threads) spec.mutable_numerics()->set_threads(*a.threads);
  if (a.seed) spec.set_seed(*a.seed);
  if (a.priority) spec.set_priority(*a.priority);

  auto stub = MakeStub(o);
  grpc::ClientContext ctx;
  PrepareContext(&ctx, o);
  v1::SubmitJobRequest req;
  *req.mutable_spec() = spec;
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
