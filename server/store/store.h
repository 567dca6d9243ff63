// Store: the durable record of jobs, their specs, states, samples, checkpoints and results.
// The service's only persistence interface; SqliteStore implements it, tests inject fakes.
// It sees records (proto messages, ids, states), never engine internals.
//
// Thread safety: every method may be called from any thread; implementations serialise
// internally (one mutex).
// Durability contract: a method that returns OK has committed its change (a crash after the
// return loses nothing it wrote). A failed write sticks: every later write returns the same
// error until the store is reopened.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "core/status.h"
#include "triax/v1/triax.pb.h"

namespace triax::server {

// A job as stored. `spec` is the resolved spec (defaults filled).
struct JobRecord {
  std::string id;
  int64_t order = 0;  // submission order (monotonic), assigned by the store
  v1::JobState state = v1::JOB_STATE_QUEUED;
  v1::JobSpec spec;
  std::optional<v1::JobResult> result;
  v1::FailureReason failure_reason = v1::FAILURE_REASON_UNSPECIFIED;
  std::string error;
  int64_t created_unix_ms = 0;
  int64_t started_unix_ms = 0;
  int64_t finished_unix_ms = 0;
  int32_t attempts = 0;     // how many times a worker started (or resumed) it
  int64_t num_samples = 0;  // stored samples: seq 0 .. num_samples-1
  std::optional<v1::Sample> last_sample;
};

// A campaign as stored: what was submitted; its progress is counted from its jobs.
struct CampaignRecord {
  std::string id;
  int64_t order = 0;  // creation order (monotonic), assigned by the store
  std::string name;
  std::string description;
  v1::SubmitCampaignRequest request;
  int64_t created_unix_ms = 0;
  int32_t num_jobs = 0;
  bool cancel_requested = false;
};

// A campaign's jobs counted by state, with the timings the progress estimate needs.
struct CampaignCounts {
  int32_t by_state[6] = {0, 0, 0, 0, 0, 0};  // indexed by v1::JobState
  int64_t first_started_unix_ms = 0;         // 0 when no job has started
  int64_t last_finished_unix_ms = 0;         // 0 when no job has ended
};

// A job as it was stored elsewhere (a campaign archive): its record with the state, times,
// attempts, error and result it ended with, and its samples (seq 0, 1, ...).
struct ImportedJob {
  JobRecord rec;
  std::vector<v1::Sample> samples;
};

struct JobFilter {
  v1::JobState state = v1::JOB_STATE_UNSPECIFIED;  // UNSPECIFIED: any
  std::string campaign_id;                         // empty: any
  int64_t after_order = 0;                         // paging cursor: order > after_order
  int32_t limit = 100;
};

struct Checkpoint {
  std::string bytes;
  int64_t next_seq = 0;
};

struct FinalState {
  v1::JobState state = v1::JOB_STATE_UNSPECIFIED;  // COMPLETED, FAILED or CANCELLED
  v1::FailureReason reason = v1::FAILURE_REASON_UNSPECIFIED;
  std::string error;
  std::optional<v1::JobResult> result;
  int64_t finished_unix_ms = 0;
};

// A remote executor's record of a job (`--executor slurm`): the scheduler job running its
// current attempt, that attempt's generation and credential hash, the resubmits used.
struct ExecutorRecord {
  std::string external_id;      // the Slurm job id; '' while sbatch has not answered
  int64_t generation = 0;       // the attempt (1, 2, ...): a worker must present it
  std::string credential_hash;  // SHA-256 of the attempt's credential (32 raw bytes)
  int32_t resubmits = 0;        // submissions after the first (lost workers)
  int64_t submitted_unix_ms = 0;
};

class Store {
 public:
  virtual ~Store() = default;

  // Stores a new QUEUED job; fills rec->order. AlreadyExists for a duplicate id.
  virtual Status CreateJob(JobRecord* rec) = 0;
  // NotFound for an unknown id.
  virtual Result<JobRecord> GetJob(const std::string& id) = 0;
  // Jobs matching `f`, in submission order, at most f.limit.
  virtual Result<std::vector<JobRecord>> ListJobs(const JobFilter& f) = 0;
  // Jobs in state QUEUED or RUNNING, in submission order (for recovery on start).
  virtual Result<std::vector<JobRecord>> UnfinishedJobs() = 0;
  // Number of jobs per state: QUEUED and RUNNING.
  virtual Result<int64_t> CountJobs(v1::JobState state) = 0;

