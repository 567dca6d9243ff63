// triaxd --executor slurm against a real one-node Slurm on 127.0.0.1 (deploy/slurm/
// test-cluster.sh, started by the ctest fixture `slurm_cluster` or by deploy/test.sh):
// a small campaign completes with continuous samples and the same results as the local
// executor; a worker killed mid-job resumes from its checkpoint (bit-identical result);
// `triax cancel` ends the Slurm job; a daemon restart mid-campaign re-attaches (one Slurm
// job per triax job, nothing lost or duplicated). Without a working cluster every test
// FAILS saying so: they never pass silently.
#include <google/protobuf/util/json_util.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <signal.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <sstream>
#include <thread>

#include "testutil/triaxd_process.h"
#include "triax/v1/triax.grpc.pb.h"

namespace triax {
namespace {

using namespace std::chrono_literals;
using testutil::RunCommand;
using testutil::TriaxdProcess;

constexpr auto kJobTimeout = 90s;

std::string SlurmProblem() {
  auto r = RunCommand("sinfo -h -o %T");
  if (r.rc != 0)
    return "Slurm is not reachable (sinfo exit " + std::to_string(r.rc) + ": " + r.out +
           "). Start the test cluster: deploy/slurm/test-cluster.sh start, and export "
           "SLURM_CONF=/tmp/triax-slurm/slurm.conf (deploy/test.sh and ctest's slurm_cluster "
           "fixture do both)";
  // "completing" is transient (a previous test's job is being cleaned up); jobs still queue.
  if (r.out.find("idle") == std::string::npos && r.out.find("mix") == std::string::npos &&
      r.out.find("alloc") == std::string::npos && r.out.find("comp") == std::string::npos)
    return "the Slurm test node is not usable (sinfo: " + r.out + ")";
  return "";
}

class SlurmE2eTest : public ::testing::Test {
 protected:
  void SetUp() override {
    const std::string problem = SlurmProblem();
    ASSERT_TRUE(problem.empty()) << problem;
    dir_ = ::testing::TempDir() + "/slurm_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_ + "/logs");
  }

  void TearDown() override {
    // Leave no Slurm job of ours behind.
    for (const auto& [sid, name] : SlurmJobs())
      if (name.rfind("triax-", 0) == 0 && Ours(name)) RunCommand("scancel " + sid);
  }

  bool Ours(const std::string& name) {
    for (const auto& id : ids_)
      if (name.find(id) != std::string::npos) return true;
    return false;
  }

  void StartDaemon(const std::string& executor, const std::string& db_name = "triax.db",
                   const std::string& listen = "127.0.0.1:0", std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {"--listen",
                                     listen,
                                     "--db",
                                     dir_ + "/" + db_name,
                                     "--checkpoint-interval",
                                     "0.2",
                                     "--flush-interval",
                                     "0.05",
                                     "--workers",
                                     "2",
                                     "--executor",
                                     executor};
    if (executor == "slurm") {
      for (const std::string& a :
           {"--slurm-worker=" + std::string(TRIAX_WORKER_PATH),
            "--slurm-output=" + dir_ + "/logs/%j.out", std::string("--slurm-poll-interval=0.3"),
            std::string("--slurm-heartbeat-interval=0.5"),
            std::string("--slurm-heartbeat-timeout=20"), std::string("--slurm-max-resubmits=2")})
        args.push_back(a);
    }
    args.insert(args.end(), extra.begin(), extra.end());
    daemon_ = TriaxdProcess::Start(TRIAXD_PATH, args, dir_ + "/triaxd.log");
    ASSERT_TRUE(daemon_) << "triaxd did not start; log: " << Log();
    stub_ = v1::Triax::NewStub(
        grpc::CreateChannel(daemon_->address(), grpc::InsecureChannelCredentials()));
  }

  std::string Log() { return testutil::ReadFile(dir_ + "/triaxd.log"); }

