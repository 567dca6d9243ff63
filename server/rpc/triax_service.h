// TriaxServiceImpl: the gRPC shell over JobService (callback API, raw methods). Each method
// checks the token, parses its request (INVALID_ARGUMENT when the bytes are not one), calls
// one domain handler and converts its Status (status_conversion.cc).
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

// Every method raw (ByteBuffer): the request is parsed by RawUnary / the watch (raw_call.h),
// so bytes that are not the request are INVALID_ARGUMENT saying so, not gRPC's empty
// UNIMPLEMENTED.
using RawTriaxService =
    v1::Triax::WithRawCallbackMethod_SubmitJob<v1::Triax::WithRawCallbackMethod_GetJob<
        v1::Triax::WithRawCallbackMethod_ListJobs<v1::Triax::WithRawCallbackMethod_CancelJob<
            v1::Triax::WithRawCallbackMethod_WatchJob<v1::Triax::WithRawCallbackMethod_GetSamples<
                v1::Triax::WithRawCallbackMethod_ListSnapshots<
                    v1::Triax::WithRawCallbackMethod_GetSnapshot<
                        v1::Triax::WithRawCallbackMethod_GetServerInfo<
                            v1::Triax::WithRawCallbackMethod_SubmitCampaign<
                                v1::Triax::WithRawCallbackMethod_GetCampaign<
                                    v1::Triax::WithRawCallbackMethod_ListCampaigns<
                                        v1::Triax::WithRawCallbackMethod_CancelCampaign<
                                            v1::Triax::WithRawCallbackMethod_WatchCampaign<
                                                v1::Triax::WithRawCallbackMethod_Analyze<
                                                    v1::Triax::Service>>>>>>>>>>>>>>>;

class TriaxServiceImpl final : public RawTriaxService {
 public:
  // `jobs` is borrowed. An empty `token` accepts every call.
  TriaxServiceImpl(JobService* jobs, std::string token);
  ~TriaxServiceImpl() override;

  grpc::ServerUnaryReactor* SubmitJob(grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* req,
                                      grpc::ByteBuffer* resp) override;
  grpc::ServerUnaryReactor* GetJob(grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* req,
                                   grpc::ByteBuffer* resp) override;
  grpc::ServerUnaryReactor* ListJobs(grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* req,
                                     grpc::ByteBuffer* resp) override;
  grpc::ServerUnaryReactor* CancelJob(grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* req,
                                      grpc::ByteBuffer* resp) override;
  grpc::ServerWriteReactor<grpc::ByteBuffer>* WatchJob(grpc::CallbackServerContext* ctx,
                                                       const grpc::ByteBuffer* req) override;
  grpc::ServerUnaryReactor* GetSamples(grpc::CallbackServerContext* ctx,
                                       const grpc::ByteBuffer* req,
                                       grpc::ByteBuffer* resp) override;
  grpc::ServerUnaryReactor* ListSnapshots(grpc::CallbackServerContext* ctx,
                                          const grpc::ByteBuffer* req,
                                          grpc::ByteBuffer* resp) override;
  grpc::ServerUnaryReactor* GetSnapshot(grpc::CallbackServerContext* ctx,
                                        const grpc::ByteBuffer* req,
                                        grpc::ByteBuffer* resp) override;
  grpc::ServerUnaryReactor* GetServerInfo(grpc::CallbackServerContext* ctx,
                                          const grpc::ByteBuffer* req,
                                          grpc::ByteBuffer* resp) override;
  grpc::ServerUnaryReactor* SubmitCampaign(grpc::CallbackServerContext* ctx,
                                           const grpc::ByteBuffer* req,
                                           grpc::ByteBuffer* resp) override;
  grpc::ServerUnaryReactor* GetCampaign(grpc::CallbackServerContext* ctx,
                                        const grpc::ByteBuffer* req,
                                        grpc::ByteBuffer* resp) override;
  grpc::ServerUnaryReactor* ListCampaigns(grpc::CallbackServerContext* ctx,
                                          const grpc::ByteBuffer* req,
                                          grpc::ByteBuffer* resp) override;
  grpc::ServerUnaryReactor* CancelCampaign(grpc::CallbackServerContext* ctx,
                                           const grpc::ByteBuffer* req,
                                           grpc::ByteBuffer* resp) override;
  grpc::ServerWriteReactor<grpc::ByteBuffer>* WatchCampaign(grpc::CallbackServerContext* ctx,
                                                            const grpc::ByteBuffer* req) override;
  grpc::ServerUnaryReactor* Analyze(grpc::CallbackServerContext* ctx, const grpc::ByteBuffer* req,
                                    grpc::ByteBuffer* resp) override;

 private:
  JobService* jobs_;
  AnalysisService analysis_;  // over jobs_->store()
  std::string token_;
  Executor executor_;
};

}  // namespace triax::server
