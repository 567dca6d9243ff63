// SlurmExecutor against a fake Slurm (no cluster): sbatch gets a fresh credential per
// attempt in its environment (only a hash is stored); the worker calls are authenticated
// (wrong credential: PERMISSION_DENIED; superseded attempt: FAILED_PRECONDITION, nothing
// written); samples, chunked checkpoints and the outcome land in the store; a Slurm job that
// ends without an outcome, or a silent worker, is resubmitted from the last checkpoint a
// bounded number of times, then the job FAILs with WORKER_LOST and the reason; cancel ends
// the job and scancels; a restarted daemon re-attaches instead of resubmitting; sbatch
// refusals are retried, then fail the job.
#include "server/jobs/slurm_executor.h"

#include <gtest/gtest.h>

#include <filesystem>
#include <thread>

#include "server/jobs/job_service.h"
#include "server/store/sqlite_store.h"
#include "testutil/service_fakes.h"

namespace triax::server {
namespace {

using namespace std::chrono_literals;

class FakeSlurm final : public SlurmClient {
 public:
  struct Shared {
    std::mutex mu;
    std::vector<SbatchRequest> submitted;      // in order; Slurm id = index + 100
    std::map<std::string, SlurmJobInfo> jobs;  // what squeue says
    std::vector<std::string> cancelled;
    int refuse = 0;  // refuse this many sbatch calls
  };
  explicit FakeSlurm(std::shared_ptr<Shared> s) : s_(std::move(s)) {}
  Result<std::string> Submit(const SbatchRequest& req) override {
    std::lock_guard lock(s_->mu);
    if (s_->refuse > 0) {
      --s_->refuse;
      return Status::Unavailable("sbatch: error: Slurm controller not responding");
    }
    s_->submitted.push_back(req);
    const std::string id = std::to_string(99 + s_->submitted.size());
    s_->jobs[id] = {SlurmJobState::kPending, "PENDING"};
    return id;
  }
  Result<std::map<std::string, SlurmJobInfo>> Query(const std::vector<std::string>& ids) override {
    std::lock_guard lock(s_->mu);
    std::map<std::string, SlurmJobInfo> out;
    for (const auto& id : ids)
      if (auto it = s_->jobs.find(id); it != s_->jobs.end()) out[id] = it->second;
    return out;
  }
  Status Cancel(const std::string& id) override {
    std::lock_guard lock(s_->mu);
    s_->cancelled.push_back(id);
    s_->jobs[id] = {SlurmJobState::kEnded, "CANCELLED"};
    return Status::Ok();
  }

 private:
  std::shared_ptr<Shared> s_;
};

struct Attempt {
  std::string slurm_id;
  v1::WorkerAuth auth;
};

class SlurmExecutorTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = ::testing::TempDir() + "/slurm_exec_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".db";
    std::filesystem::remove(path_);
    auto s = SqliteStore::Open(path_);
    ASSERT_TRUE(s.ok());
    store_ = std::move(*s);
    slurm_ = std::make_shared<FakeSlurm::Shared>();
    opt_.daemon_address = "head:50051";
    opt_.worker_command = "/opt/triax/bin/triax-worker";
    opt_.poll_interval_s = 3600;  // the tests call PollOnce themselves
    opt_.heartbeat_timeout_s = 3600;
    opt_.max_resubmits = 2;
    opt_.checkpoint_chunk_bytes = 4;
  }

  void Start() {
    ServiceOptions o;
    auto factory = [this](Store* st, JobQueue* q, ProgressHub* hub) {
      auto ex =
          std::make_unique<SlurmExecutor>(st, q, hub, std::make_unique<FakeSlurm>(slurm_), opt_);
      ex_ = ex.get();
      return ex;
    };
    svc_ = std::make_unique<JobService>(store_.get(), testutil::FakeRunner(), o, factory);
    ASSERT_TRUE(svc_->Start().ok());
  }

