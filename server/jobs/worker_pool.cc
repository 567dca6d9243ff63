#include "server/jobs/worker_pool.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <condition_variable>
#include <exception>
#include <optional>

namespace triax::server {

int64_t NowUnixMs() {
  return std::chrono::duration_cast<std::chrono::milliseconds>(
             std::chrono::system_clock::now().time_since_epoch())
      .count();
}

WorkerPool::WorkerPool(Store* store, JobQueue* queue, ProgressHub* hub, RunnerFns runner,
                       WorkerOptions opt)
    : store_(store), queue_(queue), hub_(hub), runner_(std::move(runner)), opt_(opt) {}

WorkerPool::~WorkerPool() { Stop(); }

void WorkerPool::Start() {
  for (int i = 0; i < opt_.workers; ++i) {
    threads_.emplace_back([this](std::stop_token st) { WorkerLoop(st); });
  }
}

void WorkerPool::Stop() {
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
    for (auto& [id, r] : running_) r->stop.request_stop();
  }
  stop_cv_.notify_all();
  for (auto& t : threads_) t.request_stop();
  for (auto& t : threads_) {
    if (t.joinable()) t.join();
  }
  threads_.clear();
}

WorkerPool::CancelResult WorkerPool::Cancel(const std::string& id) {
  std::lock_guard lock(mu_);
  auto it = running_.find(id);
  if (it != running_.end()) {
    it->second->cancelled = true;
    it->second->stop.request_stop();
    return CancelResult::kRunning;
  }
  // A worker may have taken it from the queue and not registered it yet.
  pending_cancel_.insert(id);
  return CancelResult::kNotRunning;
}

int WorkerPool::NumRunning() const {
  std::lock_guard lock(mu_);
  return static_cast<int>(running_.size());
}

bool WorkerPool::WaitToRetry() {
  std::unique_lock lock(mu_);
  stop_cv_.wait_for(lock, std::chrono::duration<double>(opt_.disk_retry_s),
                    [&] { return stopping_; });
  return !stopping_;
}

void WorkerPool::WorkerLoop(std::stop_token stop) {
  while (!stop.stop_requested()) {
    std::optional<std::string> id = queue_->Pop(stop);
    if (!id) return;
    RunJob(*id);
  }
}

