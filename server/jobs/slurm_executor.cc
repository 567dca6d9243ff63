#include "server/jobs/slurm_executor.h"

#include <openssl/evp.h>
#include <openssl/rand.h>
#include <spdlog/spdlog.h>

#include <algorithm>
#include <cmath>

#include "server/jobs/watch_cursor.h"
#include "server/jobs/worker_pool.h"

namespace triax::server {

const char kDefaultSbatchTemplate[] = R"(#!/bin/sh
# triax job {{JOB_ID}}, attempt {{GENERATION}}: one triaxial test run by triax-worker, which
# fetches its spec and checkpoint from triaxd at {{DAEMON}} and sends its results back.
# The per-attempt credential is in $TRIAX_WORKER_CREDENTIAL (exported by sbatch).
export OMP_NUM_THREADS={{THREADS}}
exec {{WORKER}} --daemon {{DAEMON}} --job {{JOB_ID}} --generation {{GENERATION}}
)";

namespace {

constexpr int64_t kMaxCheckpointBytes = 1'000'000'000;  // SQLite's default blob limit

bool ConstantTimeEq(const std::string& a, const std::string& b) {
  if (a.size() != b.size()) return false;
  unsigned char d = 0;
  for (size_t i = 0; i < a.size(); ++i) d |= static_cast<unsigned char>(a[i] ^ b[i]);
  return d == 0;
}

void ReplaceAll(std::string* s, const std::string& from, const std::string& to) {
  for (size_t p = s->find(from); p != std::string::npos; p = s->find(from, p + to.size()))
    s->replace(p, from.size(), to);
}

std::string StateWord(v1::JobState s) { return v1::JobState_Name(s).substr(10); }

}  // namespace

std::string NewWorkerCredential() {
  unsigned char raw[32];
  if (RAND_bytes(raw, sizeof raw) != 1) throw std::runtime_error("RAND_bytes failed");
  static const char kHex[] = "0123456789abcdef";
  std::string out;
  for (unsigned char c : raw) {
    out += kHex[c >> 4];
    out += kHex[c & 15];
  }
  return out;
}

std::string Sha256(const std::string& data) {
  unsigned char md[EVP_MAX_MD_SIZE];
  unsigned int n = 0;
  EVP_Digest(data.data(), data.size(), md, &n, EVP_sha256(), nullptr);
  return std::string(reinterpret_cast<const char*>(md), n);
}

SlurmExecutor::SlurmExecutor(Store* store, JobQueue* queue, ProgressHub* hub,
                             std::unique_ptr<SlurmClient> slurm, SlurmOptions opt)
    : store_(store), queue_(queue), hub_(hub), slurm_(std::move(slurm)), opt_(std::move(opt)) {
  if (opt_.script_template.empty()) opt_.script_template = kDefaultSbatchTemplate;
}

SlurmExecutor::~SlurmExecutor() { Stop(); }

void SlurmExecutor::Start() {
  {
    std::lock_guard lock(mu_);
    stopping_ = false;
  }
  dispatcher_ = std::jthread([this](std::stop_token st) { DispatchLoop(st); });
  monitor_ = std::jthread([this](std::stop_token st) { MonitorLoop(st); });
}

void SlurmExecutor::Stop() {
  {
    std::lock_guard lock(mu_);
    stopping_ = true;
  }
  for (auto* t : {&dispatcher_, &monitor_}) t->request_stop();
  cv_.notify_all();
  for (auto* t : {&dispatcher_, &monitor_})
    if (t->joinable()) t->join();
}

int SlurmExecutor::NumRunning() const {
  std::lock_guard lock(mu_);
  return static_cast<int>(tracks_.size());
}