  std::string Submit(uint64_t seed = 1) {
    v1::JobSpec s;
    s.set_num_clumps(20);
    s.set_seed(seed);
    auto id = svc_->Submit(s);
    EXPECT_TRUE(id.ok()) << id.status().ToString();
    return *id;
  }

  // Waits for the n-th sbatch (1-based) and returns what a worker would know.
  Attempt WaitSubmitted(size_t n) {
    const auto end = std::chrono::steady_clock::now() + 10s;
    while (std::chrono::steady_clock::now() < end) {
      {
        std::lock_guard lock(slurm_->mu);
        if (slurm_->submitted.size() >= n) {
          const SbatchRequest& r = slurm_->submitted[n - 1];
          Attempt a;
          a.slurm_id = std::to_string(99 + n);
          // "triax-<id>-g<G>"
          const auto g = r.job_name.rfind("-g");
          a.auth.set_job_id(r.job_name.substr(6, g - 6));
          a.auth.set_generation(std::stoll(r.job_name.substr(g + 2)));
          for (const auto& e : r.env)
            if (e.rfind("TRIAX_WORKER_CREDENTIAL=", 0) == 0)
              a.auth.set_credential(e.substr(strlen("TRIAX_WORKER_CREDENTIAL=")));
          return a;
        }
      }
      std::this_thread::sleep_for(2ms);
    }
    ADD_FAILURE() << "sbatch #" << n << " never came";
    return {};
  }

  void SetSlurm(const std::string& id, SlurmJobState st, const std::string& raw) {
    std::lock_guard lock(slurm_->mu);
    slurm_->jobs[id] = {st, raw};
  }

  v1::Job Job(const std::string& id) {
    auto j = svc_->Get(id);
    EXPECT_TRUE(j.ok());
    return *j;
  }

  static v1::Sample S(int64_t seq) {
    v1::Sample s;
    s.set_seq(seq);
    s.set_q_pa(10.0 * seq);
    return s;
  }

  // Uploads `bytes` as a checkpoint in chunks, with samples [from, to) on the last chunk.
  void UploadCheckpoint(const v1::WorkerAuth& auth, const std::string& bytes, int64_t next_seq,
                        int64_t from, int64_t to) {
    const int64_t total = static_cast<int64_t>(bytes.size());
    for (int64_t off = 0; off < total; off += 4) {
      v1::SaveCheckpointRequest r;
      *r.mutable_auth() = auth;
      r.set_next_seq(next_seq);
      r.set_total_bytes(total);
      r.set_offset(off);
      r.set_data(bytes.substr(off, 4));
      const bool last = off + 4 >= total;
      if (last)
        for (int64_t k = from; k < to; ++k) *r.add_samples() = S(k);
      auto resp = ex_->SaveCheckpoint(r);
      ASSERT_TRUE(resp.ok()) << resp.status().ToString();
      EXPECT_EQ(resp->committed(), last);
    }
  }

  std::string path_;
  std::unique_ptr<SqliteStore> store_;
  std::shared_ptr<FakeSlurm::Shared> slurm_;
  SlurmOptions opt_;
  std::unique_ptr<JobService> svc_;
  SlurmExecutor* ex_ = nullptr;
};

TEST_F(SlurmExecutorTest, SubmitsWithAFreshCredentialAndStoresOnlyItsHash) {
  Start();
  const std::string id = Submit();
  Attempt a = WaitSubmitted(1);
  EXPECT_EQ(a.auth.job_id(), id);
  EXPECT_EQ(a.auth.generation(), 1);
  ASSERT_EQ(a.auth.credential().size(), 64u);
  {
    std::lock_guard lock(slurm_->mu);
    const std::string& script = slurm_->submitted[0].script;
    EXPECT_NE(script.find("exec /opt/triax/bin/triax-worker --daemon head:50051 --job " + id +
                          " --generation 1"),
              std::string::npos)
        << script;
    EXPECT_EQ(script.find(a.auth.credential()), std::string::npos) << "credential in the script";
  }
  auto rec = store_->GetExecutorRecord(id);
  ASSERT_TRUE(rec.ok() && rec->has_value());
  EXPECT_EQ((*rec)->generation, 1);
  EXPECT_EQ((*rec)->credential_hash, Sha256(a.auth.credential()));
  EXPECT_NE((*rec)->credential_hash, a.auth.credential());
  EXPECT_EQ((*rec)->external_id, a.slurm_id);
  EXPECT_EQ(Job(id).state(), v1::JOB_STATE_RUNNING);
  EXPECT_EQ(ex_->NumRunning(), 1);
}

