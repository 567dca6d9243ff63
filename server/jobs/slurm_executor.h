// SlurmExecutor (`triaxd --executor slurm`): each job is one sbatch job running triax-worker
// on a node. The worker fetches its spec and last checkpoint from the daemon and sends its
// samples, checkpoints and outcome back (worker.proto, served by server/rpc's
// TriaxWorkerServiceImpl, which calls the Fetch..Heartbeat methods below); they go into
// the same Store and ProgressHub as the local pool's, so watchers see no difference.
//
// Attempts: each submission of a job is an attempt with a generation (1, 2, ...) and a fresh
// random credential; the store keeps the generation, the SHA-256 of the credential, the
// Slurm job id and the resubmits used (ExecutorRecord). The credential reaches the worker
// in the environment of sbatch (TRIAX_WORKER_CREDENTIAL, exported into the job), never on a
// command line. A call with a wrong credential is refused (PermissionDenied), one from an
// older generation or for a job that has ended is refused (FailedPrecondition) and writes
// nothing: a superseded worker cannot write.
//
// Faults: every poll (squeue) the executor looks at each of its jobs. A Slurm job that ended
// (killed worker, lost node, preemption, time limit, scancel by someone) without the worker
// having sent its outcome, one Slurm no longer knows, or a running one whose worker sent no
// call for heartbeat_timeout_s (it is scancelled) is a lost attempt: the job is resubmitted
// as a new attempt, which resumes from the last stored checkpoint, at most max_resubmits
// times; then it ends FAILED (WORKER_LOST) with the reason. A worker stopped by SIGTERM
// (scancel, time limit, preemption) uploads a checkpoint first, so nothing is lost.
// Cancel: the job ends CANCELLED in the store, then its Slurm job is scancelled.
// Stop (daemon shutdown) leaves the Slurm jobs running: workers retry while the daemon is
// away, and Reattach on the next start takes them back instead of submitting them again.
//
// Thread safety: every public method may be called from any thread. Two threads of its own:
// the dispatcher (queue -> sbatch, at most max_jobs at once) and the monitor (PollOnce every
// poll_interval_s).
#pragma once

#include <chrono>
#include <condition_variable>
#include <map>
#include <memory>
#include <mutex>
#include <set>
#include <string>
#include <thread>

#include "server/jobs/executor.h"
#include "server/jobs/slurm_client.h"
#include "triax/v1/worker.pb.h"

namespace triax::server {

struct SlurmOptions {
  std::string daemon_address;  // host:port the workers dial (reachable from the nodes)
  // The command that runs the worker on a node (a path valid there, plus any arguments).
  std::string worker_command = "triax-worker";
  // Extra worker arguments (e.g. --ca-file PATH); put on the command line, so no secrets.
  std::string worker_args;
  // The batch script; placeholders {{JOB_ID}}, {{GENERATION}}, {{DAEMON}}, {{WORKER}}
  // (command + args), {{THREADS}}. Empty: kDefaultSbatchTemplate.
  std::string script_template;
  int max_jobs = 1000;            // Slurm jobs (pending or running) at once
  int max_resubmits = 3;          // lost attempts resubmitted; the next one fails the job
  double poll_interval_s = 10.0;  // between squeue passes
  double heartbeat_interval_s = 10.0;
  double heartbeat_timeout_s = 120.0;  // a running worker silent this long is lost
  double checkpoint_interval_s = 60.0;
  int sample_batch = 64;
  double flush_interval_s = 0.2;
  int64_t checkpoint_chunk_bytes = 1 << 20;
  int max_submit_failures = 5;  // sbatch refusals in a row before the job fails
};

// The batch script used when SlurmOptions::script_template is empty (also in
// deploy/slurm/sbatch.template). `exec` so that Slurm's signals reach the worker itself.
extern const char kDefaultSbatchTemplate[];

class SlurmExecutor final : public JobExecutor {
 public:
  // Borrowed pointers outlive the executor.
  SlurmExecutor(Store* store, JobQueue* queue, ProgressHub* hub, std::unique_ptr<SlurmClient> slurm,
                SlurmOptions opt);
  ~SlurmExecutor() override;  // Stop()

  // The address workers dial; set before Start() (triaxd knows its port only once listening).
  void SetDaemonAddress(const std::string& address) { opt_.daemon_address = address; }