bool SlurmExecutor::Reattach(const JobRecord& rec) {
  auto er = store_->GetExecutorRecord(rec.id);
  if (!er.ok()) {
    spdlog::error("job {}: cannot read its executor record: {}", rec.id, er.status().ToString());
    return false;
  }
  // No Slurm job known (never submitted, or the daemon died while sbatch ran): a new
  // attempt supersedes whatever may have been submitted.
  if (!er->has_value() || (*er)->external_id.empty()) return false;
  auto t = std::make_shared<Track>();
  {
    std::lock_guard tl(t->mu);
    t->generation = (*er)->generation;
    t->credential_hash = (*er)->credential_hash;
    t->slurm_id = (*er)->external_id;
    t->last_seen = Clock::now();
  }
  std::lock_guard lock(mu_);
  tracks_[rec.id] = t;
  spdlog::info("job {}: re-attached to Slurm job {} (attempt {})", rec.id, (*er)->external_id,
               (*er)->generation);
  return true;
}

void SlurmExecutor::DispatchLoop(std::stop_token stop) {
  while (!stop.stop_requested()) {
    {
      std::unique_lock lock(mu_);
      cv_.wait(lock, stop, [&] { return static_cast<int>(tracks_.size()) < opt_.max_jobs; });
      if (stop.stop_requested()) return;
    }
    std::optional<std::string> id = queue_->Pop(stop);
    if (!id) return;
    auto rec = store_->GetJob(*id);
    if (!rec.ok()) {
      spdlog::error("job {}: cannot load: {}", *id, rec.status().ToString());
      continue;
    }
    if (IsFinal(rec->state)) continue;
    std::shared_ptr<Track> t;
    bool cancel = false;
    {
      std::lock_guard lock(mu_);
      if (stopping_) return;  // left as stored; re-queued on the next start
      cancel = pending_cancel_.erase(*id) > 0;
      if (!cancel) {
        t = std::make_shared<Track>();
        tracks_[*id] = t;
      }
    }
    if (cancel) {
      FinalState fin{
          v1::JOB_STATE_CANCELLED, v1::FAILURE_REASON_UNSPECIFIED, "cancelled", {}, NowUnixMs()};
      if (store_->FinishJob(*id, {}, fin).ok()) hub_->PublishState(*id);
      continue;
    }
    std::lock_guard tl(t->mu);
    NewAttemptLocked(*id, t.get(), false);
  }
}

void SlurmExecutor::MonitorLoop(std::stop_token stop) {
  const auto period = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(opt_.poll_interval_s));
  while (!stop.stop_requested()) {
    {
      std::unique_lock lock(mu_);
      cv_.wait_for(lock, stop, period, [] { return false; });
    }
    if (stop.stop_requested()) return;
    PollOnce();
  }
}

void SlurmExecutor::Forget(const std::string& id) {
  {
    std::lock_guard lock(mu_);
    tracks_.erase(id);
  }
  cv_.notify_all();
}

void SlurmExecutor::NewAttemptLocked(const std::string& id, Track* t, bool resubmit) {
  auto er = store_->GetExecutorRecord(id);
  if (!er.ok()) {
    spdlog::error("job {}: cannot read its executor record ({}); left as stored", id,
                  er.status().ToString());
    t->gone = true;
    Forget(id);
    return;
  }
  ExecutorRecord nr;
  nr.generation = (er->has_value() ? (*er)->generation : 0) + 1;
  nr.resubmits = (er->has_value() ? (*er)->resubmits : 0) + (resubmit ? 1 : 0);
  nr.submitted_unix_ms = NowUnixMs();
  std::string credential = NewWorkerCredential();
  nr.credential_hash = Sha256(credential);
  // The new generation is stored before sbatch: from here on the old attempt cannot write.
  if (Status st = store_->PutExecutorRecord(id, nr); !st.ok()) {
    spdlog::error("job {}: cannot store its attempt ({}); left as stored", id, st.ToString());
    t->gone = true;
    Forget(id);
    return;
  }
  if (Status st = store_->MarkRunning(id, NowUnixMs()); !st.ok()) {
    if (st.code() != StatusCode::kFailedPrecondition)
      spdlog::error("job {}: cannot mark running: {}", id, st.ToString());
    t->gone = true;
    Forget(id);
    return;
  }
  hub_->PublishState(id);
  t->generation = nr.generation;
  t->credential_hash = nr.credential_hash;
  t->credential = std::move(credential);
  t->slurm_id.clear();
  t->running_seen = false;
  t->last_seen = Clock::now();
  t->submit_failures = 0;
  t->upload.clear();
  t->upload_total = -1;
  SbatchLocked(id, t);
}