TEST_F(SlurmExecutorTest, RefusesWrongCredentialAndUnknownJob) {
  Start();
  const std::string id = Submit();
  Attempt a = WaitSubmitted(1);
  v1::FetchJobRequest f;
  *f.mutable_auth() = a.auth;
  f.mutable_auth()->set_credential(std::string(64, '0'));
  EXPECT_EQ(ex_->Fetch(f).status().code(), StatusCode::kPermissionDenied);
  f.mutable_auth()->set_credential("");
  EXPECT_EQ(ex_->Fetch(f).status().code(), StatusCode::kPermissionDenied);
  f.mutable_auth()->set_job_id("j-000000000000");
  f.mutable_auth()->set_credential(a.auth.credential());
  EXPECT_EQ(ex_->Fetch(f).status().code(), StatusCode::kPermissionDenied);
  v1::PushSamplesRequest p;
  *p.mutable_auth() = a.auth;
  p.mutable_auth()->set_credential(std::string(64, 'f'));
  *p.add_samples() = S(0);
  EXPECT_EQ(ex_->PushSamples(p).status().code(), StatusCode::kPermissionDenied);
  EXPECT_EQ(Job(id).num_samples(), 0);  // nothing written
}

TEST_F(SlurmExecutorTest, WorkerRunsTheJobThroughFetchPushCheckpointFinish) {
  Start();
  const std::string id = Submit(7);
  Attempt a = WaitSubmitted(1);
  v1::FetchJobRequest f;
  *f.mutable_auth() = a.auth;
  auto job = ex_->Fetch(f);
  ASSERT_TRUE(job.ok()) << job.status().ToString();
  EXPECT_EQ(job->spec().seed(), 7u);
  EXPECT_EQ(job->spec().num_clumps(), 20);
  EXPECT_TRUE(job->checkpoint().empty());
  EXPECT_EQ(job->checkpoint_chunk_bytes(), 4);

  v1::PushSamplesRequest p;
  *p.mutable_auth() = a.auth;
  for (int k = 0; k < 3; ++k) *p.add_samples() = S(k);
  ASSERT_TRUE(ex_->PushSamples(p).ok());
  ASSERT_TRUE(ex_->PushSamples(p).ok());  // a retried push: no duplicate
  EXPECT_EQ(Job(id).num_samples(), 3);
  UploadCheckpoint(a.auth, "0123456789", 5, 3, 5);  // 3 chunks; samples 3, 4 with the last
  auto ck = store_->LoadCheckpoint(id);
  ASSERT_TRUE(ck.ok() && ck->has_value());
  EXPECT_EQ((*ck)->bytes, "0123456789");
  EXPECT_EQ((*ck)->next_seq, 5);
  EXPECT_EQ(Job(id).num_samples(), 5);

  v1::SaveCheckpointRequest bad;  // a chunk out of order
  *bad.mutable_auth() = a.auth;
  bad.set_next_seq(6);
  bad.set_total_bytes(8);
  bad.set_offset(4);
  bad.set_data("abcd");
  EXPECT_EQ(ex_->SaveCheckpoint(bad).status().code(), StatusCode::kFailedPrecondition);

  v1::FinishRequest fin;
  *fin.mutable_auth() = a.auth;
  fin.set_state(v1::JOB_STATE_CANCELLED);
  EXPECT_EQ(ex_->Finish(fin).code(), StatusCode::kInvalidArgument);
  fin.set_state(v1::JOB_STATE_COMPLETED);
  fin.mutable_result()->set_q_crit_pa(1234.5);
  *fin.add_samples() = S(5);
  ASSERT_TRUE(ex_->Finish(fin).ok());
  v1::Job j = Job(id);
  EXPECT_EQ(j.state(), v1::JOB_STATE_COMPLETED);
  EXPECT_EQ(j.result().q_crit_pa(), 1234.5);
  EXPECT_EQ(j.num_samples(), 6);
  EXPECT_EQ(ex_->NumRunning(), 0);
  // The Slurm job ends after the outcome: no resubmit.
  SetSlurm(a.slurm_id, SlurmJobState::kEnded, "COMPLETED");
  ex_->PollOnce();
  std::lock_guard lock(slurm_->mu);
  EXPECT_EQ(slurm_->submitted.size(), 1u);
}

