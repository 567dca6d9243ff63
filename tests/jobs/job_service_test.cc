// JobService without a network: submit -> run -> complete; validation stores nothing;
// FIFO within a priority; a throwing runner fails only its job; cancel of queued and running
// jobs; watchers (late, slow, many) all get the same gap-free sequence; crash at every store
// write (CrashingStore) and restart: no acknowledged job or stored sample lost, every job
// completes with samples 0..n-1; shutdown then restart resumes from the checkpoint.
#include "server/jobs/job_service.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <mutex>
#include <set>
#include <sstream>
#include <thread>

#include "client/report/progress.h"
#include "server/jobs/campaign_archive.h"
#include "server/jobs/campaign_cursor.h"
#include "server/store/sqlite_store.h"
#include "testutil/service_fakes.h"
#include "triax/v1/json.h"

namespace triax::server {
namespace {

using namespace std::chrono_literals;

class JobServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = ::testing::TempDir() + "/jobs_test_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".db";
    std::filesystem::remove(path_);
    auto s = SqliteStore::Open(path_);
    ASSERT_TRUE(s.ok());
    store_ = std::move(*s);
  }

  std::unique_ptr<JobService> Make(RunnerFns r, int workers = 1, Store* store = nullptr) {
    ServiceOptions o;
    o.worker.workers = workers;
    o.worker.sample_batch = 4;
    o.worker.flush_interval_s = 0.01;
    o.worker.checkpoint_interval_s = 0;  // the fake runner checkpoints on its own schedule
    auto svc = std::make_unique<JobService>(store ? store : store_.get(), std::move(r), o);
    EXPECT_TRUE(svc->Start().ok());
    return svc;
  }

  static v1::JobSpec Tiny(uint64_t seed = 1) {
    v1::JobSpec s;
    s.set_num_clumps(20);
    s.set_seed(seed);
    return s;
  }

  static v1::Job WaitFinal(JobService& svc, const std::string& id,
                           std::chrono::seconds limit = 30s) {
    const auto end = std::chrono::steady_clock::now() + limit;
    v1::Job j;
    while (std::chrono::steady_clock::now() < end) {
      auto r = svc.Get(id);
      EXPECT_TRUE(r.ok());
      j = *r;
      if (IsFinal(j.state())) return j;
      std::this_thread::sleep_for(5ms);
    }
    ADD_FAILURE() << "job " << id << " did not finish";
    return j;
  }

  // The worker lets go of a job just after storing its final state.
  static bool WaitIdle(JobService& svc) {
    for (int i = 0; i < 2000 && svc.Info().running() != 0; ++i) std::this_thread::sleep_for(1ms);
    return svc.Info().running() == 0;
  }

  // Drains a cursor by polling (as the reactor does on notify); returns the samples' seqs
  // and the final job state.
  static std::vector<int64_t> Drain(WatchCursor& c, v1::JobState* final_state,
                                    std::chrono::microseconds pause = 0us) {
    std::vector<int64_t> seqs;
    const auto end = std::chrono::steady_clock::now() + 30s;
    while (std::chrono::steady_clock::now() < end) {
      v1::WatchEvent ev;
      auto k = c.Next(&ev);
      EXPECT_TRUE(k.ok());
      if (!k.ok() || *k == WatchCursor::Kind::kEnd) break;
      if (*k == WatchCursor::Kind::kWait) {
        std::this_thread::sleep_for(1ms);
        continue;
      }
      if (ev.has_sample()) seqs.push_back(ev.sample().seq());
      if (ev.has_job()) *final_state = ev.job().state();
      if (pause.count()) std::this_thread::sleep_for(pause);
    }
    return seqs;
  }

  static void ExpectContinuous(const std::vector<int64_t>& seqs, int n) {
    ASSERT_EQ(static_cast<int>(seqs.size()), n);
    for (int i = 0; i < n; ++i) ASSERT_EQ(seqs[i], i);
  }

  void ExpectStoredContinuous(const std::string& id, int n, uint64_t seed = 1) {
    auto s = store_->GetSamples(id, 0, 100000);
    ASSERT_TRUE(s.ok());
    std::vector<int64_t> seqs;
    for (auto& x : *s) {
      seqs.push_back(x.seq());
      EXPECT_EQ(x.q_pa(), testutil::FakeSample(seed, x.seq(), n).q_pa());
    }
    ExpectContinuous(seqs, n);
  }

  std::string path_;
  std::unique_ptr<SqliteStore> store_;
};

TEST_F(JobServiceTest, SubmitRunsToCompletionAndStoresEverything) {
  auto svc = Make(testutil::FakeRunner());
  auto id = svc->Submit(Tiny());
  ASSERT_TRUE(id.ok()) << id.status().ToString();
  v1::Job j = WaitFinal(*svc, *id);
  EXPECT_EQ(j.state(), v1::JOB_STATE_COMPLETED);
  EXPECT_EQ(j.result().q_crit_pa(), 39000.0);
  EXPECT_EQ(j.num_samples(), 40);
  EXPECT_EQ(j.progress(), 1.0);
  EXPECT_EQ(j.spec().numerics().threads(), 1);  // resolved and stored with the job
  EXPECT_GT(j.finished_unix_ms(), 0);
  ExpectStoredContinuous(*id, 40);
}