std::string SlurmExecutor::RenderScript(const std::string& id, int64_t generation,
                                        int threads) const {
  std::string s = opt_.script_template;
  std::string worker = opt_.worker_command;
  if (!opt_.worker_args.empty()) worker += " " + opt_.worker_args;
  ReplaceAll(&s, "{{JOB_ID}}", id);
  ReplaceAll(&s, "{{GENERATION}}", std::to_string(generation));
  ReplaceAll(&s, "{{DAEMON}}", opt_.daemon_address);
  ReplaceAll(&s, "{{WORKER}}", worker);
  ReplaceAll(&s, "{{THREADS}}", std::to_string(threads));
  return s;
}

void SlurmExecutor::SbatchLocked(const std::string& id, Track* t) {
  auto rec = store_->GetJob(id);
  const int threads = rec.ok() ? std::max(1, rec->spec.numerics().threads()) : 1;
  SbatchRequest req;
  req.job_name = "triax-" + id + "-g" + std::to_string(t->generation);
  req.script = RenderScript(id, t->generation, threads);
  req.env = {"TRIAX_WORKER_CREDENTIAL=" + t->credential};
  auto sid = slurm_->Submit(req);
  if (sid.ok()) {
    t->slurm_id = *sid;
    t->credential.clear();  // only the worker's environment holds it from here on
    t->last_seen = Clock::now();
    auto er = store_->GetExecutorRecord(id);
    if (er.ok() && er->has_value()) {
      ExecutorRecord nr = **er;
      nr.external_id = *sid;
      if (Status st = store_->PutExecutorRecord(id, nr); !st.ok())
        spdlog::error("job {}: cannot store Slurm job id {}: {}", id, *sid, st.ToString());
    }
    spdlog::info("job {}: attempt {} submitted as Slurm job {}", id, t->generation, *sid);
    return;
  }
  ++t->submit_failures;
  if (t->submit_failures >= opt_.max_submit_failures) {
    spdlog::error("job {}: sbatch refused it {} times; failing it: {}", id, t->submit_failures,
                  sid.status().message());
    FinalState fin{v1::JOB_STATE_FAILED,
                   v1::FAILURE_REASON_WORKER_LOST,
                   "sbatch refused the job " + std::to_string(t->submit_failures) +
                       " times: " + sid.status().message(),
                   {},
                   NowUnixMs()};
    (void)EndLocked(id, t, fin);
    return;
  }
  const double wait_s =
      std::min(300.0, opt_.poll_interval_s * std::pow(2.0, t->submit_failures - 1));
  t->next_submit = Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                      std::chrono::duration<double>(wait_s));
  spdlog::warn("job {}: sbatch failed ({}); retrying in {:.0f} s", id, sid.status().message(),
               wait_s);
}

Status SlurmExecutor::EndLocked(const std::string& id, Track* t, const FinalState& fin,
                                std::span<const v1::Sample> samples) {
  Status st = store_->FinishJob(id, samples, fin);
  if (st.ok()) {
    if (!samples.empty()) hub_->PublishSamples(id, samples);
    hub_->PublishState(id);
    spdlog::info("job {}: {}{}", id, StateWord(fin.state),
                 fin.error.empty() ? "" : " (" + fin.error + ")");
  } else if (st.code() != StatusCode::kFailedPrecondition) {
    spdlog::error("job {}: cannot store the outcome: {}", id, st.ToString());
    return st;  // the track stays: the worker may retry
  }
  t->gone = true;
  Forget(id);
  return st;
}

void SlurmExecutor::LoseAttemptLocked(const std::string& id, Track* t, const std::string& why) {
  auto er = store_->GetExecutorRecord(id);
  const int used = er.ok() && er->has_value() ? (*er)->resubmits : 0;
  if (used >= opt_.max_resubmits) {
    spdlog::error("job {}: attempt {} lost ({}); no resubmit left", id, t->generation, why);
    FinalState fin{v1::JOB_STATE_FAILED,
                   v1::FAILURE_REASON_WORKER_LOST,
                   why + "; gave up after " + std::to_string(used) + " resubmit(s)",
                   {},
                   NowUnixMs()};
    (void)EndLocked(id, t, fin);
    return;
  }
  spdlog::warn("job {}: attempt {} lost ({}); resubmitting from its last checkpoint ({}/{})", id,
               t->generation, why, used + 1, opt_.max_resubmits);
  NewAttemptLocked(id, t, true);
}

