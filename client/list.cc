// `triax list [--state S] [--campaign C] [--json]`: the daemon's jobs, oldest first.
#include <grpcpp/grpcpp.h>

#include <cctype>
#include <cstdio>
#include <iostream>

#include "client/remote.h"
#include "client/report/print.h"

namespace triax::client {

int RunList(const RemoteOptions& o, const ListArgs& a) {
  v1::JobState state = v1::JOB_STATE_UNSPECIFIED;
  std::string upper = a.state;  // case-insensitive; the JOB_STATE_ prefix is optional
  for (char& c : upper) c = static_cast<char>(std::toupper(static_cast<unsigned char>(c)));
  if (upper.rfind("JOB_STATE_", 0) != 0) upper = "JOB_STATE_" + upper;
  if (!a.state.empty() &&
      (!v1::JobState_Parse(upper, &state) || state == v1::JOB_STATE_UNSPECIFIED)) {
    std::cerr << "triax: --state: " << a.state
              << " is not one of QUEUED, RUNNING, COMPLETED, FAILED, CANCELLED\n";
    return 2;
  }
  auto stub = MakeStub(o);
  std::string token;
  int printed = 0;
  bool first_page = true;
  do {
    grpc::ClientContext ctx;
    PrepareContext(&ctx, o);
    v1::ListJobsRequest req;
    req.set_state(state);
    req.set_campaign_id(a.campaign);
    req.set_page_size(1000);
    req.set_page_token(token);
    v1::ListJobsResponse resp;
    grpc::Status st = stub->ListJobs(&ctx, req, &resp);
    if (!st.ok()) return PrintError(st);
    if (first_page) {
      first_page = false;
      if (a.json)
        std::printf("[");
      else
        std::printf("%-16s %-10s %7s %10s %8s %6s  %s\n", "ID", "STATE", "N", "P_c[kPa]", "SAMPLES",
                    "PROG", "NAME");
    }
    for (const v1::Job& j : resp.jobs()) {
      if (a.limit > 0 && printed >= a.limit) break;
      if (a.json) {
        std::printf("%s%s", printed ? "," : "", JobToJson(j).c_str());
      } else {
        std::printf("%-16s %-10s %7d %10.4g %8lld %5.0f%%  %s\n", j.id().c_str(),
                    StateName(j.state()).c_str(), j.spec().num_clumps(),
                    j.spec().confining_pressure_pa() / 1e3, static_cast<long long>(j.num_samples()),
                    100 * j.progress(), Printable(j.spec().name()).c_str());
      }
      ++printed;
    }
    token = resp.next_page_token();
  } while (!token.empty() && (a.limit == 0 || printed < a.limit));
  if (a.json) std::printf("]\n");
  return 0;
}

}  // namespace triax::client