// A remote worker's particle snapshots go into the store, with its credential only.
TEST_F(SlurmExecutorTest, WorkerSnapshotsAreStoredWithItsCredentialOnly) {
  Start();
  const std::string id = Submit();
  Attempt a = WaitSubmitted(1);
  v1::FetchJobRequest f;
  *f.mutable_auth() = a.auth;
  ASSERT_TRUE(ex_->Fetch(f).ok());
  v1::PutSnapshotRequest p;
  *p.mutable_auth() = a.auth;
  p.mutable_snapshot()->set_seq(4);
  p.mutable_snapshot()->set_kind(v1::SNAPSHOT_KIND_COMPACTION_END);
  p.mutable_snapshot()->add_sphere_radius_m(0.001f);
  p.mutable_auth()->set_credential(std::string(64, 'f'));
  EXPECT_EQ(ex_->PutSnapshot(p).code(), StatusCode::kPermissionDenied);
  EXPECT_TRUE(store_->ListSnapshots(id)->empty());
  *p.mutable_auth() = a.auth;
  ASSERT_TRUE(ex_->PutSnapshot(p).ok());
  auto list = store_->ListSnapshots(id);
  ASSERT_TRUE(list.ok());
  ASSERT_EQ(list->size(), 1u);
  EXPECT_EQ((*list)[0].seq(), 4);
  EXPECT_EQ((*list)[0].num_spheres(), 1);
}