void SlurmExecutor::PollOnce() {
  std::vector<std::pair<std::string, std::shared_ptr<Track>>> snap;
  {
    std::lock_guard lock(mu_);
    snap.assign(tracks_.begin(), tracks_.end());
  }
  std::vector<std::string> ids;
  for (auto& [id, t] : snap) {
    std::lock_guard tl(t->mu);
    if (!t->gone && !t->slurm_id.empty()) ids.push_back(t->slurm_id);
  }
  auto q = slurm_->Query(ids);
  if (!q.ok()) spdlog::warn("slurm: cannot read job states: {}", q.status().message());
  const auto now = Clock::now();
  const auto timeout = std::chrono::duration_cast<Clock::duration>(
      std::chrono::duration<double>(opt_.heartbeat_timeout_s));
  for (auto& [id, t] : snap) {
    std::lock_guard tl(t->mu);
    if (t->gone) continue;
    if (t->slurm_id.empty()) {  // sbatch refused it earlier
      if (now >= t->next_submit) SbatchLocked(id, t.get());
      continue;
    }
    auto rec = store_->GetJob(id);
    if (rec.ok() && IsFinal(rec->state)) {
      t->gone = true;
      Forget(id);
      continue;
    }
    if (!q.ok()) continue;
    auto it = q->find(t->slurm_id);
    if (it == q->end()) {
      LoseAttemptLocked(id, t.get(), "Slurm job " + t->slurm_id + " is gone (unknown to squeue)");
      continue;
    }
    switch (it->second.state) {
      case SlurmJobState::kPending:
        t->running_seen = false;  // the heartbeat clock starts when it runs
        t->last_seen = now;
        break;
      case SlurmJobState::kRunning:
        if (!t->running_seen) {
          t->running_seen = true;
          t->last_seen = std::max(t->last_seen, now);  // grace for the worker's start
        } else if (now - t->last_seen > timeout) {
          const std::string old = t->slurm_id;
          if (Status st = slurm_->Cancel(old); !st.ok())
            spdlog::warn("job {}: {}", id, st.message());
          LoseAttemptLocked(id, t.get(),
                            "no word from the worker for " +
                                std::to_string(static_cast<int>(opt_.heartbeat_timeout_s)) +
                                " s (Slurm job " + old + " was RUNNING; cancelled it)");
        }
        break;
      case SlurmJobState::kEnded:
        LoseAttemptLocked(id, t.get(),
                          "Slurm job " + t->slurm_id + " ended " + it->second.raw +
                              " before the worker sent its outcome");
        break;
    }
  }
}

JobExecutor::CancelResult SlurmExecutor::Cancel(const std::string& id) {
  std::shared_ptr<Track> t;
  {
    std::lock_guard lock(mu_);
    auto it = tracks_.find(id);
    if (it == tracks_.end()) {
      pending_cancel_.insert(id);  // the dispatcher may have just taken it from the queue
      return CancelResult::kNotRunning;
    }
    t = it->second;
  }
  std::string slurm_id;
  {
    std::lock_guard tl(t->mu);
    if (t->gone) return CancelResult::kNotRunning;
    slurm_id = t->slurm_id;
    FinalState fin{
        v1::JOB_STATE_CANCELLED, v1::FAILURE_REASON_UNSPECIFIED, "cancelled", {}, NowUnixMs()};
    (void)EndLocked(id, t.get(), fin);
  }
  if (!slurm_id.empty()) {
    if (Status st = slurm_->Cancel(slurm_id); !st.ok())
      spdlog::warn("job {}: {}", id, st.message());
    else
      spdlog::info("job {}: cancelled Slurm job {}", id, slurm_id);
  }
  return CancelResult::kRunning;
}

