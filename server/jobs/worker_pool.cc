#include "server/jobs/worker_pool.h"

#include <spdlog/spdlog.h>

#include <chrono>
#include <exception>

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

// Batches samples between commits; drops the ones a resumed run repeats.
class SampleSink {
 public:
  SampleSink(Store* store, ProgressHub* hub, std::string id, int64_t next_seq, int batch,
             double flush_s, std::stop_source* stop)
      : store_(store), hub_(hub), id_(std::move(id)), next_seq_(next_seq), batch_(batch),
        flush_s_(flush_s), stop_(stop), last_flush_(std::chrono::steady_clock::now()) {}

  void Add(const v1::Sample& s) {
    ++emitted_;
    if (s.seq() < next_seq_) return;  // already stored (a resume repeats them)
    if (!error_.ok()) return;
    if (s.seq() > next_seq_) {
      // Keep what came before the hole, then stop: a gap is a runner bug.
      spdlog::error("job {}: runner skipped from seq {} to {}", id_, next_seq_, s.seq());
      Flush();
      Commit(Status::DataLoss("the runner skipped samples"));
      return;
    }
    next_seq_ = s.seq() + 1;
    pending_.push_back(s);
    // Commit when the batch is full or the oldest pending sample has waited flush_s; and at
    // once when samples are sparse (as far apart as flush_s): nothing else would come to
    // flush this one, and a watcher should not wait a whole sample interval for it.
    const auto now = std::chrono::steady_clock::now();
    const double waited = std::chrono::duration<double>(now - last_flush_).count();
    const double gap = std::chrono::duration<double>(now - last_add_).count();
    last_add_ = now;
    if (static_cast<int>(pending_.size()) >= batch_ || waited >= flush_s_ || gap >= flush_s_) Flush();
  }

  void Flush() { Commit(store_->AppendSamples(id_, pending_)); }

  void Checkpoint(const std::string& bytes, int64_t next_seq) {
    server::Checkpoint ck{bytes, next_seq};
    Commit(store_->SaveCheckpoint(id_, pending_, ck));
  }

  // The samples still pending, for the final transaction; Published() after it commits.
  std::span<const v1::Sample> Pending() const { return pending_; }
  void Published() {
    hub_->PublishSamples(id_, pending_);
    pending_.clear();
  }
  int64_t emitted() const { return emitted_; }
  const Status& error() const { return error_; }

 private:
  void Commit(Status st) {
    last_flush_ = std::chrono::steady_clock::now();
    if (!st.ok()) {
      if (error_.ok()) {
        spdlog::error("job {}: store write failed: {}; stopping the job", id_, st.ToString());
        error_ = st;
      }
      stop_->request_stop();
      pending_.clear();
      return;
    }
    Published();
  }

  Store* store_;
  ProgressHub* hub_;
  std::string id_;
  int64_t next_seq_;
  int batch_;
  double flush_s_;
  std::stop_source* stop_;
  std::chrono::steady_clock::time_point last_flush_;
  std::chrono::steady_clock::time_point last_add_ = std::chrono::steady_clock::now();
  std::vector<v1::Sample> pending_;
  int64_t emitted_ = 0;
  Status error_;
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
    FinalState fin{v1::JOB_STATE_CANCELLED, v1::FAILURE_REASON_UNSPECIFIED, "cancelled", {}, NowUnixMs()};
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
  if (ck.ok()) checkpoint = *ck;
  else spdlog::error("job {}: cannot load checkpoint ({}); restarting it", id, ck.status().ToString());

  SampleSink sink(store_, hub_, id, rec->num_samples, opt_.sample_batch, opt_.flush_interval_s,
                  &run->stop);
  protocol::RunCallbacks cb;
  cb.on_sample = [&](const v1::Sample& s) { sink.Add(s); };
  cb.on_checkpoint = [&](const std::string& bytes, int64_t next_seq) { sink.Checkpoint(bytes, next_seq); };
  cb.checkpoint_interval_s = opt_.checkpoint_interval_s;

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
  if (checkpoint && out.state == v1::JOB_STATE_FAILED && out.reason == v1::FAILURE_REASON_INTERNAL &&
      sink.emitted() == 0 && !run->stop.stop_requested()) {
    spdlog::warn("job {}: resume failed ({}); restarting from the start", id, out.message);
    call(false);
  }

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
    sink.Flush();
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
      fin.reason = out.reason == v1::FAILURE_REASON_UNSPECIFIED ? v1::FAILURE_REASON_INTERNAL : out.reason;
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