  // Slurm id -> job name, for every job Slurm remembers.
  std::map<std::string, std::string> SlurmJobs() {
    std::map<std::string, std::string> out;
    auto r = RunCommand("squeue -h -t all -o '%i|%j|%T'");
    std::istringstream in(r.out);
    std::string line;
    while (std::getline(in, line)) {
      const auto a = line.find('|'), b = line.rfind('|');
      if (a == std::string::npos || a == b) continue;
      out[line.substr(0, a)] = line.substr(a + 1, b - a - 1);
    }
    return out;
  }
  std::string SlurmState(const std::string& sid) {
    auto r = RunCommand("squeue -h -t all -o %T -j " + sid);
    std::string s = r.out;
    s.erase(s.find_last_not_of(" \n") + 1);
    return s;
  }
  // The Slurm jobs submitted for triax job `id`.
  std::vector<std::string> SlurmJobsOf(const std::string& id) {
    std::vector<std::string> v;
    for (const auto& [sid, name] : SlurmJobs())
      if (name.find(id) != std::string::npos) v.push_back(name);
    return v;
  }

  static v1::JobSpec Tiny(uint64_t seed) {
    v1::JobSpec s;
    s.set_num_clumps(30);
    s.set_seed(seed);
    s.mutable_shear()->set_inertial_number(5e-3);
    s.mutable_shear()->set_stop_strain(0.08);
    return s;
  }
  // A few seconds: long enough to kill, cancel or restart around.
  static v1::JobSpec Medium(uint64_t seed) {
    v1::JobSpec s = Tiny(seed);
    s.set_num_clumps(200);
    s.mutable_shear()->set_inertial_number(2e-3);
    s.mutable_shear()->set_stop_strain(0.4);
    return s;
  }

  std::string Submit(const v1::JobSpec& spec) {
    grpc::ClientContext ctx;
    v1::SubmitJobRequest req;
    *req.mutable_spec() = spec;
    v1::SubmitJobResponse resp;
    grpc::Status st = stub_->SubmitJob(&ctx, req, &resp);
    EXPECT_TRUE(st.ok()) << st.error_message();
    ids_.push_back(resp.id());
    return resp.id();
  }

  v1::Job Get(const std::string& id) {
    grpc::ClientContext ctx;
    v1::GetJobRequest req;
    req.set_id(id);
    v1::Job j;
    (void)stub_->GetJob(&ctx, req, &j);
    return j;
  }

  template <typename Pred>
  v1::Job WaitFor(const std::string& id, Pred pred, const char* what) {
    const auto end = std::chrono::steady_clock::now() + kJobTimeout;
    v1::Job j;
    while (std::chrono::steady_clock::now() < end) {
      j = Get(id);
      if (pred(j)) return j;
      std::this_thread::sleep_for(50ms);
    }
    ADD_FAILURE() << "job " << id << ": " << what << " never happened (state "
                  << v1::JobState_Name(j.state()) << ")\nlog:\n"
                  << Log();
    return j;
  }
  v1::Job WaitFinal(const std::string& id) {
    return WaitFor(
        id, [](const v1::Job& j) { return j.state() >= v1::JOB_STATE_COMPLETED; }, "the end");
  }

  std::vector<v1::Sample> Samples(const std::string& id) {
    grpc::ClientContext ctx;
    v1::GetSamplesRequest req;
    req.set_id(id);
    v1::GetSamplesResponse resp;
    EXPECT_TRUE(stub_->GetSamples(&ctx, req, &resp).ok());
    return {resp.samples().begin(), resp.samples().end()};
  }