Result<std::pair<std::shared_ptr<SlurmExecutor::Track>, std::unique_lock<std::mutex>>>
SlurmExecutor::Authenticate(const v1::WorkerAuth& auth) {
  const std::string& id = auth.job_id();
  if (id.empty() || id.size() > 64) return Status::InvalidArgument("auth.job_id: not a job id");
  const std::string hash = Sha256(auth.credential());
  std::shared_ptr<Track> t;
  {
    std::lock_guard lock(mu_);
    auto it = tracks_.find(id);
    if (it != tracks_.end()) t = it->second;
  }
  if (!t) {
    // Not active here: tell a genuine worker to stop; anyone else learns nothing.
    auto er = store_->GetExecutorRecord(id);
    if (!er.ok() || !er->has_value() ||
        (auth.generation() == (*er)->generation && !ConstantTimeEq(hash, (*er)->credential_hash)) ||
        auth.generation() > (*er)->generation)
      return Status(StatusCode::kPermissionDenied,
                    "auth: unknown job or wrong credential for " + id.substr(0, 64));
    return Status::FailedPrecondition("job " + id + " attempt " +
                                      std::to_string(auth.generation()) +
                                      " is not running (the job has ended or was superseded)");
  }
  std::unique_lock tl(t->mu);
  if (t->gone) return Status::FailedPrecondition("job " + id + " has ended");
  if (auth.generation() < t->generation)
    return Status::FailedPrecondition(
        "job " + id + " attempt " + std::to_string(auth.generation()) +
        " was superseded by attempt " + std::to_string(t->generation));
  if (auth.generation() != t->generation || !ConstantTimeEq(hash, t->credential_hash))
    return Status(StatusCode::kPermissionDenied, "auth: wrong credential for job " + id);
  t->last_seen = Clock::now();
  return std::make_pair(std::move(t), std::move(tl));
}

Result<v1::FetchJobResponse> SlurmExecutor::Fetch(const v1::FetchJobRequest& req) {
  auto a = Authenticate(req.auth());
  if (!a.ok()) return a.status();
  Track* t = a->first.get();
  const std::string& id = req.auth().job_id();
  auto rec = store_->GetJob(id);
  if (!rec.ok()) return rec.status();
  auto ck = store_->LoadCheckpoint(id);
  if (!ck.ok()) return ck.status();
  v1::FetchJobResponse r;
  *r.mutable_spec() = rec->spec;
  if (ck->has_value()) {
    r.set_checkpoint((*ck)->bytes);
    r.set_checkpoint_next_seq((*ck)->next_seq);
    t->committed_next_seq = (*ck)->next_seq;
  }
  r.set_num_samples(rec->num_samples);
  r.set_checkpoint_interval_s(opt_.checkpoint_interval_s);
  r.set_heartbeat_interval_s(opt_.heartbeat_interval_s);
  r.set_sample_batch(opt_.sample_batch);
  r.set_flush_interval_s(opt_.flush_interval_s);
  r.set_checkpoint_chunk_bytes(opt_.checkpoint_chunk_bytes);
  t->upload.clear();
  t->upload_total = -1;
  spdlog::info("job {}: attempt {} fetched by the worker on {} ({}, {} samples stored)", id,
               t->generation, req.host().substr(0, 100),
               ck->has_value() ? "resuming at seq " + std::to_string((*ck)->next_seq)
                               : std::string("from the start"),
               rec->num_samples);
  return r;
}

Status SlurmExecutor::PutSnapshot(const v1::PutSnapshotRequest& req) {
  auto a = Authenticate(req.auth());
  if (!a.ok()) return a.status();
  return store_->PutSnapshot(req.auth().job_id(), req.snapshot());
}

Result<v1::PushSamplesResponse> SlurmExecutor::PushSamples(const v1::PushSamplesRequest& req) {
  auto a = Authenticate(req.auth());
  if (!a.ok()) return a.status();
  const std::string& id = req.auth().job_id();
  const std::vector<v1::Sample> s(req.samples().begin(), req.samples().end());
  TRIAX_RETURN_IF_ERROR(store_->AppendSamples(id, s));
  if (!s.empty()) hub_->PublishSamples(id, s);  // committed first, then streamed
  v1::PushSamplesResponse r;
  if (!s.empty()) r.set_num_samples(s.back().seq() + 1);
  return r;
}

