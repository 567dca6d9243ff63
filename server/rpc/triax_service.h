// TriaxServiceImpl: the gRPC shell over JobService (callback API). Each method checks the
// token, calls one domain handler and converts its Status (status_conversion.cc).
// WatchJob runs one reactor per call with one write in flight; the ProgressHub wakes it
// through a small executor thread, so no worker thread ever writes to a network stream.
//
// Lifetime: the grpc::Server must be shut down (Shutdown + Wait) before this is destroyed.
#pragma once

#include <condition_variable>
#include <deque>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

#include "server/jobs/analysis_service.h"
#include "server/jobs/job_service.h"
#include "triax/v1/triax.grpc.pb.h"

namespace triax::server {

// One thread running posted closures in order; Stop() runs the remaining ones and joins.
class Executor {
 public:
  Executor();
  ~Executor();
  void Post(std::function<void()> f);
  void Stop();

 private:
  std::mutex mu_;
  std::condition_variable cv_;
  std::deque<std::function<void()>> tasks_;  // GUARDED_BY(mu_)
  bool stop_ = false;                        // GUARDED_BY(mu_)
  std::thread thread_;
};

class TriaxServiceImpl final : public v1::Triax::CallbackService {
 public:
  // `jobs` is borrowed. An empty `token` accepts every call.
  TriaxServiceImpl(JobService* jobs, std::string token);
  ~TriaxServiceImpl() override;

  grpc::ServerUnaryReactor* SubmitJob(grpc::CallbackServerContext* ctx,
                                      const v1::SubmitJobRequest* req,
                                      v1::SubmitJobResponse* resp) override;
  grpc::ServerUnaryReactor* GetJob(grpc::CallbackServerContext* ctx, const v1::GetJobRequest* req,
                                   v1::Job* resp) override;
  grpc::ServerUnaryReactor* ListJobs(grpc::CallbackServerContext* ctx,
                                     const v1::ListJobsRequest* req,
                                     v1::ListJobsResponse* resp) override;
  grpc::ServerUnaryReactor* CancelJob(grpc::CallbackServerContext* ctx,
                                      const v1::CancelJobRequest* req, v1::Job* resp) override;
  grpc::ServerWriteReactor<v1::WatchEvent>* WatchJob(grpc::CallbackServerContext* ctx,
                                                     const v1::WatchJobRequest* req) override;
  grpc::ServerUnaryReactor* GetSamples(grpc::CallbackServerContext* ctx,
                                       const v1::GetSamplesRequest* req,
                                       v1::GetSamplesResponse* resp) override;
  grpc::ServerUnaryReactor* ListSnapshots(grpc::CallbackServerContext* ctx,
                                          const v1::ListSnapshotsRequest* req,
                                          v1::ListSnapshotsResponse* resp) override;
  grpc::ServerUnaryReactor* GetSnapshot(grpc::CallbackServerContext* ctx,
                                        const v1::GetSnapshotRequest* req,
                                        v1::ParticleSnapshot* resp) override;
  grpc::ServerUnaryReactor* SubmitCampaign(grpc::CallbackServerContext* ctx,
                                           const v1::SubmitCampaignRequest* req,
                                           v1::SubmitCampaignResponse* resp) override;
  grpc::ServerUnaryReactor* GetCampaign(grpc::CallbackServerContext* ctx,
                                        const v1::GetCampaignRequest* req,
                                        v1::Campaign* resp) override;
  grpc::ServerUnaryReactor* ListCampaigns(grpc::CallbackServerContext* ctx,
                                          const v1::ListCampaignsRequest* req,
                                          v1::ListCampaignsResponse* resp) override;
  grpc::ServerUnaryReactor* CancelCampaign(grpc::CallbackServerContext* ctx,
                                           const v1::CancelCampaignRequest* req,
                                           v1::Campaign* resp) override;
  grpc::ServerWriteReactor<v1::CampaignEvent>* WatchCampaign(
      grpc::CallbackServerContext* ctx, const v1::WatchCampaignRequest* req) override;
  grpc::ServerUnaryReactor* GetServerInfo(grpc::CallbackServerContext* ctx,
                                          const v1::GetServerInfoRequest* req,
                                          v1::ServerInfo* resp) override;
  grpc::ServerUnaryReactor* Analyze(grpc::CallbackServerContext* ctx, const v1::AnalyzeRequest* req,
                                    v1::AnalysisReport* resp) override;

 private:
  JobService* jobs_;
  AnalysisService analysis_;  // over jobs_->store()
  std::string token_;
  Executor executor_;
};

}  // namespace triax::server
