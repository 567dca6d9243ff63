// JobExecutor: what runs the queued jobs. Two implementations: WorkerPool (`--executor
// local`, the default: K threads in the daemon) and SlurmExecutor (`--executor slurm`: one
// sbatch job per job, running triax-worker on a node). Both take job ids from the same
// JobQueue and write through the same Store and ProgressHub, so submitters and watchers
// see no difference.
//
// Thread safety: every method may be called from any thread.
#pragma once

#include <functional>
#include <memory>
#include <string>

#include "server/jobs/job_queue.h"
#include "server/jobs/progress_hub.h"
#include "server/store/store.h"

namespace triax::server {

class JobExecutor {
 public:
  virtual ~JobExecutor() = default;

  virtual void Start() = 0;
  // Stops taking jobs. The local pool also stops its running jobs (left RUNNING for resume);
  // a remote executor leaves its scheduler jobs running (re-attached on the next start).
  // Idempotent.
  virtual void Stop() = 0;
  // Called by JobService::Start, before Start(), for every job stored RUNNING. True: the
  // executor has taken it back (its remote job still runs or will be resubmitted by it), so
  // it is not re-queued. The local pool never does.
  virtual bool Reattach(const JobRecord& rec) {
    (void)rec;
    return false;
  }

  enum class CancelResult { kRunning, kNotRunning };
  // Requests the end of a running job (or of one just taken from the queue); the job ends
  // CANCELLED in the store.
  virtual CancelResult Cancel(const std::string& id) = 0;
  virtual int NumRunning() const = 0;
  virtual int NumWorkers() const = 0;
};

// Builds the executor over the service's store, queue and hub (all outlive it).
using ExecutorFactory =
    std::function<std::unique_ptr<JobExecutor>(Store*, JobQueue*, ProgressHub*)>;

}  // namespace triax::server
