// Fakes for the service tests: a fast fake runner (RunnerFns) and a CrashingStore that
// "kills the daemon" at a chosen write: that write and every later one fail without
// touching the database, so only what was committed before survives (like leveldb's
// fault-injection Env). Reopen the file to "restart".
#pragma once

#include <atomic>
#include <chrono>
#include <functional>
#include <stdexcept>
#include <string>
#include <thread>

#include "server/jobs/runner_fns.h"
#include "server/store/store.h"

namespace triax::testutil {

struct FakeRunnerOptions {
  int samples = 40;                         // seq 0 .. samples-1
  std::chrono::microseconds period{1000};   // between samples
  int checkpoint_every = 10;                // samples between checkpoints; 0: never
  bool throw_at_half = false;               // the runner throws halfway
  bool fail_at_half = false;                // the runner returns FAILED (NON_FINITE) halfway
  std::chrono::milliseconds stop_delay{0};  // how long the runner takes to stop once asked
  // Called when the runner sees its stop, with what cb.checkpoint_on_stop answers (true when
  // unset): whether the real runner would encode a checkpoint.
  std::function<void(bool)> on_stop_seen;
};

// Sample values are a pure function of (seed, seq), so repeats are identical.
inline v1::Sample FakeSample(uint64_t seed, int64_t seq, int total) {
  v1::Sample s;
  s.set_seq(seq);
  s.set_phase(seq < total / 4 ? v1::PHASE_COMPACTION : v1::PHASE_SHEAR);
  s.set_step(seq * 100);
  s.set_eps_ax(0.001 * seq);
  s.set_q_pa(1000.0 * seq + static_cast<double>(seed));
  s.set_eps_v(-0.0001 * seq);
  s.set_rattlers(seq % 7);
  return s;
}

inline server::RunnerFns FakeRunner(FakeRunnerOptions o = {}) {
  auto body = [o](const v1::JobSpec& spec, int64_t from, const protocol::RunCallbacks& cb,
                  std::stop_token stop) {
    protocol::JobOutcome out;
    for (int64_t seq = from; seq < o.samples; ++seq) {
      if (stop.stop_requested()) {
        if (o.on_stop_seen) o.on_stop_seen(!cb.checkpoint_on_stop || cb.checkpoint_on_stop());
        std::this_thread::sleep_for(o.stop_delay);
        out.state = v1::JOB_STATE_CANCELLED;
        return out;
      }
      if (o.throw_at_half && seq == o.samples / 2) throw std::runtime_error("fake blow-up");
      if (o.fail_at_half && seq == o.samples / 2) {
        out.state = v1::JOB_STATE_FAILED;
        out.reason = v1::FAILURE_REASON_NON_FINITE;
        out.message = "non-finite velocity (fake)";
        return out;
      }
      std::this_thread::sleep_for(o.period);
      cb.on_sample(FakeSample(spec.seed(), seq, o.samples));
      if (o.checkpoint_every > 0 && (seq + 1) % o.checkpoint_every == 0 && cb.on_checkpoint) {
        cb.on_checkpoint(std::to_string(seq + 1) + "|" + spec.SerializeAsString(), seq + 1);
      }
    }
    out.state = v1::JOB_STATE_COMPLETED;
    out.result.set_q_crit_pa(1000.0 * (o.samples - 1));
    out.result.set_e0(0.6);
    return out;
  };
  server::RunnerFns f;
  f.with_defaults = [](const v1::JobSpec& s) { return protocol::WithDefaults(s); };
  f.validate = [](const v1::JobSpec& s) { return protocol::ValidateJobSpec(s); };
  f.run = [body](const v1::JobSpec& s, const protocol::RunCallbacks& cb, std::stop_token st) {
    return body(s, 0, cb, st);
  };
  // As the real runner: the checkpoint carries its spec, checked against the job's.
  f.resume = [body](const std::string& ck, const v1::JobSpec& job_spec,
                    const protocol::RunCallbacks& cb, std::stop_token st) {
    const auto bar = ck.find('|');
    v1::JobSpec spec;
    spec.ParseFromString(ck.substr(bar + 1));
    if (protocol::WithDefaults(spec).SerializeAsString() !=
        protocol::WithDefaults(job_spec).SerializeAsString()) {
      protocol::JobOutcome out;
      out.state = v1::JOB_STATE_FAILED;
      out.reason = v1::FAILURE_REASON_INTERNAL;
      out.message = "checkpoint unusable: it is of another spec than the job's";
      return out;
    }
    return body(spec, std::stoll(ck.substr(0, bar)), cb, st);
  };
  return f;
}

// Forwards to `inner` until the `crash_at`-th write (0-based); that write and all later ones
// fail with UNAVAILABLE and change nothing. Reads always pass. SetDiskFull simulates a full
// disk instead.
class CrashingStore final : public server::Store {
 public:
  CrashingStore(server::Store* inner, int64_t crash_at) : inner_(inner), crash_at_(crash_at) {}
  bool crashed() const { return writes_.load() > crash_at_; }
  // While set, every write fails with ResourceExhausted and changes nothing (a full disk);
  // those writes are not counted towards crash_at.
  void SetDiskFull(bool full) { disk_full_ = full; }
  int64_t writes() const { return writes_.load(); }

