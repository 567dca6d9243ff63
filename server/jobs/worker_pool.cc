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
//
// Thread safety: Add/Checkpoint from the runner thread; the writer thread; mu_ guards the
// queue. After Close(), TakePending/Published/error from the worker thread only.
class SampleSink {
 public:
  SampleSink(Store* store, ProgressHub* hub, std::string id, int64_t next_seq, int batch,
             double flush_s, std::stop_source* stop)
      : store_(store),
        hub_(hub),
        id_(std::move(id)),
        next_seq_(next_seq),
        batch_(batch),
        flush_(std::chrono::duration_cast<std::chrono::steady_clock::duration>(
            std::chrono::duration<double>(flush_s))),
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
        return closing_ || ck_.has_value() || flush_now_ ||
               (!pending_.empty() && std::chrono::steady_clock::now() - oldest_ >= flush_);
      };
      if (pending_.empty())
        cv_.wait(lock, ready);
      else
        cv_.wait_until(lock, oldest_ + flush_, ready);
      if (!error_.ok()) {  // the store refuses writes: keep nothing more
        pending_.clear();
        ck_.reset();
        if (closing_) return;
        continue;
      }
      if (closing_ && !ck_) return;  // the rest goes into the final transaction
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
  std::stop_source* stop_;

  std::mutex mu_;
  std::condition_variable cv_;
  std::vector<v1::Sample> pending_;               // GUARDED_BY(mu_)
  std::optional<server::Checkpoint> ck_;          // GUARDED_BY(mu_)
  std::chrono::steady_clock::time_point oldest_;  // GUARDED_BY(mu_)
  bool flush_now_ = false;                        // GUARDED_BY(mu_)
  bool closing_ = false;                          // GUARDED_BY(mu_)
  Status error_;                                  // GUARDED_BY(mu_) until Close()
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
    if (store_->FinishJob(id, {}, fin).ok()) hub_->PublishState(id);
    unregister();
    return;
  }
  if (Status st = store_->MarkRunning(id, NowUnixMs()); !st.ok()) {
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
                  &run->stop);
  protocol::RunCallbacks cb;
  cb.on_sample = [&](const v1::Sample& s) { sink.Add(s); };
  cb.on_checkpoint = [&](const std::string& bytes, int64_t next_seq) {
    sink.Checkpoint(bytes, next_seq);
  };
  cb.checkpoint_interval_s = opt_.checkpoint_interval_s;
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
      out = resume ? runner_.resume(checkpoint->bytes, cb, run->stop.get_token())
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
  if (Status st = store_->FinishJob(id, sink.Pending(), fin); !st.ok()) {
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