  // What must be identical between executors and across resumes: everything but wall time.
  static std::string Comparable(v1::JobResult r) {
    r.clear_wall_time_s();
    r.mutable_compaction()->clear_wall_time_s();
    r.mutable_shear()->clear_wall_time_s();
    return r.SerializeAsString();
  }
  static std::vector<std::string> Comparable(std::vector<v1::Sample> v) {
    std::vector<std::string> out;
    for (auto& s : v) {
      s.clear_wall_time_s();
      out.push_back(s.SerializeAsString());
    }
    return out;
  }
  static void ExpectContinuous(const std::vector<v1::Sample>& s, int64_t n) {
    ASSERT_EQ(static_cast<int64_t>(s.size()), n);
    for (int64_t k = 0; k < n; ++k) ASSERT_EQ(s[k].seq(), k);
  }

  // Runs `specs` on a local-executor triaxd (its own database) and returns the jobs and
  // their samples.
  std::vector<std::pair<v1::Job, std::vector<v1::Sample>>> RunLocally(
      const std::vector<v1::JobSpec>& specs) {
    auto slurm_daemon = std::move(daemon_);
    auto slurm_stub = std::move(stub_);
    StartDaemon("local", "local.db");
    std::vector<std::string> ids;
    for (const auto& s : specs) ids.push_back(Submit(s));
    std::vector<std::pair<v1::Job, std::vector<v1::Sample>>> out;
    for (const auto& id : ids) {
      v1::Job j = WaitFinal(id);
      out.emplace_back(j, Samples(id));
    }
    daemon_ = std::move(slurm_daemon);
    stub_ = std::move(slurm_stub);
    return out;
  }

  // The pid of the worker of `id` on this node (0 if none).
  static int WorkerPid(const std::string& id) {
    // "[t]" so that the shell running pgrep (whose command line holds the pattern) does not
    // match it.
    auto r = RunCommand("pgrep -f '[t]riax-worker.*--job " + id + "'");
    return r.rc == 0 ? std::atoi(r.out.c_str()) : 0;
  }