Result<v1::SaveCheckpointResponse> SlurmExecutor::SaveCheckpoint(
    const v1::SaveCheckpointRequest& req) {
  auto a = Authenticate(req.auth());
  if (!a.ok()) return a.status();
  Track* t = a->first.get();
  const std::string& id = req.auth().job_id();
  if (req.total_bytes() <= 0 || req.total_bytes() > kMaxCheckpointBytes)
    return Status::InvalidArgument("total_bytes: " + std::to_string(req.total_bytes()) +
                                   " is outside [1, 1e9]");
  if (req.next_seq() < 0)
    return Status::InvalidArgument("next_seq: " + std::to_string(req.next_seq()) + " is negative");
  const int64_t len = static_cast<int64_t>(req.data().size());
  v1::SaveCheckpointResponse r;
  if (req.offset() == 0) {
    t->upload.clear();
    t->upload_total = req.total_bytes();
    t->upload_next_seq = req.next_seq();
  } else if (t->upload_total < 0 && t->committed_next_seq == req.next_seq() &&
             req.offset() + len == req.total_bytes()) {
    r.set_committed(true);  // a retried last chunk of a committed checkpoint
    return r;
  } else if (req.total_bytes() != t->upload_total || req.next_seq() != t->upload_next_seq ||
             req.offset() != static_cast<int64_t>(t->upload.size())) {
    if (req.total_bytes() == t->upload_total && req.next_seq() == t->upload_next_seq &&
        req.offset() + len <= static_cast<int64_t>(t->upload.size()))
      return r;  // a retried chunk we already have
    return Status::FailedPrecondition(
        "checkpoint upload out of order (offset " + std::to_string(req.offset()) + ", have " +
        std::to_string(t->upload.size()) + " bytes); restart it from offset 0");
  }
  if (static_cast<int64_t>(t->upload.size()) + len > t->upload_total)
    return Status::InvalidArgument("data: the chunk goes past total_bytes");
  t->upload += req.data();
  if (static_cast<int64_t>(t->upload.size()) < t->upload_total) return r;
  const std::vector<v1::Sample> s(req.samples().begin(), req.samples().end());
  Checkpoint ck{std::move(t->upload), t->upload_next_seq};
  t->upload.clear();
  t->upload_total = -1;
  TRIAX_RETURN_IF_ERROR(store_->SaveCheckpoint(id, s, ck));
  if (!s.empty()) hub_->PublishSamples(id, s);
  t->committed_next_seq = ck.next_seq;
  r.set_committed(true);
  return r;
}

Status SlurmExecutor::Finish(const v1::FinishRequest& req) {
  auto a = Authenticate(req.auth());
  if (!a.ok()) return a.status();
  Track* t = a->first.get();
  const std::string& id = req.auth().job_id();
  FinalState fin;
  fin.state = req.state();
  fin.finished_unix_ms = NowUnixMs();
  switch (req.state()) {
    case v1::JOB_STATE_COMPLETED:
      fin.result = req.result();
      break;
    case v1::JOB_STATE_FAILED:
      if (req.result().ByteSizeLong() > 0) fin.result = req.result();  // partial, as locally
      fin.reason = req.reason() == v1::FAILURE_REASON_UNSPECIFIED ? v1::FAILURE_REASON_INTERNAL
                                                                  : req.reason();
      fin.error = req.message().empty() ? "failed" : req.message().substr(0, 2000);
      break;
    default:
      return Status::InvalidArgument("state: " + v1::JobState_Name(req.state()) +
                                     " is not COMPLETED or FAILED");
  }
  const std::vector<v1::Sample> s(req.samples().begin(), req.samples().end());
  return EndLocked(id, t, fin, s);
}

Status SlurmExecutor::Heartbeat(const v1::HeartbeatRequest& req) {
  auto a = Authenticate(req.auth());
  return a.ok() ? Status::Ok() : a.status();
}

}  // namespace triax::server