TEST_F(JobServiceTest, InvalidSpecStoresNothing) {
  auto svc = Make(testutil::FakeRunner());
  v1::JobSpec bad = Tiny();
  bad.set_num_clumps(0);
  bad.set_confining_pressure_pa(-1);
  auto id = svc->Submit(bad);
  ASSERT_EQ(id.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(id.status().message().find("num_clumps: 0 is outside [1, 200000]"), std::string::npos);
  EXPECT_NE(id.status().message().find("confining_pressure_pa"), std::string::npos);
  EXPECT_EQ(store_->ListJobs({})->size(), 0u);
}

TEST_F(JobServiceTest, FifoWithinPriority) {
  testutil::FakeRunnerOptions fo;
  fo.samples = 3;
  auto svc = Make(testutil::FakeRunner(fo), 1);
  std::vector<std::string> ids;
  for (int p : {0, 0, 5, 0, 5}) {
    v1::JobSpec s = Tiny();
    s.set_priority(p);
    ids.push_back(*svc->Submit(s));
  }
  for (auto& id : ids) WaitFinal(*svc, id);
  std::vector<std::pair<int64_t, std::string>> started;
  for (auto& id : ids) started.push_back({svc->Get(id)->started_unix_ms(), id});
  // The first may start before the others are queued; after it: 5, 5, then 0, 0 in order.
  const auto s = [&](int i) { return svc->Get(ids[i])->started_unix_ms(); };
  EXPECT_LE(s(2), s(4));
  EXPECT_LE(s(4), s(1));
  EXPECT_LE(s(1), s(3));
}

TEST_F(JobServiceTest, ThrowingRunnerFailsOnlyItsJob) {
  testutil::FakeRunnerOptions fo;
  fo.throw_at_half = true;
  auto svc = Make(testutil::FakeRunner(fo));
  auto a = svc->Submit(Tiny());
  v1::Job j = WaitFinal(*svc, *a);
  EXPECT_EQ(j.state(), v1::JOB_STATE_FAILED);
  EXPECT_EQ(j.failure_reason(), v1::FAILURE_REASON_INTERNAL);
  EXPECT_FALSE(j.error().empty());
  EXPECT_EQ(j.num_samples(), 20);  // what it produced before throwing is kept
  // The worker lives on.
  auto b = svc->Submit(Tiny());
  EXPECT_EQ(WaitFinal(*svc, *b).state(), v1::JOB_STATE_FAILED);
  EXPECT_TRUE(WaitIdle(*svc));
}

TEST_F(JobServiceTest, FailedRunKeepsItsReasonAndTheNextJobRuns) {
  testutil::FakeRunnerOptions fo;
  fo.fail_at_half = true;
  auto svc = Make(testutil::FakeRunner(fo));
  v1::Job j = WaitFinal(*svc, *svc->Submit(Tiny()));
  EXPECT_EQ(j.state(), v1::JOB_STATE_FAILED);
  EXPECT_EQ(j.failure_reason(), v1::FAILURE_REASON_NON_FINITE);
  EXPECT_EQ(j.error(), "non-finite velocity (fake)");
  EXPECT_FALSE(j.has_result());
  EXPECT_EQ(WaitFinal(*svc, *svc->Submit(Tiny())).state(), v1::JOB_STATE_FAILED);
}

TEST_F(JobServiceTest, RunnerThatSkipsSamplesFailsItsJob) {
  RunnerFns r = testutil::FakeRunner();
  r.run = [](const v1::JobSpec& spec, const protocol::RunCallbacks& cb, std::stop_token stop) {
    for (int64_t seq : {0, 1, 2, 5, 6}) {
      if (stop.stop_requested()) break;
      cb.on_sample(testutil::FakeSample(spec.seed(), seq, 10));
    }
    protocol::JobOutcome out;
    out.state = stop.stop_requested() ? v1::JOB_STATE_CANCELLED : v1::JOB_STATE_COMPLETED;
    return out;
  };
  auto svc = Make(r);
  v1::Job j = WaitFinal(*svc, *svc->Submit(Tiny()));
  EXPECT_EQ(j.state(), v1::JOB_STATE_FAILED);
  EXPECT_EQ(j.failure_reason(), v1::FAILURE_REASON_INTERNAL);
  EXPECT_EQ(j.num_samples(), 3);
  EXPECT_TRUE(svc->Submit(Tiny()).ok());  // the store still takes writes
}

TEST_F(JobServiceTest, CancelQueuedAndRunning) {
  testutil::FakeRunnerOptions fo;
  fo.samples = 100000;
  fo.period = 2ms;
  auto svc = Make(testutil::FakeRunner(fo), 1);
  auto running = *svc->Submit(Tiny());
  auto queued = *svc->Submit(Tiny());
  while (svc->Get(running)->state() != v1::JOB_STATE_RUNNING) std::this_thread::sleep_for(2ms);
  auto q = svc->Cancel(queued);
  ASSERT_TRUE(q.ok());
  EXPECT_EQ(q->state(), v1::JOB_STATE_CANCELLED);
  const auto t0 = std::chrono::steady_clock::now();
  auto r = svc->Cancel(running, 2000);  // waiting for the end (the rpc does not)
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->state(), v1::JOB_STATE_CANCELLED);
  EXPECT_LT(std::chrono::steady_clock::now() - t0, 1s);
  EXPECT_EQ(svc->Cancel(running).status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(svc->Cancel("j-unknown").status().code(), StatusCode::kNotFound);
  // The worker is free again.
  EXPECT_TRUE(WaitIdle(*svc));
}

// Cancel (as the rpc calls it) returns at once, however long the job takes to stop, and the
// runner is told that a cancelled job needs no checkpoint (a shutdown's stop does).
TEST_F(JobServiceTest, CancelReturnsAtOnceAndSkipsTheStopCheckpoint) {
  std::mutex mu;
  std::vector<bool> seen;  // checkpoint_on_stop's answers
  testutil::FakeRunnerOptions fo;
  fo.samples = 100000;
  fo.period = 2ms;
  fo.stop_delay = 800ms;  // a slow set-up step
  fo.on_stop_seen = [&](bool wanted) {
    std::lock_guard lock(mu);
    seen.push_back(wanted);
  };
  auto svc = Make(testutil::FakeRunner(fo), 1);
  const std::string id = *svc->Submit(Tiny());
  while (svc->Get(id)->state() != v1::JOB_STATE_RUNNING) std::this_thread::sleep_for(2ms);
  const auto t0 = std::chrono::steady_clock::now();
  auto r = svc->Cancel(id);
  const auto answered = std::chrono::steady_clock::now() - t0;
  ASSERT_TRUE(r.ok());
  EXPECT_LT(answered, 300ms);  // it waited for the job (~800 ms) before
  EXPECT_EQ(r->state(), v1::JOB_STATE_RUNNING);
  EXPECT_EQ(WaitFinal(*svc, id).state(), v1::JOB_STATE_CANCELLED);
  // A shutdown's stop: the runner keeps its checkpoint.
  const std::string other = *svc->Submit(Tiny());
  while (svc->Get(other)->state() != v1::JOB_STATE_RUNNING) std::this_thread::sleep_for(2ms);
  svc->Shutdown();
  std::lock_guard lock(mu);
  EXPECT_EQ(seen, (std::vector<bool>{false, true}));
}

// One progress estimate (src/triaxial/progress.h): a running job at a known state has the
// same progress and ETA in GetJob / ListJobs (the daemon, folding its stored samples) as in
// the CLI's watch tracker fed the same samples; and the numbers are the whole test's
// (compaction its first 20 %, shear the rest; the ETA at shear's own rate once shearing).
// (The daemon used to report 0 during compaction and the whole job's wall time at shear's
// rate as the ETA.)
TEST_F(JobServiceTest, ListShowAndWatchAgreeOnProgressAndEta) {
  auto sample = [](int64_t seq, v1::Phase phase, double wall, double p, double u, double eps) {
    v1::Sample s;
    s.set_seq(seq);
    s.set_phase(phase);
    s.set_wall_time_s(wall);
    s.set_p_pa(p);
    s.set_unbalanced(u);
    s.set_eps_ax(eps);
    return s;
  };
  // P_c 100 kPa, u_F to 1e-2, stop strain 0.8 (Tiny() + these).
  const std::vector<v1::Sample> compaction = {
      sample(0, v1::PHASE_COMPACTION, 0, 0, 0, 0),
      sample(1, v1::PHASE_COMPACTION, 2, 50e3, 5, 0),      // 0.25: half of P_c
      sample(2, v1::PHASE_COMPACTION, 4, 100e3, 1, 0),     // 0.5: P_c, u_F at its largest (1)
      sample(3, v1::PHASE_COMPACTION, 8, 100e3, 0.1, 0)};  // 0.75: u_F halfway on a log scale
  std::vector<v1::Sample> both = compaction;
  both.push_back(sample(4, v1::PHASE_COMPACTION, 10, 100e3, 0.005, 0));  // done at 10 s
  both.push_back(sample(5, v1::PHASE_SHEAR, 12, 100e3, 0.01, 0.1));
  both.push_back(sample(6, v1::PHASE_SHEAR, 20, 100e3, 0.01, 0.2));  // 0.25 in 10 s of shear
  struct Want {
    double progress, eta_s;
  };
  for (const auto& [samples, want] :
       {std::pair{compaction, Want{0.2 * 0.75, 8.0 * (1 - 0.15) / 0.15}},
        std::pair{both, Want{0.2 + 0.8 * 0.25, 30.0}}}) {
    RunnerFns r = testutil::FakeRunner();
    const std::vector<v1::Sample> emit = samples;
    r.run = [emit](const v1::JobSpec&, const protocol::RunCallbacks& cb, std::stop_token stop) {
      for (const v1::Sample& s : emit) cb.on_sample(s);
      while (!stop.stop_requested()) std::this_thread::sleep_for(2ms);  // RUNNING, held there
      protocol::JobOutcome o;
      o.state = v1::JOB_STATE_CANCELLED;
      return o;
    };
    auto svc = Make(r, 1);
    v1::JobSpec spec = Tiny();
    spec.set_confining_pressure_pa(100e3);
    spec.mutable_compaction()->set_unbalanced_max(1e-2);
    spec.mutable_shear()->set_stop_strain(0.8);
    const std::string id = *svc->Submit(spec);
    const auto end = std::chrono::steady_clock::now() + 10s;
    while (svc->Get(id)->num_samples() < static_cast<int64_t>(emit.size()) &&
           std::chrono::steady_clock::now() < end)
      std::this_thread::sleep_for(2ms);
    const v1::Job shown = *svc->Get(id);
    ASSERT_EQ(shown.state(), v1::JOB_STATE_RUNNING);
    ASSERT_EQ(shown.num_samples(), static_cast<int64_t>(emit.size()));
    client::ProgressTracker watch(shown.spec());  // what `triax watch ID` computes
    auto stored = svc->GetSamples([&] {
      v1::GetSamplesRequest q;
      q.set_id(id);
      return q;
    }());
    ASSERT_TRUE(stored.ok());
    for (const v1::Sample& s : stored->samples()) watch.Add(s);
    EXPECT_DOUBLE_EQ(shown.progress(), want.progress);
    EXPECT_NEAR(shown.eta_s(), want.eta_s, 1e-9);
    EXPECT_DOUBLE_EQ(watch.progress(), shown.progress());
    EXPECT_DOUBLE_EQ(watch.eta_s(), shown.eta_s());
    v1::ListJobsRequest running;
    running.set_state(v1::JOB_STATE_RUNNING);
    auto listed = svc->List(running);
    ASSERT_TRUE(listed.ok());
    ASSERT_EQ(listed->jobs_size(), 1);
    EXPECT_DOUBLE_EQ(listed->jobs(0).progress(), shown.progress());
    EXPECT_DOUBLE_EQ(listed->jobs(0).eta_s(), shown.eta_s());
    ASSERT_TRUE(svc->Cancel(id, 2000).ok());
    // Cancelled: the progress where it stopped, no ETA.
    const v1::Job ended = *svc->Get(id);
    EXPECT_EQ(ended.state(), v1::JOB_STATE_CANCELLED);
    EXPECT_DOUBLE_EQ(ended.progress(), want.progress);
    EXPECT_EQ(ended.eta_s(), -1);
    if (emit.size() != both.size()) continue;
    // A campaign of two such jobs (one worker): the running one counts its whole-test
    // progress, 0.2 + 0.8 x 0.25, the queued one 0.
    v1::SubmitCampaignRequest camp;
    camp.set_name("progress");
    *camp.mutable_base() = spec;
    camp.mutable_base()->clear_seed();
    auto* axis = camp.add_axes();
    axis->set_field("seed");
    axis->add_values(1);
    axis->add_values(2);
    auto c = svc->SubmitCampaign(camp);
    ASSERT_TRUE(c.ok()) << c.status().ToString();
    const std::string first = c->job_ids(0);
    while (svc->Get(first)->num_samples() < static_cast<int64_t>(emit.size()) &&
           std::chrono::steady_clock::now() < end + 10s)
      std::this_thread::sleep_for(2ms);
    auto loaded = svc->GetCampaign(c->id());
    ASSERT_TRUE(loaded.ok());
    EXPECT_EQ(loaded->running(), 1);
    EXPECT_NEAR(loaded->progress(), 0.5 * (0.2 + 0.8 * 0.25), 1e-12);
    ASSERT_TRUE(svc->CancelCampaign(c->id(), 2000).ok());
  }
}

TEST_F(JobServiceTest, LateSlowAndManyWatchersGetTheSameSequence) {
  testutil::FakeRunnerOptions fo;
  fo.samples = 300;
  fo.period = 200us;
  auto svc = Make(testutil::FakeRunner(fo));
  auto id = *svc->Submit(Tiny());
  v1::WatchJobRequest req;
  req.set_id(id);
  std::vector<std::thread> threads;
  std::vector<std::vector<int64_t>> got(12);
  std::vector<v1::JobState> states(12);
  for (int w = 0; w < 12; ++w) {
    threads.emplace_back([&, w] {
      if (w >= 8) std::this_thread::sleep_for(std::chrono::milliseconds(20 * (w - 7)));  // late
      auto c = svc->Watch(req, [] {});
      ASSERT_TRUE(c.ok());
      // Watchers 4..7 are slow: their 256-sample queue overflows and they resync.
      got[w] = Drain(**c, &states[w], w >= 4 && w < 8 ? 300us : 0us);
    });
  }
  for (auto& t : threads) t.join();
  for (int w = 0; w < 12; ++w) {
    SCOPED_TRACE(w);
    ExpectContinuous(got[w], 300);
    EXPECT_EQ(states[w], v1::JOB_STATE_COMPLETED);
  }
  // A watcher after the end gets the whole history and the final state.
  auto c = svc->Watch(req, [] {});
  v1::JobState st{};
  ExpectContinuous(Drain(**c, &st), 300);
  EXPECT_EQ(st, v1::JOB_STATE_COMPLETED);
  // from_seq skips the start.
  req.set_from_seq(290);
  auto d = svc->Watch(req, [] {});
  auto tail = Drain(**d, &st);
  ASSERT_EQ(tail.size(), 10u);
  EXPECT_EQ(tail.front(), 290);
  EXPECT_EQ(svc->hub()->NumSubscribers(), 0u);
}

TEST_F(JobServiceTest, CrashAtEveryWriteThenRestartLosesNothing) {
  // Count the writes of a clean run of two jobs, then crash at each of them in turn.
  testutil::FakeRunnerOptions fo;
  fo.samples = 24;
  fo.checkpoint_every = 7;
  int64_t total_writes;
  {
    testutil::CrashingStore counting(store_.get(), 1 << 30);
    auto svc = Make(testutil::FakeRunner(fo), 1, &counting);
    auto a = *svc->Submit(Tiny(1));
    auto b = *svc->Submit(Tiny(2));
    WaitFinal(*svc, a);
    WaitFinal(*svc, b);
    svc->Shutdown();
    total_writes = counting.writes();
  }
  ASSERT_GT(total_writes, 8);
  for (int64_t crash_at = 0; crash_at < total_writes; ++crash_at) {
    SCOPED_TRACE("crash at write " + std::to_string(crash_at));
    const std::string path = path_ + "." + std::to_string(crash_at);
    std::filesystem::remove(path);
    std::vector<std::string> acked;
    {
      auto db = SqliteStore::Open(path);
      testutil::CrashingStore crashing(db->get(), crash_at);
      auto svc = Make(testutil::FakeRunner(fo), 1, &crashing);
      for (uint64_t seed : {1, 2}) {
        auto id = svc->Submit(Tiny(seed));
        if (id.ok()) acked.push_back(*id);
      }
      // Let it run into the crash, then "kill" it.
      const auto end = std::chrono::steady_clock::now() + 5s;
      while (!crashing.crashed() && std::chrono::steady_clock::now() < end)
        std::this_thread::sleep_for(1ms);
      std::this_thread::sleep_for(5ms);
      svc->Shutdown();
    }
    auto db = SqliteStore::Open(path);
    ASSERT_TRUE(db.ok());
    auto svc = Make(testutil::FakeRunner(fo), 1, db->get());
    for (const std::string& id : acked) {
      v1::Job j = WaitFinal(*svc, id);
      EXPECT_EQ(j.state(), v1::JOB_STATE_COMPLETED);
      auto s = (*db)->GetSamples(id, 0, 1000);
      ASSERT_EQ(s->size(), 24u);
      for (int i = 0; i < 24; ++i) {
        ASSERT_EQ((*s)[i].seq(), i);
        ASSERT_EQ((*s)[i].q_pa(), testutil::FakeSample(j.spec().seed(), i, 24).q_pa());
      }
    }
    svc->Shutdown();
    svc.reset();
    db->reset();
    std::filesystem::remove(path);
    std::filesystem::remove(path + "-wal");
    std::filesystem::remove(path + "-shm");
  }
}

TEST_F(JobServiceTest, AFullDiskDropsNoJobAndEverythingGoesOnOnceItHasRoom) {
  testutil::FakeRunnerOptions fo;
  fo.samples = 30;
  fo.period = std::chrono::microseconds(2000);
  fo.checkpoint_every = 7;
  testutil::CrashingStore disk(store_.get(), 1 << 30);
  ServiceOptions o;
  o.worker.workers = 2;
  o.worker.sample_batch = 4;
  o.worker.flush_interval_s = 0.01;
  o.worker.checkpoint_interval_s = 0;
  o.worker.disk_retry_s = 0.02;
  JobService svc(&disk, testutil::FakeRunner(fo), o);
  ASSERT_TRUE(svc.Start().ok());
  std::vector<std::string> ids;
  for (uint64_t seed = 1; seed <= 5; ++seed) ids.push_back(*svc.Submit(Tiny(seed)));
  std::this_thread::sleep_for(20ms);  // two of them running, with samples stored
  disk.SetDiskFull(true);
  auto refused = svc.Submit(Tiny(9));
  EXPECT_EQ(refused.status().code(), StatusCode::kResourceExhausted);
  // A cancel of a queued job cannot be stored either: the job stays queued, not dropped.
  EXPECT_EQ(svc.Cancel(ids[4]).status().code(), StatusCode::kResourceExhausted);
  std::this_thread::sleep_for(300ms);  // well past the runs' length: every write is refused
  int unfinished = 0;
  for (const auto& id : ids) unfinished += IsFinal(svc.Get(id)->state()) ? 0 : 1;
  EXPECT_EQ(unfinished, 5);
  const v1::ServerInfo info = svc.Info();
  EXPECT_EQ(info.queued() + info.running(), 5) << "a job was dropped from the queue";
  disk.SetDiskFull(false);
  for (const auto& id : ids) {
    v1::Job j = WaitFinal(svc, id);
    EXPECT_EQ(j.state(), v1::JOB_STATE_COMPLETED) << id << ": " << j.error();
    auto samples = store_->GetSamples(id, 0, 1000);
    ASSERT_EQ(samples->size(), 30u) << id;
    for (int i = 0; i < 30; ++i) ASSERT_EQ((*samples)[i].seq(), i);
  }
  EXPECT_TRUE(svc.Submit(Tiny(10)).ok());
  svc.Shutdown();
}

TEST_F(JobServiceTest, ANameTooLongIsReportedOnce) {
  auto svc = Make(testutil::FakeRunner());
  v1::JobSpec s = Tiny();
  s.set_name(std::string(201, 'n'));
  auto r = svc->Submit(s);
  ASSERT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  const std::string m = r.status().message();
  EXPECT_EQ(m.find("name:"), m.rfind("name:")) << m;
  EXPECT_NE(m.find("name: 201 characters"), std::string::npos) << m;
}

TEST_F(JobServiceTest, ShutdownThenRestartResumesFromCheckpoint) {
  testutil::FakeRunnerOptions fo;
  fo.samples = 400;
  fo.period = 1ms;
  fo.checkpoint_every = 50;
  std::string id;
  {
    auto svc = Make(testutil::FakeRunner(fo));
    id = *svc->Submit(Tiny());
    while (svc->Get(id)->num_samples() < 120) std::this_thread::sleep_for(2ms);
    svc->Shutdown();
    EXPECT_EQ(svc->Submit(Tiny()).status().code(), StatusCode::kUnavailable);
  }
  auto rec = store_->GetJob(id);
  EXPECT_EQ(rec->state, v1::JOB_STATE_RUNNING);
  EXPECT_TRUE(store_->LoadCheckpoint(id)->has_value());
  auto svc = Make(testutil::FakeRunner(fo));
  v1::Job j = WaitFinal(*svc, id);
  EXPECT_EQ(j.state(), v1::JOB_STATE_COMPLETED);
  EXPECT_EQ(store_->GetJob(id)->attempts, 2);
  auto s = store_->GetSamples(id, 0, 1000);
  ASSERT_EQ(s->size(), 400u);
  for (int i = 0; i < 400; ++i) ASSERT_EQ((*s)[i].seq(), i);
}

// Issue 30 item 8: a checkpoint carries the spec it runs. Another job's checkpoint in this
// job's row, with a binding that holds (the store made it: as if the key were known), ran
// the other job's spec: COMPLETED with the other seed's values. The checkpoint's own spec
// is checked against the job's: the job restarts and runs its own.
TEST_F(JobServiceTest, AnotherJobsCheckpointInTheRowIsNotResumed) {
  testutil::FakeRunnerOptions fo;
  fo.samples = 40;
  std::string a_id, b_id;
  {
    auto svc = Make(testutil::FakeRunner(fo), 0);  // no worker: both stay queued
    a_id = *svc->Submit(Tiny(1));
    b_id = *svc->Submit(Tiny(2));
    svc->Shutdown();
  }
  const v1::JobSpec a_spec = store_->GetJob(a_id)->spec;
  std::vector<v1::Sample> first;
  for (int i = 0; i < 10; ++i) first.push_back(testutil::FakeSample(2, i, fo.samples));
  ASSERT_TRUE(store_->SaveCheckpoint(b_id, first, {"10|" + a_spec.SerializeAsString(), 10}).ok());
  ASSERT_TRUE(store_->LoadCheckpoint(b_id)->has_value());  // the store takes it as b's
  auto svc = Make(testutil::FakeRunner(fo));
  v1::Job b = WaitFinal(*svc, b_id);
  EXPECT_EQ(b.state(), v1::JOB_STATE_COMPLETED);
  auto s = store_->GetSamples(b_id, 0, 1000);
  ASSERT_EQ(s->size(), 40u);
  for (int i = 0; i < 40; ++i)  // the fake's q is 1000 seq + seed
    ASSERT_EQ((*s)[i].q_pa(), 1000.0 * i + 2) << "sample " << i << " is not job b's own (seed 2)";
}

TEST_F(JobServiceTest, ListPagingAndBadArguments) {
  testutil::FakeRunnerOptions fo;
  fo.samples = 1;
  auto svc = Make(testutil::FakeRunner(fo));
  for (int i = 0; i < 5; ++i) ASSERT_TRUE(svc->Submit(Tiny()).ok());
  v1::ListJobsRequest req;
  req.set_page_size(2);
  std::vector<std::string> ids;
  do {
    auto r = svc->List(req);
    ASSERT_TRUE(r.ok());
    for (auto& j : r->jobs()) ids.push_back(j.id());
    req.set_page_token(r->next_page_token());
  } while (!req.page_token().empty());
  EXPECT_EQ(ids.size(), 5u);
  req.set_page_size(5000);
  EXPECT_EQ(svc->List(req).status().code(), StatusCode::kInvalidArgument);
  req.set_page_size(1);
  req.set_page_token("garbage");
  EXPECT_EQ(svc->List(req).status().code(), StatusCode::kInvalidArgument);
}

}  // namespace
}  // namespace triax::server

