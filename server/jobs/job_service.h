// JobService: the daemon's domain handlers (submit, get, list, cancel, watch, samples,
// info) over the Store, the JobQueue, the WorkerPool and the ProgressHub, with recovery on
// start. It speaks proto messages but knows nothing of gRPC: server/rpc is a thin shell over
// it, and tests call it directly.
//
// Error codes: INVALID_ARGUMENT naming the field and its range (nothing is stored),
// NOT_FOUND for an unknown id, FAILED_PRECONDITION to cancel a finished job,
// RESOURCE_EXHAUSTED for a full queue or a job over the size limit, UNAVAILABLE while
// shutting down, and the store's codes (INTERNAL, DATA_LOSS, UNAVAILABLE) on its failures.
//
// Thread safety: every method may be called from any thread.
#pragma once

#include <atomic>
#include <condition_variable>
#include <memory>
#include <mutex>
#include <random>
#include <string>

#include "server/jobs/campaign_cursor.h"
#include "server/jobs/executor.h"
#include "server/jobs/job_queue.h"
#include "server/jobs/progress_hub.h"
#include "server/jobs/runner_fns.h"
#include "server/jobs/watch_cursor.h"
#include "server/jobs/worker_pool.h"
#include "server/store/store.h"

namespace triax::server {

struct ServiceOptions {
  WorkerOptions worker;
  int threads_per_job =
      1;  // T: numerics.threads of a job that leaves it unset, and the most one may ask for
  int64_t max_queue = 10000;    // queued jobs at most; more: RESOURCE_EXHAUSTED
  int32_t max_clumps = 200000;  // job size limit (num_clumps); more: RESOURCE_EXHAUSTED
  size_t watcher_buffer = 256;  // samples queued per watcher before it resyncs from the store
  std::string database_name;    // for GetServerInfo (file name only)
  std::string version = "0.1.0";
};

class JobService {
 public:
  // `store` is borrowed and must outlive the service. Without `executor`, jobs run on the
  // local WorkerPool (opt.worker); with it, on what it builds (e.g. SlurmExecutor).
  JobService(Store* store, RunnerFns runner, ServiceOptions opt,
             ExecutorFactory executor = nullptr);
  ~JobService();  // Shutdown()

  // Re-queues the stored QUEUED jobs and the RUNNING ones (they resume from their last
  // checkpoint, or from the start), then starts the workers.
  Status Start();
  // Stops accepting jobs (UNAVAILABLE), stops the running ones (left RUNNING, checkpointed
  // where the runner does so) and joins the workers. Idempotent.
  void Shutdown();

  Result<std::string> Submit(const v1::JobSpec& spec);
  // Expands (a preset with the request's overrides, or base + axes), validates every job,
  // then stores the campaign and all its jobs in one transaction and queues them. The jobs
  // carry the campaign id in spec.campaign_id.
  Result<v1::SubmitCampaignResponse> SubmitCampaign(const v1::SubmitCampaignRequest& req);
  // The campaign with its jobs counted by state, progress and ETA. NotFound.
  Result<v1::Campaign> GetCampaign(const std::string& id);
  Result<v1::ListCampaignsResponse> ListCampaigns(const v1::ListCampaignsRequest& req);
  // Marks the campaign cancelled (durably first, so a restart cancels what is left), cancels
  // its queued jobs and requests its running ones' stop, waiting up to `wait_ms` (the rpc:
  // 0, it returns at once) for them to end. FailedPrecondition when every job has already
  // ended.
  Result<v1::Campaign> CancelCampaign(const std::string& id, int wait_ms = 0);
  Result<std::unique_ptr<CampaignCursor>> WatchCampaign(const v1::WatchCampaignRequest& req,
                                                        std::function<void()> notify);
  Result<v1::Job> Get(const std::string& id);
  Result<v1::ListJobsResponse> List(const v1::ListJobsRequest& req);
  // Cancels a queued job, or requests a running one's stop and waits up to `wait_ms` (the
  // rpc: 0, it returns at once) for it to end; then returns the job as stored (a running
  // job still RUNNING: it ends CANCELLED within about a second).
  Result<v1::Job> Cancel(const std::string& id, int wait_ms = 0);
  Result<v1::GetSamplesResponse> GetSamples(const v1::GetSamplesRequest& req);
  // The job's stored particle snapshots (without arrays), and one of them. NotFound.
  Result<v1::ListSnapshotsResponse> ListSnapshots(const v1::ListSnapshotsRequest& req);
  Result<v1::ParticleSnapshot> GetSnapshot(const v1::GetSnapshotRequest& req);
  Result<std::unique_ptr<WatchCursor>> Watch(const v1::WatchJobRequest& req,
                                             std::function<void()> notify);
  v1::ServerInfo Info();

  ProgressHub* hub() { return &hub_; }
  // The borrowed store (for the read-only services beside this one, e.g. AnalysisService).
  Store* store() { return store_; }

 private:
  std::string NewId(char prefix = 'j');
  // Service-level checks plus the runner's validation; the resolved spec or InvalidArgument /
  // ResourceExhausted. `campaign_id` non-empty: a campaign job (the field may be set).
  Result<v1::JobSpec> Resolve(const v1::JobSpec& in, const std::string& campaign_id);
  Result<std::string> Enqueue(const v1::JobSpec& spec);
  // Ends a QUEUED job as CANCELLED (when it is still in the queue) or requests a running
  // one's stop. True when the job was queued and is now cancelled.
  Result<bool> CancelUnfinished(const std::string& id);

  Store* store_;
  RunnerFns runner_;
  ServiceOptions opt_;
  JobQueue queue_;
  ProgressHub hub_;
  std::unique_ptr<JobExecutor> pool_;
  std::atomic<bool> accepting_{false};
  std::mutex mu_;
  std::mt19937_64 rng_;  // GUARDED_BY(mu_)
};

}  // namespace triax::server