namespace {

// Batches samples between commits and commits them on its own writer thread, so the runner
// never waits for the disk (runner.h: on_sample must not block; the caller buffers).
// Drops the samples a resumed run repeats. A batch is committed when it holds `batch`
// samples, when its oldest sample has waited `flush_s`, at once when samples come
// `flush_s` or more apart (sparse), and with a checkpoint (all pending samples plus the
// checkpoint in one transaction, so a resume never leaves a gap). Close() commits a pending
// checkpoint and joins the writer; what is left goes into the job's final transaction.
// A full disk (ResourceExhausted) keeps the batch and the newest checkpoint for a retry
// `retry_s` later (the runner goes on); Close() on a full disk drops the checkpoint only.
//
// Thread safety: Add/Checkpoint from the runner thread; the writer thread; mu_ guards the
// queue. After Close(), TakePending/Published/error from the worker thread only.
class SampleSink {
 public:
  SampleSink(Store* store, ProgressHub* hub, std::string id, int64_t next_seq, int batch,
             double flush_s, double retry_s, std::stop_source* stop)
      : store_(store),
        hub_(hub),
        id_(std::move(id)),
        next_seq_(next_seq),
        batch_(batch),
        flush_(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double>(flush_s))),
        retry_(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double>(retry_s))),
        stop_(stop) {
    writer_ = std::thread([this] { WriterLoop(); });
  }
  ~SampleSink() { Close(); }

  void Add(const v1::Sample& s) {  // runner thread
    ++emitted_;
    if (gap_) return;
    if (s.seq() < next_seq_) return;  // already stored (a resume repeats them)
    if (s.seq() > next_seq_) {
      // Keep what came before the hole, then stop: a gap is a runner bug.
      spdlog::error("job {}: runner skipped from seq {} to {}", id_, next_seq_, s.seq());
      gap_ = true;
      stop_->request_stop();
      return;
    }
    next_seq_ = s.seq() + 1;
    const auto now = std::chrono::steady_clock::now();
    const bool sparse = now - last_add_ >= flush_;
    last_add_ = now;
    {
      std::lock_guard lock(mu_);
      if (pending_.empty()) oldest_ = now;
      pending_.push_back(s);
      if (sparse || static_cast<int>(pending_.size()) >= batch_) flush_now_ = true;
    }
    cv_.notify_one();
  }

  void Checkpoint(const std::string& bytes, int64_t next_seq) {  // runner thread
    if (gap_) return;
    {
      std::lock_guard lock(mu_);
      ck_ = server::Checkpoint{bytes, next_seq};  // a newer one supersedes an uncommitted one
    }
    cv_.notify_one();
  }

  // Commits a pending checkpoint (with its samples) and stops the writer. Idempotent.
  void Close() {
    {
      std::lock_guard lock(mu_);
      closing_ = true;
    }
    cv_.notify_one();
    if (writer_.joinable()) writer_.join();
  }

  // REQUIRES: Close(). The samples not yet committed, for the final transaction.
  std::span<const v1::Sample> Pending() const { return pending_; }
  // REQUIRES: Close(). After the final transaction committed them.
  void Published() {
    hub_->PublishSamples(id_, pending_);
    pending_.clear();
  }
  // REQUIRES: Close(). Commits what is pending (shutdown: the job stays RUNNING).
  void FlushPending() {
    if (!error_.ok() || pending_.empty()) return;
    if (Status st = store_->AppendSamples(id_, pending_); st.ok())
      hub_->PublishSamples(id_, pending_);
    else
      RecordError(std::move(st));
    pending_.clear();
  }
  int64_t emitted() const { return emitted_; }
  // REQUIRES: Close(). DataLoss when the runner left a gap; a store error otherwise.
  Status error() const {
    if (gap_) return Status::DataLoss("the runner skipped samples");
    return error_;
  }

 private:
  void WriterLoop() {
    std::unique_lock lock(mu_);
    for (;;) {
      const auto ready = [&] {
        if (closing_) return true;
        const auto now = std::chrono::steady_clock::now();
        if (now < retry_at_) return false;  // the disk was full: wait for the retry
        return ck_.has_value() || flush_now_ || (!pending_.empty() && now - oldest_ >= flush_);
      };
      auto deadline = std::chrono::steady_clock::time_point::max();
      if (!pending_.empty()) deadline = oldest_ + flush_;
      if ((!pending_.empty() || ck_) && retry_at_ > std::chrono::steady_clock::now())
        deadline = retry_at_;
      if (deadline == std::chrono::steady_clock::time_point::max())
        cv_.wait(lock, ready);
      else
        cv_.wait_until(lock, deadline, ready);
      if (!error_.ok()) {  // the store refuses writes: keep nothing more
        pending_.clear();
        ck_.reset();
        if (closing_) return;
        continue;
      }
      // The rest goes into the final transaction (on a full disk, without the checkpoint).
      if (closing_ && (!ck_ || disk_full_)) return;
      if (!ready()) continue;
      std::vector<v1::Sample> batch = std::move(pending_);
      pending_.clear();
      std::optional<server::Checkpoint> ck = std::move(ck_);
      ck_.reset();
      flush_now_ = false;
      lock.unlock();
      Status st = ck ? store_->SaveCheckpoint(id_, batch, *ck) : store_->AppendSamples(id_, batch);
      if (st.ok()) hub_->PublishSamples(id_, batch);  // committed first, then streamed
      lock.lock();
      if (st.code() == StatusCode::kResourceExhausted) {
        // A full disk: keep it all, in order, and try again later.
        if (!disk_full_)
          spdlog::warn("job {}: {}; keeping its samples in memory meanwhile", id_, st.message());
        disk_full_ = true;
        batch.insert(batch.end(), pending_.begin(), pending_.end());
        pending_ = std::move(batch);
        if (!ck_) ck_ = std::move(ck);
        retry_at_ = std::chrono::steady_clock::now() + retry_;
        continue;
      }
      if (disk_full_ && st.ok()) spdlog::info("job {}: samples stored again", id_);
      disk_full_ = false;
      retry_at_ = {};
      if (!st.ok()) RecordError(std::move(st));
    }
  }

  // REQUIRES: mu_ held, or Close() done.
  void RecordError(Status st) {
    if (error_.ok()) {
      spdlog::error("job {}: store write failed: {}; stopping the job", id_, st.ToString());
      error_ = std::move(st);
    }
    stop_->request_stop();
  }

  Store* store_;
  ProgressHub* hub_;
  std::string id_;
  // Runner thread only:
  int64_t next_seq_;
  int64_t emitted_ = 0;
  bool gap_ = false;
  std::chrono::steady_clock::time_point last_add_ = std::chrono::steady_clock::now();
  const int batch_;
  const std::chrono::steady_clock::duration flush_;
  const std::chrono::steady_clock::duration retry_;
  std::stop_source* stop_;

  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<v1::Sample> pending_;                 // GUARDED_BY(mu_)
  std::optional<server::Checkpoint> ck_;            // GUARDED_BY(mu_)
  std::chrono::steady_clock::time_point oldest_;    // GUARDED_BY(mu_)
  bool flush_now_ = false;                          // GUARDED_BY(mu_)
  bool closing_ = false;                            // GUARDED_BY(mu_)
  bool disk_full_ = false;                          // GUARDED_BY(mu_): the last write found it full
  std::chrono::steady_clock::time_point retry_at_;  // GUARDED_BY(mu_): no write before
  Status error_;                                    // GUARDED_BY(mu_) until Close()
  std::thread writer_;
};

}  // namespace