namespace triax::server {
namespace {

// The campaign ETA comes from its own jobs' pace, not from the time since its first start:
// two jobs of 100 s each done, two left, none running -> 200 s, however long the campaign
// waited in the queue (by the old rule, elapsed x (1 - p) / p: 1,000 s here).
TEST(CampaignEtaTest, FromTheSecondsItsJobsRanNotFromItsAge) {
  const std::string path = ::testing::TempDir() + "/campaign_eta_test.db";
  std::filesystem::remove(path);
  auto opened = SqliteStore::Open(path);
  ASSERT_TRUE(opened.ok());
  Store* store = opened->get();
  CampaignRecord c;
  c.id = "c-eta";
  c.name = "eta";
  c.description = "1 axis";
  c.created_unix_ms = 1;
  std::vector<JobRecord> jobs(4);
  for (int k = 0; k < 4; ++k) {
    jobs[k].id = "j" + std::to_string(k);
    jobs[k].spec.set_campaign_id("c-eta");
    jobs[k].spec.set_num_clumps(10);
  }
  ASSERT_TRUE(store->CreateCampaign(&c, &jobs).ok());
  for (const char* id : {"j0", "j1"}) {
    ASSERT_TRUE(store->MarkRunning(id, 400'000).ok());
    FinalState fin;
    fin.state = v1::JOB_STATE_COMPLETED;
    fin.result = v1::JobResult();
    fin.finished_unix_ms = 500'000;  // 100 s each
    ASSERT_TRUE(store->FinishJob(id, {}, fin).ok());
  }
  auto camp = LoadCampaign(store, "c-eta", /*now_unix_ms=*/1'400'000);
  ASSERT_TRUE(camp.ok()) << camp.status().ToString();
  EXPECT_DOUBLE_EQ(camp->progress(), 0.5);
  EXPECT_NEAR(camp->eta_s(), 200.0, 1e-9);
  // Nothing run yet: unknown.
  CampaignRecord c2 = c;
  c2.id = "c-new";
  std::vector<JobRecord> jobs2(1);
  jobs2[0].id = "k0";
  jobs2[0].spec.set_campaign_id("c-new");
  ASSERT_TRUE(store->CreateCampaign(&c2, &jobs2).ok());
  camp = LoadCampaign(store, "c-new", 1'400'000);
  ASSERT_TRUE(camp.ok());
  EXPECT_EQ(camp->eta_s(), -1);
}

class CampaignServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = ::testing::TempDir() + "/campaign_test_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".db";
    std::filesystem::remove(path_);
    auto s = SqliteStore::Open(path_);
    ASSERT_TRUE(s.ok());
    store_ = std::move(*s);
    Restart();
  }
  void Restart(testutil::FakeRunnerOptions r = {}) {
    svc_.reset();
    ServiceOptions o;
    o.worker.workers = 1;
    o.worker.checkpoint_interval_s = 0;
    svc_ = std::make_unique<JobService>(store_.get(), testutil::FakeRunner(r), o);
    ASSERT_TRUE(svc_->Start().ok());
  }
  static v1::SubmitCampaignRequest PressureSweep(int n) {
    v1::SubmitCampaignRequest req;
    req.set_name("sweep");
    req.mutable_base()->set_num_clumps(20);
    auto* a = req.add_axes();
    a->set_field("confining_pressure_pa");
    for (int i = 0; i < n; ++i) a->add_values(1e3 * (i + 1));
    return req;
  }
  v1::Campaign WaitCampaignEnded(const std::string& id) {
    v1::Campaign c;
    for (int i = 0; i < 3000; ++i) {
      auto r = svc_->GetCampaign(id);
      EXPECT_TRUE(r.ok());
      c = *r;
      if (CampaignEnded(c)) break;
      std::this_thread::sleep_for(10ms);
    }
    return c;
  }
  std::string path_;
  std::unique_ptr<SqliteStore> store_;
  std::unique_ptr<JobService> svc_;
};

TEST_F(CampaignServiceTest, AxesExpandToJobsCarryingTheCampaignId) {
  v1::SubmitCampaignRequest req;
  req.set_name("sweep");
  req.mutable_base()->set_num_clumps(20);
  auto* a = req.add_axes();
  a->set_field("confining_pressure_pa");
  a->add_values(1e3);
  a->add_values(2e3);
  auto* b = req.add_axes();
  b->set_field("compaction.friction_deg");
  b->add_values(0.01);
  b->add_values(27);
  auto r = svc_->SubmitCampaign(req);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(r->job_ids_size(), 4);
  JobFilter f;
  f.campaign_id = r->id();
  auto jobs = store_->ListJobs(f);
  ASSERT_TRUE(jobs.ok());
  ASSERT_EQ(jobs->size(), 4u);
  EXPECT_EQ((*jobs)[1].spec.compaction().friction_deg(), 27);
  EXPECT_EQ((*jobs)[2].spec.confining_pressure_pa(), 2e3);
  EXPECT_EQ((*jobs)[3].spec.name(), "sweep #3");
  // A lone job may still not claim a campaign id.
  v1::JobSpec lone;
  lone.set_num_clumps(20);
  lone.set_campaign_id(r->id());
  EXPECT_EQ(svc_->Submit(lone).status().code(), StatusCode::kInvalidArgument);
}

TEST_F(CampaignServiceTest, CampaignJobsTakeTheDaemonsThreadsPerJob) {
  // ExpandCampaign fills numerics.threads = 1 by default; the daemon's --threads-per-job
  // must win for jobs whose spec leaves it unset, as for a single Submit.
  svc_.reset();
  ServiceOptions o;
  o.worker.workers = 1;
  o.worker.checkpoint_interval_s = 0;
  o.threads_per_job = 2;
  svc_ = std::make_unique<JobService>(store_.get(), testutil::FakeRunner({}), o);
  ASSERT_TRUE(svc_->Start().ok());
  auto r = svc_->SubmitCampaign(PressureSweep(2));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  JobFilter f;
  f.campaign_id = r->id();
  auto jobs = store_->ListJobs(f);
  ASSERT_TRUE(jobs.ok());
  ASSERT_EQ(jobs->size(), 2u);
  for (const auto& j : *jobs) EXPECT_EQ(j.spec.numerics().threads(), 2);
  // A base that sets threads keeps them (within the limit).
  v1::SubmitCampaignRequest one = PressureSweep(1);
  one.mutable_base()->mutable_numerics()->set_threads(1);
  auto r1 = svc_->SubmitCampaign(one);
  ASSERT_TRUE(r1.ok());
  f.campaign_id = r1->id();
  EXPECT_EQ(store_->ListJobs(f)->front().spec.numerics().threads(), 1);
}

TEST_F(CampaignServiceTest, BadCampaignStoresNothingAndPresetsExpand) {
  v1::SubmitCampaignRequest bad;
  auto* a = bad.add_axes();
  a->set_field("confining_pressure_pa");
  a->add_values(1e3);
  a->add_values(-1);
  auto r = svc_->SubmitCampaign(bad);
  ASSERT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("axes[0].values[1]"), std::string::npos)
      << r.status().message();
  bad.clear_axes();
  bad.add_axes()->set_field("colour");
  EXPECT_EQ(svc_->SubmitCampaign(bad).status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(store_->ListJobs({})->size(), 0u);
  v1::SubmitCampaignRequest preset;
  preset.set_preset("s2");
  preset.set_scale(0.02);  // N 200 (the floor), 7 x 3 jobs
  auto p = svc_->SubmitCampaign(preset);
  ASSERT_TRUE(p.ok()) << p.status().ToString();
  EXPECT_EQ(p->job_ids_size(), 21);
  EXPECT_NE(p->description().find("N = 200"), std::string::npos) << p->description();
  preset.set_preset("s9");
  EXPECT_EQ(svc_->SubmitCampaign(preset).status().code(), StatusCode::kInvalidArgument);
}

TEST_F(CampaignServiceTest, RequestsOutsideTheDocumentedRangesAreRefusedNamingTheField) {
  auto refused = [&](const v1::SubmitCampaignRequest& req, const std::string& field) {
    auto r = svc_->SubmitCampaign(req);
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << field;
    EXPECT_EQ(r.status().message().rfind(field, 0), 0u) << r.status().message();
  };
  v1::SubmitCampaignRequest preset;
  preset.set_preset("s1");
  for (double scale : {0.0, -0.5, 1.5, std::nan("")}) {
    preset.set_scale(scale);
    refused(preset, "scale:");
  }
  v1::SubmitCampaignRequest sweep = PressureSweep(2);
  sweep.set_mode(static_cast<v1::SweepMode>(99));
  refused(sweep, "mode: 99");
  sweep = PressureSweep(2);
  sweep.mutable_base()->set_campaign_id("c-1");
  refused(sweep, "base.campaign_id:");
  sweep = PressureSweep(2);
  *sweep.add_axes() = sweep.axes(0);  // the same axis twice
  refused(sweep, "axes[1].field: confining_pressure_pa is already axes[0]");
  sweep = PressureSweep(2);
  sweep.mutable_axes(0)->add_values(1e3);  // a value twice
  refused(sweep, "axes[0].values[2]");
  sweep = PressureSweep(1);
  auto* seed = sweep.add_axes();
  seed->set_field("seed");
  seed->add_values(1e30);
  refused(sweep, "seed: 1e+30 is not a whole number");
  // With a preset, a repeated override axis is refused too (it would silently replace).
  v1::SubmitCampaignRequest twice;
  twice.set_preset("s2");
  twice.set_scale(0.02);
  for (int i = 0; i < 2; ++i) {
    auto* a = twice.add_axes();
    a->set_field("compaction.friction_deg");
    a->add_values(1.0 + i);
  }
  refused(twice, "axes[1].field");
  EXPECT_EQ(store_->ListJobs({})->size(), 0u);
  EXPECT_EQ(store_->ListCampaigns(0, 10)->size(), 0u);
}

TEST_F(CampaignServiceTest, ALegalLongNameGivesLegalJobNames) {
  v1::SubmitCampaignRequest req = PressureSweep(12);
  req.set_name(std::string(198, 'n') + "\xc3\xa9");  // 200 bytes, ending in a 2-byte character
  auto r = svc_->SubmitCampaign(req);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  JobFilter f;
  f.campaign_id = r->id();
  auto jobs = store_->ListJobs(f);
  ASSERT_EQ(jobs->size(), 12u);
  EXPECT_EQ((*jobs)[11].spec.name(), std::string(196, 'n') + " #11");
  for (const auto& j : *jobs) EXPECT_LE(j.spec.name().size(), 200u);
  EXPECT_EQ((*jobs)[0].spec.name(), std::string(197, 'n') + " #0");  // cut before the 'é'
}

// A slow reader (the browser's campaign page under load): it reads the first event, then
// nothing until the whole campaign has ended. Every job's end still reaches it, once; the
// cursor used to end at the first event whose campaign had ended and drop the other jobs'
// pending changes (the page then drew 2 of 3 CSL points).
TEST_F(CampaignServiceTest, ASlowWatcherStillGetsEveryJobsEnd) {
  auto r = svc_->SubmitCampaign(PressureSweep(3));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  v1::WatchCampaignRequest w;
  w.set_id(r->id());
  auto cur = svc_->WatchCampaign(w, [] {});
  ASSERT_TRUE(cur.ok());
  v1::CampaignEvent first;
  ASSERT_EQ(*(*cur)->Next(&first), CampaignCursor::Kind::kEvent);
  EXPECT_EQ(WaitCampaignEnded(r->id()).completed(), 3);
  std::map<std::string, int> ends;  // job -> COMPLETED events
  for (int i = 0; i < 100; ++i) {
    v1::CampaignEvent ev;
    auto k = (*cur)->Next(&ev);
    ASSERT_TRUE(k.ok());
    if (*k == CampaignCursor::Kind::kEnd) break;
    ASSERT_EQ(*k, CampaignCursor::Kind::kEvent);
    EXPECT_EQ(ev.campaign().state(), v1::CAMPAIGN_STATE_DONE);
    if (ev.has_job() && ev.job().state() == v1::JOB_STATE_COMPLETED) ++ends[ev.job().id()];
  }
  EXPECT_EQ(ends.size(), 3u);
  for (const auto& [id, n] : ends) EXPECT_EQ(n, 1) << id;
}

TEST_F(CampaignServiceTest, StoredCampaignCountsProgressAndWatchEvents) {
  auto r = svc_->SubmitCampaign(PressureSweep(3));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  // Watch from the start: the campaign first, then job state changes, ending at the last one.
  std::atomic<int> notified{0};
  auto cur = svc_->WatchCampaign(
      [&] {
        v1::WatchCampaignRequest w;
        w.set_id(r->id());
        return w;
      }(),
      [&] { notified.fetch_add(1); });
  ASSERT_TRUE(cur.ok()) << cur.status().ToString();
  std::vector<v1::CampaignEvent> events;
  const auto end = std::chrono::steady_clock::now() + 30s;
  while (std::chrono::steady_clock::now() < end) {
    v1::CampaignEvent ev;
    auto k = (*cur)->Next(&ev);
    ASSERT_TRUE(k.ok());
    if (*k == CampaignCursor::Kind::kEnd) break;
    if (*k == CampaignCursor::Kind::kWait) {
      std::this_thread::sleep_for(1ms);
      continue;
    }
    events.push_back(ev);
  }
  ASSERT_GE(events.size(), 4u);  // the campaign, then at least each job's COMPLETED
  EXPECT_FALSE(events.front().has_job());
  EXPECT_EQ(events.front().campaign().total(), 3);
  std::set<std::string> completed;
  int last_done = 0;
  for (const auto& ev : events) {
    EXPECT_GE(ev.campaign().completed(), last_done);  // never goes back
    last_done = ev.campaign().completed();
    if (ev.has_job()) {
      EXPECT_EQ(ev.job().spec().campaign_id(), r->id());
      if (ev.job().state() == v1::JOB_STATE_COMPLETED) completed.insert(ev.job().id());
    }
  }
  EXPECT_EQ(completed.size(), 3u);
  EXPECT_GT(notified.load(), 0);
  const v1::Campaign& last = events.back().campaign();
  EXPECT_EQ(last.completed(), 3);
  EXPECT_EQ(last.state(), v1::CAMPAIGN_STATE_DONE);
  EXPECT_DOUBLE_EQ(last.progress(), 1.0);
  EXPECT_EQ(last.eta_s(), 0);
  EXPECT_GT(last.finished_unix_ms(), 0);
  EXPECT_GE(last.finished_unix_ms(), last.started_unix_ms());
  // A job of another campaign or a lone job does not show up; unknown ids are NOT_FOUND.
  v1::WatchCampaignRequest bad;
  bad.set_id("c-nope");
  EXPECT_EQ(svc_->WatchCampaign(bad, [] {}).status().code(), StatusCode::kNotFound);
  EXPECT_EQ(svc_->GetCampaign("c-nope").status().code(), StatusCode::kNotFound);
  EXPECT_EQ(svc_->GetCampaign("").status().code(), StatusCode::kInvalidArgument);
  v1::ListCampaignsRequest lr;
  auto list = svc_->ListCampaigns(lr);
  ASSERT_TRUE(list.ok());
  ASSERT_EQ(list->campaigns_size(), 1);
  EXPECT_EQ(list->campaigns(0).id(), r->id());
  EXPECT_EQ(list->campaigns(0).request().name(), "sweep");
  lr.set_page_size(-1);
  EXPECT_EQ(svc_->ListCampaigns(lr).status().code(), StatusCode::kInvalidArgument);
  lr.set_page_size(0);
  lr.set_page_token("x");
  EXPECT_EQ(svc_->ListCampaigns(lr).status().code(), StatusCode::kInvalidArgument);
}

TEST_F(CampaignServiceTest, CancelStopsTheRunningJobAndCancelsTheQueuedOnes) {
  testutil::FakeRunnerOptions slow;
  slow.samples = 400;
  slow.period = 10ms;  // 4 s per job: still running when cancelled
  Restart(slow);
  auto r = svc_->SubmitCampaign(PressureSweep(4));
  ASSERT_TRUE(r.ok());
  for (int i = 0; i < 500 && svc_->GetCampaign(r->id())->running() == 0; ++i)
    std::this_thread::sleep_for(5ms);
  ASSERT_EQ(svc_->GetCampaign(r->id())->running(), 1);
  auto c = svc_->CancelCampaign(r->id(), 2000);  // waiting for the end (the rpc does not)
  ASSERT_TRUE(c.ok()) << c.status().ToString();
  EXPECT_EQ(c->state(), v1::CAMPAIGN_STATE_CANCELLED);
  EXPECT_EQ(c->cancelled(), 4) << c->DebugString();
  EXPECT_EQ(c->running() + c->queued(), 0);
  EXPECT_EQ(svc_->CancelCampaign(r->id()).status().code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(svc_->CancelCampaign("c-nope").status().code(), StatusCode::kNotFound);
  // Other work goes on.
  Restart();
  auto other = svc_->SubmitCampaign(PressureSweep(1));
  ASSERT_TRUE(other.ok());
  EXPECT_EQ(WaitCampaignEnded(other->id()).completed(), 1);
}

TEST_F(CampaignServiceTest, ACancelInterruptedByARestartIsFinishedOnStart) {
  testutil::FakeRunnerOptions slow;
  slow.samples = 400;
  slow.period = 10ms;
  Restart(slow);
  auto r = svc_->SubmitCampaign(PressureSweep(3));
  ASSERT_TRUE(r.ok());
  for (int i = 0; i < 500 && svc_->GetCampaign(r->id())->running() == 0; ++i)
    std::this_thread::sleep_for(5ms);
  svc_->Shutdown();  // one job left RUNNING, two QUEUED
  // The daemon died after storing the cancel flag, before cancelling any job.
  ASSERT_TRUE(store_->MarkCampaignCancelled(r->id()).ok());
  Restart();
  auto c = svc_->GetCampaign(r->id());
  ASSERT_TRUE(c.ok());
  EXPECT_EQ(c->cancelled(), 3) << c->DebugString();
  EXPECT_EQ(c->state(), v1::CAMPAIGN_STATE_CANCELLED);
  EXPECT_EQ(svc_->Info().queued(), 0);
}

TEST_F(CampaignServiceTest, ACampaignSurvivesARestartWithoutLosingOrDuplicatingJobs) {
  testutil::FakeRunnerOptions slow;
  slow.samples = 60;
  slow.period = 5ms;
  Restart(slow);
  auto r = svc_->SubmitCampaign(PressureSweep(4));
  ASSERT_TRUE(r.ok());
  for (int i = 0; i < 1000 && svc_->GetCampaign(r->id())->completed() == 0; ++i)
    std::this_thread::sleep_for(5ms);
  Restart(slow);  // stop mid-campaign, start again on the same store
  const v1::Campaign c = WaitCampaignEnded(r->id());
  EXPECT_EQ(c.total(), 4);
  EXPECT_EQ(c.completed(), 4) << c.DebugString();
  JobFilter f;
  f.campaign_id = r->id();
  auto jobs = store_->ListJobs(f);
  ASSERT_TRUE(jobs.ok());
  ASSERT_EQ(jobs->size(), 4u);
  for (const JobRecord& j : *jobs) EXPECT_EQ(j.num_samples, 60) << j.id;
}

TEST_F(CampaignServiceTest, PresetOverridesReplaceBaseFieldsAndAxes) {
  v1::SubmitCampaignRequest req;
  req.set_preset("stability");
  req.mutable_base()->set_seed(7);
  auto* a = req.add_axes();
  a->set_field("servo_gain");
  a->add_values(0.5);
  auto* b = req.add_axes();
  b->set_field("seed");  // not an axis of the preset: added
  b->add_values(1);
  b->add_values(2);
  auto r = svc_->SubmitCampaign(req);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  EXPECT_EQ(r->job_ids_size(), 5 * 5 * 1 * 2);  // dt factors x e_n x one gain x two seeds
  // What runs, then what the preset was.
  EXPECT_EQ(r->description().rfind("preset stability changed: base {seed: 7}; ", 0), 0u)
      << r->description();
  EXPECT_NE(r->description().find("servo_gain = 0.5 (axis overridden); seed = 1, 2 (axis "
                                  "overridden), 50 jobs (the preset as defined: stability: "),
            std::string::npos)
      << r->description();
  auto j = svc_->Get(r->job_ids(0));
  ASSERT_TRUE(j.ok());
  EXPECT_EQ(j->spec().num_clumps(), 200);  // the preset's base kept
  EXPECT_EQ(j->spec().compaction().servo_gain(), 0.5);
  auto stored = store_->GetCampaign(r->id());
  ASSERT_TRUE(stored.ok());
  EXPECT_EQ(stored->request.base().seed(), 7u);  // the request as submitted
  EXPECT_EQ(stored->num_jobs, 50);
}

}  // namespace
}  // namespace triax::server

namespace triax::server {
namespace {

// The archive `triax campaign export` writes, built here from the service as the client does
// from the rpcs: the campaign, its jobs in order, the samples of ended jobs.
v1::CampaignArchive ArchiveOf(JobService& svc, const std::string& campaign_id) {
  v1::CampaignArchive a;
  a.set_format_version(kCampaignArchiveVersion);
  *a.mutable_campaign() = *svc.GetCampaign(campaign_id);
  v1::ListJobsRequest lr;
  lr.set_campaign_id(campaign_id);
  lr.set_page_size(1000);
  auto listed = svc.List(lr);
  EXPECT_TRUE(listed.ok());
  for (const v1::Job& j : listed->jobs()) {
    v1::ArchivedJob* aj = a.add_jobs();
    *aj->mutable_job() = j;
    v1::GetSamplesRequest sr;
    sr.set_id(j.id());
    sr.set_limit(100000);
    *aj->mutable_samples() = svc.GetSamples(sr)->samples();
  }
  return a;
}

TEST_F(CampaignServiceTest, AnExportedCampaignImportsIntoAnotherDatabaseAndItsUnfinishedJobRuns) {
  auto r = svc_->SubmitCampaign(PressureSweep(3));
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  ASSERT_EQ(WaitCampaignEnded(r->id()).completed(), 3);
  v1::CampaignArchive a = ArchiveOf(*svc_, r->id());
  ASSERT_EQ(a.jobs_size(), 3);
  ASSERT_GT(a.jobs(0).samples_size(), 10);
  // As if the last job were still running when exported: it comes in queued, without samples.
  v1::ArchivedJob* last = a.mutable_jobs(2);
  last->mutable_job()->set_state(v1::JOB_STATE_RUNNING);
  last->mutable_job()->clear_result();
  last->mutable_samples()->DeleteSubrange(5, last->samples_size() - 5);

  const std::string path2 = path_ + ".other.db";
  std::filesystem::remove(path2);
  auto other = SqliteStore::Open(path2);
  ASSERT_TRUE(other.ok());
  auto sum = ImportCampaignArchive(other->get(), testutil::FakeRunner(), a);
  ASSERT_TRUE(sum.ok()) << sum.status().ToString();
  EXPECT_EQ(sum->campaign_id, r->id());
  EXPECT_EQ(sum->completed, 2);
  EXPECT_EQ(sum->queued, 1);
  EXPECT_EQ(sum->samples, a.jobs(0).samples_size() + a.jobs(1).samples_size());

  // A daemon on the other database: the queued job runs, the ended ones are as they were.
  ServiceOptions o;
  o.worker.workers = 1;
  o.worker.checkpoint_interval_s = 0;
  JobService svc2(other->get(), testutil::FakeRunner(), o);
  ASSERT_TRUE(svc2.Start().ok());
  v1::Campaign c2;
  for (int i = 0; i < 3000; ++i) {
    c2 = *svc2.GetCampaign(r->id());
    if (CampaignEnded(c2)) break;
    std::this_thread::sleep_for(10ms);
  }
  EXPECT_EQ(c2.total(), 3);
  EXPECT_EQ(c2.completed(), 3) << c2.DebugString();
  EXPECT_EQ(c2.name(), a.campaign().name());
  EXPECT_EQ(c2.description(), a.campaign().description());
  EXPECT_EQ(c2.created_unix_ms(), a.campaign().created_unix_ms());
  const v1::CampaignArchive b = ArchiveOf(svc2, r->id());
  ASSERT_EQ(b.jobs_size(), 3);
  for (int i = 0; i < 2; ++i) {
    const v1::Job& was = a.jobs(i).job();
    const v1::Job& now = b.jobs(i).job();
    EXPECT_EQ(now.id(), was.id());
    EXPECT_EQ(now.spec().SerializeAsString(), was.spec().SerializeAsString());
    EXPECT_EQ(now.result().SerializeAsString(), was.result().SerializeAsString());
    EXPECT_EQ(now.started_unix_ms(), was.started_unix_ms());
    EXPECT_EQ(now.finished_unix_ms(), was.finished_unix_ms());
    ASSERT_EQ(b.jobs(i).samples_size(), a.jobs(i).samples_size());
    for (int k = 0; k < a.jobs(i).samples_size(); ++k)
      ASSERT_EQ(b.jobs(i).samples(k).SerializeAsString(), a.jobs(i).samples(k).SerializeAsString())
          << "job " << i << " sample " << k;
  }
  // The job that was running ran again from the start, with every sample.
  EXPECT_EQ(b.jobs(2).job().state(), v1::JOB_STATE_COMPLETED);
  EXPECT_EQ(b.jobs(2).samples_size(), testutil::FakeRunnerOptions{}.samples);
  for (int i = 0; i < 2000 && svc2.Info().running() != 0; ++i) std::this_thread::sleep_for(1ms);

  // The same archive again: refused, naming the campaign; nothing changes.
  auto again = ImportCampaignArchive(other->get(), testutil::FakeRunner(), a);
  EXPECT_EQ(again.status().code(), StatusCode::kAlreadyExists);
  EXPECT_NE(again.status().message().find(r->id()), std::string::npos) << again.status().message();
  JobFilter f;
  f.campaign_id = r->id();
  EXPECT_EQ((*other)->ListJobs(f)->size(), 3u);
}

TEST_F(CampaignServiceTest, ABadArchiveIsRefusedNamingEachFieldAndStoresNothing) {
  auto r = svc_->SubmitCampaign(PressureSweep(2));
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(WaitCampaignEnded(r->id()).completed(), 2);
  const v1::CampaignArchive good = ArchiveOf(*svc_, r->id());
  const std::string path2 = path_ + ".bad.db";
  std::filesystem::remove(path2);
  auto other = SqliteStore::Open(path2);
  ASSERT_TRUE(other.ok());

  struct Case {
    const char* field;
    std::function<void(v1::CampaignArchive*)> spoil;
  };
  const std::vector<Case> cases = {
      {"format_version", [](v1::CampaignArchive* a) { a->set_format_version(2); }},
      {"campaign.id", [](v1::CampaignArchive* a) { a->mutable_campaign()->set_id("a b"); }},
      {"jobs: the archive holds no job", [](v1::CampaignArchive* a) { a->clear_jobs(); }},
      {"jobs[1].samples[3].seq",
       [](v1::CampaignArchive* a) { a->mutable_jobs(1)->mutable_samples(3)->set_seq(9); }},
      {"jobs[0].job.num_samples",
       [](v1::CampaignArchive* a) { a->mutable_jobs(0)->mutable_samples()->RemoveLast(); }},
      {"jobs[0].job.spec.campaign_id",
       [](v1::CampaignArchive* a) {
         a->mutable_jobs(0)->mutable_job()->mutable_spec()->set_campaign_id("c-else");
       }},
      {"jobs[1].job.result",
       [](v1::CampaignArchive* a) { a->mutable_jobs(1)->mutable_job()->clear_result(); }},
      {"jobs[1].job.id",
       [](v1::CampaignArchive* a) {
         a->mutable_jobs(1)->mutable_job()->set_id(a->jobs(0).job().id());
       }},
      {"jobs[0].job.state",
       [](v1::CampaignArchive* a) {
         a->mutable_jobs(0)->mutable_job()->set_state(v1::JOB_STATE_UNSPECIFIED);
       }},
      {"jobs[1].job.spec",  // it would run here: its spec must be valid
       [](v1::CampaignArchive* a) {
         v1::Job* j = a->mutable_jobs(1)->mutable_job();
         j->set_state(v1::JOB_STATE_QUEUED);
         j->mutable_spec()->set_num_clumps(-5);
       }},
  };
  for (const Case& c : cases) {
    v1::CampaignArchive a = good;
    c.spoil(&a);
    auto sum = ImportCampaignArchive(other->get(), testutil::FakeRunner(), a);
    EXPECT_EQ(sum.status().code(), StatusCode::kInvalidArgument) << c.field;
    EXPECT_NE(sum.status().message().find(c.field), std::string::npos)
        << c.field << ": " << sum.status().message();
    EXPECT_EQ((*other)->GetCampaign(a.campaign().id()).status().code(), StatusCode::kNotFound);
    EXPECT_EQ((*other)->ListJobs(JobFilter{})->size(), 0u) << c.field;
  }
  // The text form: JSON that is not an archive is refused before anything is read.
  EXPECT_EQ(ParseCampaignArchive("{\"campaign\": 3}").status().code(),
            StatusCode::kInvalidArgument);
  auto parsed = ParseCampaignArchive(v1::ToJson(good));
  ASSERT_TRUE(parsed.ok()) << parsed.status().ToString();
  EXPECT_EQ(parsed->SerializeAsString(), good.SerializeAsString());
  EXPECT_TRUE(ImportCampaignArchive(other->get(), testutil::FakeRunner(), *parsed).ok());
}

// Issue 30 item 7: a request past the job limit is refused by its count, before any work per
// value (a 200,000-value axis took 5.8 s of pairwise comparisons; a 4 MB request ~40 s).
TEST_F(CampaignServiceTest, AHugeAxisIsRefusedByItsCountAtOnce) {
  using Clock = std::chrono::steady_clock;
  v1::SubmitCampaignRequest req;
  req.set_name("huge");
  req.set_mode(v1::SWEEP_MODE_ONE_AT_A_TIME);
  auto* a = req.add_axes();
  a->set_field("confining_pressure_pa");
  for (int i = 0; i < 200000; ++i) a->add_values(1e3 + i);
  auto t0 = Clock::now();
  auto r = svc_->SubmitCampaign(req);
  double s = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_EQ(r.status().code(), StatusCode::kResourceExhausted) << r.status().ToString();
  EXPECT_LT(s, 0.5) << "refusing a 200,000-value axis took " << s << " s";
  // The same in a cross product, and with a preset's axis overridden.
  req.set_mode(v1::SWEEP_MODE_CROSS_PRODUCT);
  t0 = Clock::now();
  EXPECT_EQ(svc_->SubmitCampaign(req).status().code(), StatusCode::kResourceExhausted);
  v1::SubmitCampaignRequest preset = req;
  preset.set_preset("s1");
  preset.set_scale(0.1);
  EXPECT_EQ(svc_->SubmitCampaign(preset).status().code(), StatusCode::kResourceExhausted);
  // 200,000 axes of one value each (a 4 MB request): distinct fields, one job's worth.
  v1::SubmitCampaignRequest wide;
  for (int i = 0; i < 200000; ++i) {
    auto* x = wide.add_axes();
    x->set_field(std::to_string(i));
    x->mutable_field()->insert(0, 1, 'f');
    x->add_values(1);
  }
  EXPECT_EQ(svc_->SubmitCampaign(wide).status().code(), StatusCode::kInvalidArgument);
  wide.set_preset("s1");
  wide.set_scale(0.1);
  EXPECT_FALSE(svc_->SubmitCampaign(wide).ok());
  s = std::chrono::duration<double>(Clock::now() - t0).count();
  EXPECT_LT(s, 2.0) << "four huge requests took " << s << " s";
  // Within the limit, a repeated value is still named (first repeat, in order of appearance).
  v1::SubmitCampaignRequest dup = PressureSweep(3);
  dup.mutable_axes(0)->add_values(2e3);
  dup.mutable_axes(0)->add_values(1e3);
  auto d = svc_->SubmitCampaign(dup);
  EXPECT_NE(d.status().message().find("axes[0].values[3]: confining_pressure_pa = 2000 repeats "
                                      "values[1]"),
            std::string::npos)
      << d.status().message();
  EXPECT_EQ(store_->ListJobs(JobFilter{})->size(), 0u);
}

// Issue 30 item 6: an archive is input from anywhere. Each of these was stored before (11 of
// the 40 hostile archives): a queued job past the daemon's bounds, finished jobs with
// fields the daemon never stores. Each is refused naming the field, and nothing is stored.
TEST_F(CampaignServiceTest, AHostileArchiveIsRefusedForEveryStoredField) {
  auto r = svc_->SubmitCampaign(PressureSweep(2));
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(WaitCampaignEnded(r->id()).completed(), 2);
  const v1::CampaignArchive good = ArchiveOf(*svc_, r->id());
  const std::string path2 = path_ + ".hostile.db";
  std::filesystem::remove(path2);
  auto other = SqliteStore::Open(path2);
  ASSERT_TRUE(other.ok());
  const double nan = std::nan(""), inf = INFINITY;
  auto queued = [](v1::CampaignArchive* a) {
    v1::ArchivedJob* j = a->mutable_jobs(1);
    j->mutable_job()->set_state(v1::JOB_STATE_QUEUED);
    j->mutable_job()->clear_result();
    j->clear_samples();
    return j->mutable_job();
  };
  std::string escapes;
  for (int i = 0; i < 10000; ++i) escapes += "\x1b[2J\u202e";
  struct Case {
    const char* field;
    std::function<void(v1::CampaignArchive*)> spoil;
  };
  const std::vector<Case> cases = {
      {"numerics.threads: 64 is outside [1, 1]",
       [&](v1::CampaignArchive* a) {
         queued(a)->mutable_spec()->mutable_numerics()->set_threads(64);
       }},
      {"priority: 1000000000",
       [&](v1::CampaignArchive* a) { queued(a)->mutable_spec()->set_priority(1000000000); }},
      {"num_clumps: 150000 exceeds",  // the daemon's --max-clumps (here 100,000)
       [&](v1::CampaignArchive* a) { queued(a)->mutable_spec()->set_num_clumps(150000); }},
      {"jobs[0].job.spec: num_clumps: -5",
       [](v1::CampaignArchive* a) {
         a->mutable_jobs(0)->mutable_job()->mutable_spec()->set_num_clumps(-5);
       }},
      {"jobs[0].job.spec: name: ",
       [&](v1::CampaignArchive* a) {
         a->mutable_jobs(0)->mutable_job()->mutable_spec()->set_name(escapes);
       }},
      {"jobs[0].job.spec: priority",
       [](v1::CampaignArchive* a) {
         a->mutable_jobs(0)->mutable_job()->mutable_spec()->set_priority(1000000000);
       }},
      {"campaign.name: 1048576 bytes",
       [](v1::CampaignArchive* a) { a->mutable_campaign()->set_name(std::string(1 << 20, 'n')); }},
      {"campaign.description",
       [](v1::CampaignArchive* a) {
         a->mutable_campaign()->set_description(std::string(1 << 20, 'd'));
       }},
      {"campaign.request.name",
       [](v1::CampaignArchive* a) {
         a->mutable_campaign()->mutable_request()->set_name(std::string(1 << 20, 'r'));
       }},
      {"campaign.request.axes[0].values[0]: not a finite number",
       [&](v1::CampaignArchive* a) {
         a->mutable_campaign()->mutable_request()->mutable_axes(0)->set_values(0, nan);
       }},
      {"campaign.state",
       [](v1::CampaignArchive* a) {
         a->mutable_campaign()->set_state(static_cast<v1::CampaignState>(77));
       }},
      {"campaign.created_unix_ms: -1",
       [](v1::CampaignArchive* a) { a->mutable_campaign()->set_created_unix_ms(-1); }},
      {"jobs[1].job.result.q_crit_pa: not a finite number",
       [&](v1::CampaignArchive* a) {
         a->mutable_jobs(1)->mutable_job()->mutable_result()->set_q_crit_pa(nan);
       }},
      {"jobs[1].job.result.shear.wall_time_s: not a finite number",
       [&](v1::CampaignArchive* a) {
         a->mutable_jobs(1)->mutable_job()->mutable_result()->mutable_shear()->set_wall_time_s(inf);
       }},
      {"jobs[0].job.result.steps: is negative",
       [](v1::CampaignArchive* a) {
         a->mutable_jobs(0)->mutable_job()->mutable_result()->set_steps(-3);
       }},
      {"jobs[0].samples[4].q_pa: not a finite number",
       [&](v1::CampaignArchive* a) { a->mutable_jobs(0)->mutable_samples(4)->set_q_pa(-inf); }},
      {"jobs[0].samples[2].e_wor: not a finite number",
       [&](v1::CampaignArchive* a) { a->mutable_jobs(0)->mutable_samples(2)->set_e_wor(nan); }},
      {"jobs[1].samples[3].phase: 99",
       [](v1::CampaignArchive* a) {
         a->mutable_jobs(1)->mutable_samples(3)->set_phase(static_cast<v1::Phase>(99));
       }},
      {"jobs[1].samples[0].rattlers",
       [](v1::CampaignArchive* a) { a->mutable_jobs(1)->mutable_samples(0)->set_rattlers(-1); }},
      {"jobs[1].samples[1].time_s: is negative",
       [](v1::CampaignArchive* a) { a->mutable_jobs(1)->mutable_samples(1)->set_time_s(-1); }},
      {"jobs[0].job.failure_reason: 999",
       [](v1::CampaignArchive* a) {
         a->mutable_jobs(0)->mutable_job()->set_failure_reason(static_cast<v1::FailureReason>(999));
       }},
      {"jobs[0].job.error: 102400 bytes",
       [](v1::CampaignArchive* a) {
         a->mutable_jobs(0)->mutable_job()->set_error(std::string(100 * 1024, 'e'));
       }},
      {"jobs[0].job.started_unix_ms: -5",
       [](v1::CampaignArchive* a) { a->mutable_jobs(0)->mutable_job()->set_started_unix_ms(-5); }},
      {"jobs[1].job.finished_unix_ms: before started_unix_ms",
       [](v1::CampaignArchive* a) {
         v1::Job* j = a->mutable_jobs(1)->mutable_job();
         j->set_finished_unix_ms(j->started_unix_ms() - 1000);
       }},
      {"jobs[1].job.created_unix_ms: ",
       [](v1::CampaignArchive* a) {
         a->mutable_jobs(1)->mutable_job()->set_created_unix_ms(int64_t{1} << 62);
       }},
  };
  JobBounds bounds;
  bounds.threads_per_job = 1;
  bounds.max_clumps = 100000;
  for (const Case& c : cases) {
    v1::CampaignArchive a = good;
    c.spoil(&a);
    auto sum = ImportCampaignArchive(other->get(), testutil::FakeRunner(), a, bounds);
    EXPECT_EQ(sum.status().code(), StatusCode::kInvalidArgument) << c.field;
    EXPECT_NE(sum.status().message().find(c.field), std::string::npos)
        << c.field << ": " << sum.status().message().substr(0, 400);
    EXPECT_LT(sum.status().message().size(), 4000u) << c.field;  // no 1 MB echo
    EXPECT_EQ((*other)->ListJobs(JobFilter{})->size(), 0u) << c.field;
  }
  // A queued job is stored as SubmitJob stores it: resolved, its threads the daemon's.
  v1::CampaignArchive a = good;
  queued(&a)->mutable_spec()->mutable_numerics()->clear_threads();
  ASSERT_TRUE(ImportCampaignArchive(other->get(), testutil::FakeRunner(), a, bounds).ok());
  auto rec = (*other)->GetJob(a.jobs(1).job().id());
  ASSERT_TRUE(rec.ok());
  EXPECT_EQ(rec->state, v1::JOB_STATE_QUEUED);
  EXPECT_EQ(rec->spec.numerics().threads(), 1);
  EXPECT_TRUE(rec->spec.shear().has_stop_strain());  // resolved
}

// The study's own archives (docs/data/archives, written by `campaign export` from real
// runs) still pass every check above.
TEST(CampaignArchiveTest, TheStudysArchivesStillImport) {
  const std::filesystem::path dir = std::filesystem::path(TRIAX_SOURCE_DIR) / "docs/data/archives";
  int n = 0;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    if (e.path().extension() != ".json") continue;
    std::ifstream in(e.path());
    std::stringstream text;
    text << in.rdbuf();
    auto a = ParseCampaignArchive(text.str());
    ASSERT_TRUE(a.ok()) << e.path() << ": " << a.status().ToString();
    const std::string db = ::testing::TempDir() + "/archive_" + e.path().stem().string() + ".db";
    std::filesystem::remove(db);
    auto store = SqliteStore::Open(db);
    ASSERT_TRUE(store.ok());
    auto sum = ImportCampaignArchive(store->get(), ProtocolRunner(), *a);
    EXPECT_TRUE(sum.ok()) << e.path() << ": " << sum.status().ToString().substr(0, 600);
    store->reset();
    std::filesystem::remove(db);
    std::filesystem::remove(db + ".key");
    ++n;
  }
  EXPECT_GE(n, 10);
}

}  // namespace
}  // namespace triax::server