  void Start() override;
  void Stop() override;
  bool Reattach(const JobRecord& rec) override;
  CancelResult Cancel(const std::string& id) override;
  int NumRunning() const override;  // attempts submitted and not ended
  int NumWorkers() const override { return opt_.max_jobs; }

  // The worker calls (worker.proto). Errors: PermissionDenied (credential), FailedPrecondition
  // (superseded attempt, ended job, out-of-order chunk), InvalidArgument, the store's codes.
  Result<v1::FetchJobResponse> Fetch(const v1::FetchJobRequest& req);
  Result<v1::PushSamplesResponse> PushSamples(const v1::PushSamplesRequest& req);
  Result<v1::SaveCheckpointResponse> SaveCheckpoint(const v1::SaveCheckpointRequest& req);
  Status Finish(const v1::FinishRequest& req);
  Status Heartbeat(const v1::HeartbeatRequest& req);
  Status PutSnapshot(const v1::PutSnapshotRequest& req);

  // One monitoring pass (the monitor thread's body; tests call it directly).
  void PollOnce();

 private:
  using Clock = std::chrono::steady_clock;
  // One active job. mu serialises the job's writes and attempt changes, so a write that
  // passed authentication lands before a resubmit or cancel takes effect.
  struct Track {
    std::mutex mu;
    int64_t generation = 0;         // GUARDED_BY(mu)
    std::string credential_hash;    // GUARDED_BY(mu)
    std::string slurm_id;           // GUARDED_BY(mu); '' while sbatch has not answered
    std::string credential;         // GUARDED_BY(mu); kept until sbatch accepted it
    Clock::time_point last_seen;    // GUARDED_BY(mu): last worker call (or grace start)
    bool running_seen = false;      // GUARDED_BY(mu): Slurm said RUNNING at least once
    bool gone = false;              // GUARDED_BY(mu): finished, cancelled or failed
    int submit_failures = 0;        // GUARDED_BY(mu)
    Clock::time_point next_submit;  // GUARDED_BY(mu): retry of a refused sbatch
    // A checkpoint upload in progress.
    std::string upload;                               // GUARDED_BY(mu)
    int64_t upload_total = -1, upload_next_seq = -1;  // GUARDED_BY(mu)
    int64_t committed_next_seq = -1;                  // GUARDED_BY(mu): last committed checkpoint
  };

  void DispatchLoop(std::stop_token stop);
  void MonitorLoop(std::stop_token stop);
  // REQUIRES: t->mu held. A new attempt of `id` (resubmit: after a lost one): stores the new
  // generation and credential hash, marks the job RUNNING, then runs sbatch.
  void NewAttemptLocked(const std::string& id, Track* t, bool resubmit);
  // REQUIRES: t->mu held. Runs sbatch for the track's current attempt.
  void SbatchLocked(const std::string& id, Track* t);
  // REQUIRES: t->mu held. A lost attempt: resubmit, or fail the job once the resubmits are
  // used up.
  void LoseAttemptLocked(const std::string& id, Track* t, const std::string& why);
  // REQUIRES: t->mu held. Ends the job in the store (and publishes it), forgets the track;
  // FailedPrecondition (already ended) also forgets it; other store errors keep it.
  Status EndLocked(const std::string& id, Track* t, const FinalState& fin,
                   std::span<const v1::Sample> samples = {});
  void Forget(const std::string& id);
  // Checks the call's credential and generation; on success the returned lock holds the
  // track's mu.
  Result<std::pair<std::shared_ptr<Track>, std::unique_lock<std::mutex>>> Authenticate(
      const v1::WorkerAuth& auth);
  std::string RenderScript(const std::string& id, int64_t generation, int threads) const;

  Store* store_;
  JobQueue* queue_;
  ProgressHub* hub_;
  std::unique_ptr<SlurmClient> slurm_;
  SlurmOptions opt_;

  mutable std::mutex mu_;
  std::condition_variable_any cv_;
  std::map<std::string, std::shared_ptr<Track>> tracks_;  // GUARDED_BY(mu_)
  std::set<std::string> pending_cancel_;                  // GUARDED_BY(mu_)
  bool stopping_ = false;                                 // GUARDED_BY(mu_)
  std::jthread dispatcher_, monitor_;
};

// 64 hex digits from the system's CSPRNG (OpenSSL RAND_bytes).
std::string NewWorkerCredential();
// SHA-256 (32 raw bytes).
std::string Sha256(const std::string& data);

}  // namespace triax::server