void WorkerPool::RunJob(const std::string& id) {
  auto run = std::make_shared<Running>();
  {
    std::lock_guard lock(mu_);
    if (stopping_) {
      // Shutting down: leave it in the store as it is (QUEUED); it is re-queued on start.
      return;
    }
    running_[id] = run;
    if (pending_cancel_.erase(id)) {
      run->cancelled = true;
      run->stop.request_stop();
    }
  }
  auto unregister = [&] {
    std::lock_guard lock(mu_);
    running_.erase(id);
  };

  auto rec = store_->GetJob(id);
  if (!rec.ok()) {
    spdlog::error("job {}: cannot load: {}", id, rec.status().ToString());
    unregister();
    return;
  }
  if (rec->state != v1::JOB_STATE_QUEUED && rec->state != v1::JOB_STATE_RUNNING) {
    unregister();
    return;
  }
  if (run->cancelled) {
    FinalState fin{
        v1::JOB_STATE_CANCELLED, v1::FAILURE_REASON_UNSPECIFIED, "cancelled", {}, NowUnixMs()};
    Status st;
    while ((st = store_->FinishJob(id, {}, fin)).code() == StatusCode::kResourceExhausted &&
           WaitToRetry()) {
    }
    if (st.ok()) hub_->PublishState(id);
    unregister();
    return;
  }
  for (;;) {
    Status st = store_->MarkRunning(id, NowUnixMs());
    if (st.ok()) break;
    if (st.code() == StatusCode::kResourceExhausted) {
      // A full disk: this worker holds the job and tries again (the rest stay queued).
      if (WaitToRetry()) continue;
      unregister();  // shutting down: still QUEUED in the store, queued again on start
      return;
    }
    spdlog::error("job {}: cannot mark running: {}", id, st.ToString());
    unregister();
    return;
  }
  hub_->PublishState(id);

  auto ck = store_->LoadCheckpoint(id);
  std::optional<Checkpoint> checkpoint;
  if (ck.ok())
    checkpoint = *ck;
  else
    spdlog::error("job {}: cannot load checkpoint ({}); restarting it", id, ck.status().ToString());

  SampleSink sink(store_, hub_, id, rec->num_samples, opt_.sample_batch, opt_.flush_interval_s,
                  opt_.disk_retry_s, &run->stop);
  protocol::RunCallbacks cb;
  cb.on_sample = [&](const v1::Sample& s) { sink.Add(s); };
  cb.on_checkpoint = [&](const std::string& bytes, int64_t next_seq) {
    sink.Checkpoint(bytes, next_seq);
  };
  cb.checkpoint_interval_s = opt_.checkpoint_interval_s;
  // A cancelled job ends and its checkpoint is deleted: the runner need not encode one (~1 s
  // and ~60 MB at 200,000 clumps). A shutdown's stop keeps it, to resume on the next start.
  cb.checkpoint_on_stop = [&] {
    std::lock_guard lock(mu_);
    return !run->cancelled;
  };
  // Snapshots are rare (<= 102 a job) and large: written at once from the runner thread (one
  // autocommit of ~1 MB at N = 7,500). A failure costs the snapshot, not the job.
  cb.on_snapshot = [&](const v1::ParticleSnapshot& p) {
    if (Status st = store_->PutSnapshot(id, p); !st.ok())
      spdlog::warn("job {}: snapshot at seq {} not stored: {}", id, p.seq(), st.ToString());
  };

  spdlog::info("job {}: {} (attempt {}, {} samples stored{})", id,
               checkpoint ? "resuming" : (rec->num_samples ? "restarting" : "starting"),
               rec->attempts + 1, rec->num_samples,
               checkpoint ? ", checkpoint at seq " + std::to_string(checkpoint->next_seq) : "");
  protocol::JobOutcome out;
  auto call = [&](bool resume) {
    try {
      out = resume ? runner_.resume(checkpoint->bytes, rec->spec, cb, run->stop.get_token())
                   : runner_.run(rec->spec, cb, run->stop.get_token());
    } catch (const std::exception& e) {
      spdlog::error("job {}: runner threw: {}", id, e.what());
      out = {};
      out.state = v1::JOB_STATE_FAILED;
      out.reason = v1::FAILURE_REASON_INTERNAL;
      out.message = "internal error (the runner threw an exception)";
    } catch (...) {
      spdlog::error("job {}: runner threw a non-exception", id);
      out = {};
      out.state = v1::JOB_STATE_FAILED;
      out.reason = v1::FAILURE_REASON_INTERNAL;
      out.message = "internal error (the runner threw)";
    }
  };
  call(checkpoint.has_value());
  if (checkpoint && out.state == v1::JOB_STATE_FAILED &&
      out.reason == v1::FAILURE_REASON_INTERNAL && sink.emitted() == 0 &&
      !run->stop.stop_requested()) {
    spdlog::warn("job {}: resume failed ({}); restarting from the start", id, out.message);
    call(false);
  }
  sink.Close();

  bool cancelled;
  {
    std::lock_guard lock(mu_);
    cancelled = run->cancelled;
  }
  if (sink.error().code() == StatusCode::kDataLoss) {
    // The runner broke the sample sequence (a gap): a bug, not a store failure.
    out = {};
    out.state = v1::JOB_STATE_FAILED;
    out.reason = v1::FAILURE_REASON_INTERNAL;
    out.message = "internal error (the runner skipped samples)";
    cancelled = false;
  } else if (!sink.error().ok()) {
    // The store refuses writes: leave the job as stored; it resumes after a restart.
    unregister();
    return;
  }
  if (out.state == v1::JOB_STATE_CANCELLED && !cancelled) {
    // Daemon shutdown: keep it RUNNING with its samples and checkpoint, for the next start.
    sink.FlushPending();
    spdlog::info("job {}: stopped for shutdown; it resumes on the next start", id);
    unregister();
    return;
  }
  FinalState fin;
  fin.state = out.state;
  fin.finished_unix_ms = NowUnixMs();
  switch (out.state) {
    case v1::JOB_STATE_COMPLETED:
      fin.result = out.result;
      break;
    case v1::JOB_STATE_CANCELLED:
      fin.error = "cancelled";
      break;
    case v1::JOB_STATE_FAILED:
      // The partial result (time step, steps and phases reached) is kept: the stability
      // analysis reads a failed run's time step against its bounds.
      if (out.result.ByteSizeLong() > 0) fin.result = out.result;
      fin.reason =
          out.reason == v1::FAILURE_REASON_UNSPECIFIED ? v1::FAILURE_REASON_INTERNAL : out.reason;
      fin.error = out.message.empty() ? "failed" : out.message;
      break;
    default:
      fin.state = v1::JOB_STATE_FAILED;
      fin.reason = v1::FAILURE_REASON_INTERNAL;
      fin.error = "internal error (the runner returned no final state)";
      spdlog::error("job {}: runner returned state {}", id, static_cast<int>(out.state));
      break;
  }
  if (cancelled && fin.state != v1::JOB_STATE_CANCELLED && fin.state != v1::JOB_STATE_COMPLETED) {
    fin.state = v1::JOB_STATE_CANCELLED;
    fin.reason = v1::FAILURE_REASON_UNSPECIFIED;
    fin.error = "cancelled";
  }
  Status st;
  while ((st = store_->FinishJob(id, sink.Pending(), fin)).code() ==
             StatusCode::kResourceExhausted &&
         WaitToRetry()) {
  }
  if (!st.ok()) {
    // (Shutdown during a full disk: still RUNNING in the store; it resumes on the next start.)
    spdlog::error("job {}: cannot store the outcome: {}", id, st.ToString());
  } else {
    sink.Published();
    spdlog::info("job {}: {}{}", id, v1::JobState_Name(fin.state),
                 fin.error.empty() ? "" : " (" + fin.error + ")");
  }
  unregister();
  hub_->PublishState(id);
}

}  // namespace triax::server