  Status CreateJob(server::JobRecord* r) override {
    if (Status g = Gate(); !g.ok()) return g;
    return inner_->CreateJob(r);
  }
  Result<server::JobRecord> GetJob(const std::string& id) override { return inner_->GetJob(id); }
  Result<std::vector<server::JobRecord>> ListJobs(const server::JobFilter& f) override {
    return inner_->ListJobs(f);
  }
  Result<std::vector<server::JobRecord>> UnfinishedJobs() override {
    return inner_->UnfinishedJobs();
  }
  Result<int64_t> CountJobs(v1::JobState s) override { return inner_->CountJobs(s); }
  Status MarkRunning(const std::string& id, int64_t t) override {
    if (Status g = Gate(); !g.ok()) return g;
    return inner_->MarkRunning(id, t);
  }
  Status AppendSamples(const std::string& id, std::span<const v1::Sample> s) override {
    if (Status g = Gate(); !g.ok()) return g;
    return inner_->AppendSamples(id, s);
  }
  Status SaveCheckpoint(const std::string& id, std::span<const v1::Sample> s,
                        const server::Checkpoint& ck) override {
    if (Status g = Gate(); !g.ok()) return g;
    return inner_->SaveCheckpoint(id, s, ck);
  }
  Result<std::optional<server::Checkpoint>> LoadCheckpoint(const std::string& id) override {
    return inner_->LoadCheckpoint(id);
  }
  Status FinishJob(const std::string& id, std::span<const v1::Sample> s,
                   const server::FinalState& f) override {
    if (Status g = Gate(); !g.ok()) return g;
    return inner_->FinishJob(id, s, f);
  }
  Result<std::vector<v1::Sample>> GetSamples(const std::string& id, int64_t from,
                                             int32_t limit) override {
    return inner_->GetSamples(id, from, limit);
  }
  Status CreateCampaign(server::CampaignRecord* c, std::vector<server::JobRecord>* j) override {
    if (Status g = Gate(); !g.ok()) return g;
    return inner_->CreateCampaign(c, j);
  }
  Result<server::CampaignRecord> GetCampaign(const std::string& id) override {
    return inner_->GetCampaign(id);
  }
  Result<std::vector<server::CampaignRecord>> ListCampaigns(int64_t after, int32_t n) override {
    return inner_->ListCampaigns(after, n);
  }
  Result<server::CampaignCounts> CountCampaignJobs(const std::string& id) override {
    return inner_->CountCampaignJobs(id);
  }
  Status MarkCampaignCancelled(const std::string& id) override {
    if (Status g = Gate(); !g.ok()) return g;
    return inner_->MarkCampaignCancelled(id);
  }
  Result<std::optional<server::ExecutorRecord>> GetExecutorRecord(const std::string& id) override {
    return inner_->GetExecutorRecord(id);
  }
  Status PutExecutorRecord(const std::string& id, const server::ExecutorRecord& r) override {
    if (Status g = Gate(); !g.ok()) return g;
    return inner_->PutExecutorRecord(id, r);
  }

 private:
  // A write passes, or fails as a crash (UNAVAILABLE, counted) or a full disk.
  Status Gate() {
    if (disk_full_.load()) return Status::ResourceExhausted("the disk is full (test)");
    if (writes_.fetch_add(1) < crash_at_) return Status::Ok();
    return Status::Unavailable("crashed (test)");
  }
  std::atomic<bool> disk_full_{false};
  server::Store* inner_;
  int64_t crash_at_;
  std::atomic<int64_t> writes_{0};
};

}  // namespace triax::testutil
