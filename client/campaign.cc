// `triax campaign submit PRESET [--scale S] [--name N]`.
#include <grpcpp/grpcpp.h>

#include <cstdio>

#include "analysis/analysis.h"
#include "client/remote.h"

namespace triax::client {

int RunCampaignSubmit(const RemoteOptions& o, const CampaignSubmitArgs& a) {
  auto stub = MakeStub(o);
  grpc::ClientContext ctx;
  PrepareContext(&ctx, o, 120);
  v1::SubmitCampaignRequest req;
  req.set_preset(a.preset);
  req.set_scale(a.scale);
  req.set_name(a.name.empty() ? a.preset : a.name);
  v1::SubmitCampaignResponse resp;
  grpc::Status st = stub->SubmitCampaign(&ctx, req, &resp);
  if (!st.ok()) return PrintError(st);
  std::printf("campaign %s: %s\n", resp.id().c_str(), resp.description().c_str());
  for (const std::string& id : resp.job_ids()) std::printf("%s\n", id.c_str());
  return 0;
}

}  // namespace triax::client

namespace triax::client {
namespace {

// Every job of a campaign, in submission order.
grpc::Status CampaignJobs(v1::Triax::Stub* stub, const RemoteOptions& o, const std::string& id,
                          std::vector<v1::Job>* out) {
  std::string token;
  do {
    grpc::ClientContext ctx;
    PrepareContext(&ctx, o);
    v1::ListJobsRequest req;
    req.set_campaign_id(id);
    req.set_page_size(1000);
    req.set_page_token(token);
    v1::ListJobsResponse resp;
    grpc::Status st = stub->ListJobs(&ctx, req, &resp);
    if (!st.ok()) return st;
    for (auto& j : *resp.mutable_jobs()) out->push_back(std::move(j));
    token = resp.next_page_token();
  } while (!token.empty());
  return grpc::Status::OK;
}

}  // namespace

int RunCampaignShow(const RemoteOptions& o, const std::string& id) {
  auto stub = MakeStub(o);
  std::vector<v1::Job> jobs;
  if (grpc::Status st = CampaignJobs(stub.get(), o, id, &jobs); !st.ok()) return PrintError(st);
  if (jobs.empty()) {
    std::fprintf(stderr, "triax: NOT_FOUND: no job carries campaign id %s\n", id.c_str());
    return 1;
  }
  int count[6] = {0, 0, 0, 0, 0, 0};
  double wall_done = 0.0, progress_sum = 0.0;
  for (const v1::Job& j : jobs) {
    ++count[j.state() >= 0 && j.state() < 6 ? j.state() : 0];
    progress_sum += j.progress();
    if (j.state() == v1::JOB_STATE_COMPLETED) wall_done += j.result().wall_time_s();
  }
  const int total = static_cast<int>(jobs.size());
  const int done = count[v1::JOB_STATE_COMPLETED];
  std::printf(
      "campaign %s: %d jobs: %d completed, %d failed, %d cancelled, %d running, %d queued\n",
      id.c_str(), total, done, count[v1::JOB_STATE_FAILED], count[v1::JOB_STATE_CANCELLED],
      count[v1::JOB_STATE_RUNNING], count[v1::JOB_STATE_QUEUED]);
  if (done > 0 && progress_sum < total) {
    // Rough: the mean wall time of the completed jobs times the work left, one worker.
    std::printf("progress %.1f%%; ETA ~%.0f s per worker (mean %.1f s per completed job)\n",
                100.0 * progress_sum / total, (total - progress_sum) * wall_done / done,
                wall_done / done);
  }
  return 0;
}

}  // namespace triax::client
