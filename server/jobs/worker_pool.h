// WorkerPool: K std::jthreads that take jobs from the JobQueue and run them, one at a time
// each, through the injected runner. A worker stores every sample in batched transactions,
// committed by a writer thread of the job so that the runner never waits for the disk
// (a batch is committed when it holds `sample_batch` samples, `flush_interval_s` has passed,
// samples come `flush_interval_s` or more apart, at a checkpoint and at the end), then
// publishes it to the ProgressHub. Checkpoints are
// stored with the samples before them in one transaction, so a resume never leaves a gap.
// A job whose runner throws ends FAILED (INTERNAL); the worker goes on.
//
// Stopping: Cancel(id) requests the job's stop_token and the job ends CANCELLED. Stop()
// (daemon shutdown) requests every running job's stop and joins the workers: those jobs stay
// RUNNING in the store, with their samples and last checkpoint, and resume on the next start.
//
// A full disk (the store's ResourceExhausted) loses and drops nothing: a job that cannot be
// marked running waits in its worker and tries again every `disk_retry_s`; a running job
// keeps its samples (and newest checkpoint) in memory and its writer retries them; its final
// transaction is retried the same way. Shutdown ends the waits (the jobs resume on start).
//
// Thread safety: public methods may be called from any thread; running_ is guarded by mu_.
#pragma once

#include <atomic>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <stop_token>
#include <string>
#include <thread>
#include <vector>

#include "server/jobs/executor.h"
#include "server/jobs/job_queue.h"
#include "server/jobs/progress_hub.h"
#include "server/jobs/runner_fns.h"
#include "server/store/store.h"

namespace triax::server {

struct WorkerOptions {
  int workers = 1;                      // K, >= 1
  double checkpoint_interval_s = 60.0;  // wall time between checkpoints; <= 0: never
  int sample_batch = 64;                // samples per transaction, at most
  double flush_interval_s = 0.2;        // longest a sample waits before its commit [s]
  double disk_retry_s = 1.0;            // a full disk: wait between write attempts [s]
};

class WorkerPool final : public JobExecutor {
 public:
  // Borrowed pointers must outlive the pool.
  WorkerPool(Store* store, JobQueue* queue, ProgressHub* hub, RunnerFns runner, WorkerOptions opt);
  ~WorkerPool() override;  // Stop()

  void Start() override;
  // Stops every running job (left RUNNING for resume) and joins the workers. Idempotent.
  void Stop() override;

  // Requests the stop of a running job (or of one a worker has just taken).
  CancelResult Cancel(const std::string& id) override;
  int NumRunning() const override;
  int NumWorkers() const override { return opt_.workers; }

 private:
  struct Running {
    std::stop_source stop;
    bool cancelled = false;
  };
  void WorkerLoop(std::stop_token stop);
  void RunJob(const std::string& id);
  // Waits disk_retry_s (a write found the disk full); false when the pool is stopping.
  bool WaitToRetry();

  Store* store_;
  JobQueue* queue_;
  ProgressHub* hub_;
  RunnerFns runner_;
  WorkerOptions opt_;

  mutable std::mutex mu_;
  std::map<std::string, std::shared_ptr<Running>> running_;  // GUARDED_BY(mu_)
  std::set<std::string> pending_cancel_;                     // GUARDED_BY(mu_)
  bool stopping_ = false;                                    // GUARDED_BY(mu_)
  std::condition_variable stop_cv_;                          // notified when stopping_ is set
  std::vector<std::jthread> threads_;                        // touched by Start/Stop only
};

int64_t NowUnixMs();

}  // namespace triax::server