  std::string dir_;
  std::vector<std::string> ids_;
  std::unique_ptr<TriaxdProcess> daemon_;
  std::unique_ptr<v1::Triax::Stub> stub_;
};

TEST_F(SlurmE2eTest, CampaignCompletesWithTheLocalExecutorsResults) {
  StartDaemon("slurm");
  // A 3-job sweep over seeds, submitted as a campaign.
  grpc::ClientContext ctx;
  v1::SubmitCampaignRequest req;
  req.set_name("slurm-sweep");
  *req.mutable_base() = Tiny(1);
  auto* axis = req.add_axes();
  axis->set_field("seed");
  for (double s : {1.0, 2.0, 3.0}) axis->add_values(s);
  v1::SubmitCampaignResponse resp;
  ASSERT_TRUE(stub_->SubmitCampaign(&ctx, req, &resp).ok());
  ASSERT_EQ(resp.job_ids_size(), 3);
  for (const auto& id : resp.job_ids()) ids_.push_back(id);

  // A watcher sees the same stream as with local workers: the job first, every sample in
  // seq order, the final state last.
  grpc::ClientContext wctx;
  wctx.set_deadline(std::chrono::system_clock::now() + kJobTimeout);
  v1::WatchJobRequest wreq;
  wreq.set_id(resp.job_ids(0));
  auto reader = stub_->WatchJob(&wctx, wreq);
  std::vector<int64_t> watched;
  v1::JobState last_state = v1::JOB_STATE_UNSPECIFIED;
  v1::WatchEvent ev;
  while (reader->Read(&ev)) {
    if (ev.has_sample()) watched.push_back(ev.sample().seq());
    if (ev.has_job()) last_state = ev.job().state();
  }
  EXPECT_TRUE(reader->Finish().ok());
  EXPECT_EQ(last_state, v1::JOB_STATE_COMPLETED);

  std::vector<v1::JobSpec> specs;
  std::vector<std::pair<v1::Job, std::vector<v1::Sample>>> slurm;
  for (const auto& id : resp.job_ids()) {
    v1::Job j = WaitFinal(id);
    ASSERT_EQ(j.state(), v1::JOB_STATE_COMPLETED) << j.error() << "\n" << Log();
    auto s = Samples(id);
    ExpectContinuous(s, j.num_samples());
    EXPECT_GT(j.num_samples(), 10);
    EXPECT_EQ(SlurmJobsOf(id).size(), 1u);  // one Slurm job each, attempt 1
    v1::JobSpec spec = j.spec();
    spec.clear_campaign_id();
    spec.clear_name();
    specs.push_back(spec);
    slurm.emplace_back(j, std::move(s));
  }
  ASSERT_EQ(static_cast<int64_t>(watched.size()), slurm[0].first.num_samples());
  for (size_t k = 0; k < watched.size(); ++k) EXPECT_EQ(watched[k], static_cast<int64_t>(k));
  EXPECT_NE(Log().find("submitted as Slurm job"), std::string::npos);

  auto local = RunLocally(specs);
  for (size_t k = 0; k < specs.size(); ++k) {
    SCOPED_TRACE("seed " + std::to_string(specs[k].seed()));
    ASSERT_EQ(local[k].first.state(), v1::JOB_STATE_COMPLETED);
    EXPECT_EQ(Comparable(slurm[k].first.result()), Comparable(local[k].first.result()));
    EXPECT_EQ(slurm[k].first.result().q_crit_pa(), local[k].first.result().q_crit_pa());
    EXPECT_EQ(Comparable(slurm[k].second), Comparable(local[k].second));
  }
}

TEST_F(SlurmE2eTest, KilledWorkerResumesFromItsCheckpoint) {
  StartDaemon("slurm");
  v1::JobSpec medium = Medium(5);
  medium.mutable_sampling()->set_snapshot_strain_interval(0.1);
  const std::string id = Submit(medium);
  // Wait until it has a checkpoint with samples behind it (checkpoints every 0.2 s).
  WaitFor(
      id, [](const v1::Job& j) { return j.num_samples() > 40; }, "40 samples");
  const int pid = WorkerPid(id);
  ASSERT_GT(pid, 0) << "no triax-worker process for " << id;
  ASSERT_EQ(kill(pid, SIGKILL), 0);
  v1::Job j = WaitFinal(id);
  ASSERT_EQ(j.state(), v1::JOB_STATE_COMPLETED) << j.error() << "\n" << Log();
  const std::string log = Log();
  EXPECT_NE(log.find("attempt 1 lost"), std::string::npos) << log;
  const auto resumed = log.find("attempt 2 fetched by the worker");
  ASSERT_NE(resumed, std::string::npos) << log;
  EXPECT_NE(log.find("resuming at seq", resumed), std::string::npos) << log;
  EXPECT_EQ(SlurmJobsOf(id).size(), 2u);
  auto s = Samples(id);
  ExpectContinuous(s, j.num_samples());
  {  // Its particle snapshots came through the workers, the resumed attempt's repeats
     // replacing, not doubling, them: end of compaction, eps_ax 0.1, 0.2, 0.3, end of shear.
    grpc::ClientContext ctx;
    v1::ListSnapshotsRequest req;
    req.set_id(id);
    v1::ListSnapshotsResponse list;
    ASSERT_TRUE(stub_->ListSnapshots(&ctx, req, &list).ok());
    ASSERT_EQ(list.snapshots_size(), 5);
    EXPECT_EQ(list.snapshots(0).kind(), v1::SNAPSHOT_KIND_COMPACTION_END);
    EXPECT_EQ(list.snapshots(4).kind(), v1::SNAPSHOT_KIND_SHEAR_END);
    EXPECT_EQ(list.snapshots(4).seq(), j.num_samples() - 1);
  }

  // The resumed run is the run that was never interrupted.
  v1::JobSpec spec = j.spec();
  auto local = RunLocally({spec});
  ASSERT_EQ(local[0].first.state(), v1::JOB_STATE_COMPLETED);
  EXPECT_EQ(Comparable(j.result()), Comparable(local[0].first.result()));
  EXPECT_EQ(Comparable(s), Comparable(local[0].second));
}

TEST_F(SlurmE2eTest, CancelEndsTheSlurmJob) {
  StartDaemon("slurm");
  // A job 10x longer in shear than Medium (it is cancelled after 5 samples): Medium's could
  // end on a loaded machine before the cancel reached it (seen: COMPLETED, cancel refused).
  v1::JobSpec spec = Medium(6);
  spec.mutable_shear()->set_inertial_number(2e-4);
  const std::string id = Submit(spec);
  WaitFor(
      id, [](const v1::Job& j) { return j.num_samples() > 5; }, "5 samples");
  auto jobs = SlurmJobsOf(id);
  ASSERT_EQ(jobs.size(), 1u);
  auto r =
      RunCommand(std::string(TRIAX_CLI_PATH) + " --server " + daemon_->address() + " cancel " + id);
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_EQ(Get(id).state(), v1::JOB_STATE_CANCELLED);
  std::string sid;
  for (const auto& [k, name] : SlurmJobs())
    if (name.find(id) != std::string::npos) sid = k;
  ASSERT_FALSE(sid.empty());
  std::string st;
  const auto end = std::chrono::steady_clock::now() + 20s;
  while (std::chrono::steady_clock::now() < end) {
    st = SlurmState(sid);
    if ((st == "CANCELLED" || st == "COMPLETED") && WorkerPid(id) == 0) break;
    std::this_thread::sleep_for(100ms);
  }
  // The daemon marks the job CANCELLED, then runs scancel: Slurm records CANCELLED, or
  // COMPLETED when the worker saw the job end (its next write is refused) and exited first,
  // which happens on a loaded machine. Either way the Slurm job is over.
  EXPECT_TRUE(st == "CANCELLED" || st == "COMPLETED") << st;
  EXPECT_EQ(WorkerPid(id), 0) << "the worker still runs";
  std::this_thread::sleep_for(1s);  // a few polls: no resubmit of a cancelled job
  EXPECT_EQ(SlurmJobsOf(id).size(), 1u);
  EXPECT_EQ(Get(id).state(), v1::JOB_STATE_CANCELLED);
}

TEST_F(SlurmE2eTest, DaemonRestartMidCampaignReattaches) {
  // This one runs deploy/slurm/sbatch.template (the others the built-in copy of it).
  const std::vector<std::string> tmpl = {"--slurm-template",
                                         TRIAX_SOURCE_DIR "/deploy/slurm/sbatch.template"};
  StartDaemon("slurm", "triax.db", "127.0.0.1:0", tmpl);
  std::vector<std::string> ids;
  for (uint64_t seed : {11, 12, 13}) ids.push_back(Submit(Medium(seed)));
  WaitFor(
      ids[0], [](const v1::Job& j) { return j.num_samples() > 10; }, "10 samples");
  const std::string address = daemon_->address();
  daemon_->Signal(SIGTERM);
  ASSERT_EQ(daemon_->Wait(), 0);
  std::this_thread::sleep_for(1s);                  // the workers go on, retrying their calls
  StartDaemon("slurm", "triax.db", address, tmpl);  // back at the address the workers dial
  EXPECT_NE(Log().find("re-attached to Slurm job"), std::string::npos) << Log();
  for (const auto& id : ids) {
    v1::Job j = WaitFinal(id);
    ASSERT_EQ(j.state(), v1::JOB_STATE_COMPLETED) << j.error() << "\n" << Log();
    ExpectContinuous(Samples(id), j.num_samples());
    auto jobs = SlurmJobsOf(id);
    ASSERT_EQ(jobs.size(), 1u) << "submitted again after the restart";
    EXPECT_NE(jobs[0].find("-g1"), std::string::npos) << jobs[0];
  }
}

}  // namespace
}  // namespace triax