  // QUEUED/RUNNING -> RUNNING; sets started_unix_ms (first start only) and attempts += 1.
  // NotFound; FailedPrecondition when the job is already final.
  virtual Status MarkRunning(const std::string& id, int64_t now_unix_ms) = 0;
  // Appends samples in one transaction. Samples whose seq is already stored are ignored
  // (a resumed run repeats them with the same values). DataLoss if a seq would leave a gap.
  virtual Status AppendSamples(const std::string& id, std::span<const v1::Sample> samples) = 0;
  // Appends `samples` (as AppendSamples) and replaces the checkpoint, in one transaction.
  // REQUIRES: every sample with seq < ck.next_seq is stored or in `samples`.
  virtual Status SaveCheckpoint(const std::string& id, std::span<const v1::Sample> samples,
                                const Checkpoint& ck) = 0;
  // The last checkpoint, or nullopt where none was saved.
  virtual Result<std::optional<Checkpoint>> LoadCheckpoint(const std::string& id) = 0;
  // Appends `samples` and sets the final state, result and error, in one transaction.
  // FailedPrecondition when the job is already final.
  virtual Status FinishJob(const std::string& id, std::span<const v1::Sample> samples,
                           const FinalState& fin) = 0;
  // Stores the campaign and all its QUEUED jobs in one transaction (all or nothing); fills
  // the orders. AlreadyExists for a duplicate campaign or job id (nothing stored).
  virtual Status CreateCampaign(CampaignRecord* c, std::vector<JobRecord>* jobs) = 0;
  // Stores a campaign and its jobs as they were in another database, in one transaction (all
  // or nothing): each job with its state, times, attempts, error, result and samples as given
  // (a QUEUED one with none). Fills the orders. AlreadyExists for a campaign or job id already
  // stored (nothing stored). (Default: Unimplemented.)
  virtual Status ImportCampaign(CampaignRecord* c, std::vector<ImportedJob>* jobs) {
    (void)c;
    (void)jobs;
    return Status(StatusCode::kUnimplemented, "this store cannot import campaigns");
  }
  // NotFound for an unknown id.
  virtual Result<CampaignRecord> GetCampaign(const std::string& id) = 0;
  // Campaigns with order > after_order, oldest first, at most `limit`.
  virtual Result<std::vector<CampaignRecord>> ListCampaigns(int64_t after_order, int32_t limit) = 0;
  // Its jobs counted by state. NotFound for an unknown campaign.
  virtual Result<CampaignCounts> CountCampaignJobs(const std::string& id) = 0;
  // Sets cancel_requested (durably, before any job is cancelled). NotFound.
  virtual Status MarkCampaignCancelled(const std::string& id) = 0;

  // Stored samples with seq >= from_seq, in order, at most `limit`.
  virtual Result<std::vector<v1::Sample>> GetSamples(const std::string& id, int64_t from_seq,
                                                     int32_t limit) = 0;

  // Particle snapshots (sampling.snapshot_strain_interval; stored compressed). Put inserts or
  // replaces the snapshot of seq p.seq() (a resumed run repeats them with the same values);
  // ResourceExhausted once the job holds kMaxSnapshotsPerJob other snapshots. NotFound for an
  // unknown job (or, in GetSnapshot, seq). List gives them in seq order, without arrays.
  // (Defaults: Unimplemented.)
  static constexpr int kMaxSnapshotsPerJob = 128;
  virtual Status PutSnapshot(const std::string& id, const v1::ParticleSnapshot& p) {
    (void)id;
    (void)p;
    return Status(StatusCode::kUnimplemented, "this store keeps no snapshots");
  }
  virtual Result<std::vector<v1::SnapshotInfo>> ListSnapshots(const std::string& id) {
    (void)id;
    return Status(StatusCode::kUnimplemented, "this store keeps no snapshots");
  }
  virtual Result<v1::ParticleSnapshot> GetSnapshot(const std::string& id, int64_t seq) {
    (void)id;
    (void)seq;
    return Status(StatusCode::kUnimplemented, "this store keeps no snapshots");
  }

  // The executor record of a job, or nullopt where none was written. NotFound for an unknown
  // job. (Defaults: Unimplemented, for stores used only with the local executor.)
  virtual Result<std::optional<ExecutorRecord>> GetExecutorRecord(const std::string& id) {
    (void)id;
    return Status(StatusCode::kUnimplemented, "this store keeps no executor records");
  }
  // Inserts or replaces the executor record of a job. NotFound for an unknown job.
  virtual Status PutExecutorRecord(const std::string& id, const ExecutorRecord& rec) {
    (void)id;
    (void)rec;
    return Status(StatusCode::kUnimplemented, "this store keeps no executor records");
  }
};

// Calls fn for every job matching `f` (all pages, in submission order; f.limit is the page
// size, f.after_order the start). Returns the first store error.
inline Status ForEachJob(Store* store, JobFilter f,
                         const std::function<void(const JobRecord&)>& fn) {
  if (f.limit <= 0) f.limit = 1000;
  for (;;) {
    auto page = store->ListJobs(f);
    if (!page.ok()) return page.status();
    for (const JobRecord& j : *page) fn(j);
    if (static_cast<int32_t>(page->size()) < f.limit) return Status::Ok();
    f.after_order = page->back().order;
  }
}

}  // namespace triax::server