TEST_F(SlurmExecutorTest, LostWorkerIsResubmittedFromItsCheckpointThenFailsWhenOutOfResubmits) {
  Start();
  const std::string id = Submit();
  Attempt a1 = WaitSubmitted(1);
  v1::FetchJobRequest f;
  *f.mutable_auth() = a1.auth;
  ASSERT_TRUE(ex_->Fetch(f).ok());
  SetSlurm(a1.slurm_id, SlurmJobState::kRunning, "RUNNING");
  ex_->PollOnce();
  UploadCheckpoint(a1.auth, "ckpt-one", 4, 0, 6);
  // The node dies: Slurm says NODE_FAIL, the worker never finished.
  SetSlurm(a1.slurm_id, SlurmJobState::kEnded, "NODE_FAIL");
  ex_->PollOnce();
  Attempt a2 = WaitSubmitted(2);
  EXPECT_EQ(a2.auth.generation(), 2);
  EXPECT_NE(a2.auth.credential(), a1.auth.credential());
  EXPECT_EQ(Job(id).state(), v1::JOB_STATE_RUNNING);
  // The old attempt may not write any more.
  v1::PushSamplesRequest p;
  *p.mutable_auth() = a1.auth;
  *p.add_samples() = S(6);
  EXPECT_EQ(ex_->PushSamples(p).status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(Job(id).num_samples(), 6);
  // The new one resumes from the checkpoint.
  *f.mutable_auth() = a2.auth;
  auto job = ex_->Fetch(f);
  ASSERT_TRUE(job.ok());
  EXPECT_EQ(job->checkpoint(), "ckpt-one");
  EXPECT_EQ(job->checkpoint_next_seq(), 4);
  EXPECT_EQ(job->num_samples(), 6);
  // Slurm forgets it (purged): lost again -> attempt 3 (the 2nd and last resubmit).
  {
    std::lock_guard lock(slurm_->mu);
    slurm_->jobs.erase(a2.slurm_id);
  }
  ex_->PollOnce();
  Attempt a3 = WaitSubmitted(3);
  EXPECT_EQ(a3.auth.generation(), 3);
  SetSlurm(a3.slurm_id, SlurmJobState::kEnded, "TIMEOUT");
  ex_->PollOnce();
  v1::Job j = Job(id);
  EXPECT_EQ(j.state(), v1::JOB_STATE_FAILED);
  EXPECT_EQ(j.failure_reason(), v1::FAILURE_REASON_WORKER_LOST);
  EXPECT_NE(j.error().find("ended TIMEOUT"), std::string::npos) << j.error();
  EXPECT_NE(j.error().find("2 resubmit"), std::string::npos) << j.error();
  auto rec = store_->GetJob(id);
  EXPECT_EQ(rec->attempts, 3);
  std::lock_guard lock(slurm_->mu);
  EXPECT_EQ(slurm_->submitted.size(), 3u);
}

TEST_F(SlurmExecutorTest, SilentWorkerIsCancelledAndResubmitted) {
  opt_.heartbeat_timeout_s = 0.05;
  Start();
  const std::string id = Submit();
  Attempt a1 = WaitSubmitted(1);
  SetSlurm(a1.slurm_id, SlurmJobState::kRunning, "RUNNING");
  ex_->PollOnce();  // first seen running: the heartbeat clock starts
  v1::HeartbeatRequest hb;
  *hb.mutable_auth() = a1.auth;
  ASSERT_TRUE(ex_->Heartbeat(hb).ok());
  ex_->PollOnce();  // fresh heartbeat: nothing happens
  {
    std::lock_guard lock(slurm_->mu);
    EXPECT_EQ(slurm_->submitted.size(), 1u);
  }
  std::this_thread::sleep_for(100ms);
  ex_->PollOnce();  // silent past the timeout
  Attempt a2 = WaitSubmitted(2);
  EXPECT_EQ(a2.auth.generation(), 2);
  std::lock_guard lock(slurm_->mu);
  ASSERT_EQ(slurm_->cancelled.size(), 1u);
  EXPECT_EQ(slurm_->cancelled[0], a1.slurm_id);
  (void)id;
}

TEST_F(SlurmExecutorTest, CancelEndsTheJobAndScancelsIt) {
  Start();
  const std::string id = Submit();
  Attempt a = WaitSubmitted(1);
  auto j = svc_->Cancel(id, 100);
  ASSERT_TRUE(j.ok());
  EXPECT_EQ(j->state(), v1::JOB_STATE_CANCELLED);
  {
    std::lock_guard lock(slurm_->mu);
    ASSERT_EQ(slurm_->cancelled.size(), 1u);
    EXPECT_EQ(slurm_->cancelled[0], a.slurm_id);
  }
  v1::PushSamplesRequest p;
  *p.mutable_auth() = a.auth;
  *p.add_samples() = S(0);
  EXPECT_EQ(ex_->PushSamples(p).status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(Job(id).num_samples(), 0);
  ex_->PollOnce();  // CANCELLED in Slurm too: no resubmit
  std::lock_guard lock(slurm_->mu);
  EXPECT_EQ(slurm_->submitted.size(), 1u);
}

TEST_F(SlurmExecutorTest, RestartReattachesInsteadOfSubmittingAgain) {
  Start();
  const std::string id = Submit();
  Attempt a = WaitSubmitted(1);
  SetSlurm(a.slurm_id, SlurmJobState::kRunning, "RUNNING");
  svc_.reset();  // daemon shutdown: the Slurm job keeps running
  Start();
  EXPECT_EQ(ex_->NumRunning(), 1);
  ex_->PollOnce();
  {
    std::lock_guard lock(slurm_->mu);
    EXPECT_EQ(slurm_->submitted.size(), 1u);  // not submitted again
    EXPECT_TRUE(slurm_->cancelled.empty());
  }
  // The same worker goes on with its credential.
  v1::PushSamplesRequest p;
  *p.mutable_auth() = a.auth;
  *p.add_samples() = S(0);
  ASSERT_TRUE(ex_->PushSamples(p).ok());
  v1::FinishRequest fin;
  *fin.mutable_auth() = a.auth;
  fin.set_state(v1::JOB_STATE_FAILED);
  fin.set_reason(v1::FAILURE_REASON_NON_FINITE);
  fin.set_message("NaN (fake)");
  ASSERT_TRUE(ex_->Finish(fin).ok());
  v1::Job j = Job(id);
  EXPECT_EQ(j.state(), v1::JOB_STATE_FAILED);
  EXPECT_EQ(j.failure_reason(), v1::FAILURE_REASON_NON_FINITE);
  EXPECT_EQ(j.num_samples(), 1);
}

TEST_F(SlurmExecutorTest, RefusedSbatchIsRetriedThenFailsTheJob) {
  opt_.poll_interval_s = 0.001;  // retry backoff base (the monitor thread also polls)
  opt_.max_submit_failures = 3;
  {
    std::lock_guard lock(slurm_->mu);
    slurm_->refuse = 1;
  }
  Start();
  const std::string id = Submit();
  Attempt a = WaitSubmitted(1);  // the second try went through
  EXPECT_EQ(a.auth.generation(), 1);
  EXPECT_EQ(Job(id).state(), v1::JOB_STATE_RUNNING);
  {
    std::lock_guard lock(slurm_->mu);
    slurm_->refuse = 100;
  }
  const std::string id2 = Submit(2);
  const auto end = std::chrono::steady_clock::now() + 10s;
  while (Job(id2).state() != v1::JOB_STATE_FAILED && std::chrono::steady_clock::now() < end)
    std::this_thread::sleep_for(5ms);
  v1::Job j = Job(id2);
  EXPECT_EQ(j.state(), v1::JOB_STATE_FAILED);
  EXPECT_EQ(j.failure_reason(), v1::FAILURE_REASON_WORKER_LOST);
  EXPECT_NE(j.error().find("sbatch refused the job 3 times"), std::string::npos) << j.error();
}

TEST(SlurmStateTest, ParsesSqueueWords) {
  EXPECT_EQ(ParseSlurmState("PENDING"), SlurmJobState::kPending);
  EXPECT_EQ(ParseSlurmState("CONFIGURING"), SlurmJobState::kPending);
  EXPECT_EQ(ParseSlurmState("RUNNING"), SlurmJobState::kRunning);
  EXPECT_EQ(ParseSlurmState("COMPLETING"), SlurmJobState::kRunning);
  for (const char* w : {"COMPLETED", "FAILED", "CANCELLED", "TIMEOUT", "PREEMPTED", "NODE_FAIL",
                        "OUT_OF_MEMORY", "BOOT_FAIL", "DEADLINE"})
    EXPECT_EQ(ParseSlurmState(w), SlurmJobState::kEnded) << w;
}

TEST(RunProcessTest, PassesStdinAndEnvAndReportsExitCodes) {
  auto r = RunProcess({"sh", "-c", "cat; echo \"[$TRIAX_T]\"; echo err >&2; exit 3"},
                      {"TRIAX_T=secret"}, "from stdin\n", 10);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->exit_code, 3);
  EXPECT_EQ(r->out, "from stdin\n[secret]\n");
  EXPECT_EQ(r->err, "err\n");
  auto t = RunProcess({"sleep", "5"}, {}, "", 0.2);
  EXPECT_EQ(t.status().code(), StatusCode::kUnavailable);
  auto n = RunProcess({"/nonexistent/sbatch"}, {}, "", 5);
  EXPECT_EQ(n.status().code(), StatusCode::kUnavailable);
}

}  // namespace
}  // namespace triax::server
