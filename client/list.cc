// `triax list [--state S] [--campaign C] [--json]`: the daemon's jobs, oldest first.
#include <grpcpp/grpcpp.h>

#include <cctype>
#include <cstdio>
#include <iostream>
#include <vector>

#include "client/remote.h"
#include "client/report/print.h"
#include "client/report/table.h"

namespace triax::client {
namespace {

// The job table's columns, headed by their proto names (client/report/table.h). progress and
// eta_s are the current phase's (last_sample.phase), as `triax watch` shows them.
const std::vector<Column> kListColumns = {
    {"id"},
    {"state"},
    {"spec.num_clumps"},
    {"spec.confining_pressure_pa"},
    {"num_samples"},
    {"last_sample.phase"},
    {"progress", Column::Format::kPercent},
    {"eta_s", Column::Format::kDuration},
    {"spec.name"},
};

}  // namespace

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
  std::vector<v1::Job> jobs;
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
    for (auto& j : *resp.mutable_jobs()) {
      if (a.limit > 0 && static_cast<int>(jobs.size()) >= a.limit) break;
      jobs.push_back(std::move(j));
    }
    token = resp.next_page_token();
  } while (!token.empty() && (a.limit == 0 || static_cast<int>(jobs.size()) < a.limit));
  if (a.json) {
    std::printf("[");
    for (size_t i = 0; i < jobs.size(); ++i)
      std::printf("%s%s", i ? "," : "", JobToJson(jobs[i]).c_str());
    std::printf("]\n");
    return 0;
  }
  std::vector<const google::protobuf::Message*> rows;
  for (const v1::Job& j : jobs) rows.push_back(&j);
  std::fputs(MessageTable(v1::Job::descriptor(), kListColumns, rows).c_str(), stdout);
  return 0;
}

}  // namespace triax::client
