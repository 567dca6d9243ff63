// Faults, end to end, with a real triaxd and the `triax` CLI (issue 10): hostile job names
// (printed escaped by list/show, drawn as text by plot, never run), a full disk under the
// database (a small tmpfs: RESOURCE_EXHAUSTED naming the disk, health NOT_SERVING, no job
// dropped, recovery by itself), file permissions (database 0600, a readable token file
// warned about), and a chaos test: kill -9 at random moments across submits, campaign
// submits, running jobs, checkpoint writes and cancels, then every acknowledged job is
// there, sample seqs have no gap, the database passes integrity_check and the jobs that
// completed equal uninterrupted runs.
#include <grpcpp/generic/generic_stub.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <sqlite3.h>
#include <sys/mount.h>
#include <sys/stat.h>

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <future>
#include <map>
#include <mutex>
#include <random>
#include <thread>

#include "testutil/job_wait.h"
#include "testutil/triaxd_process.h"
#include "triax/v1/triax.grpc.pb.h"

namespace triax {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;
using testutil::RunCommand;
using testutil::TriaxdProcess;

class FaultE2eTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "/fault_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    fs::remove_all(dir_);
    fs::create_directories(dir_);
    db_ = dir_ + "/triax.db";
  }
  void TearDown() override {
    daemon_.reset();
    if (mounted_) umount2(mount_.c_str(), MNT_DETACH);
  }

  void StartDaemon(std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {
        "--listen", "127.0.0.1:0",      "--db", db_, "--workers", "1", "--checkpoint-interval",
        "0.2",      "--flush-interval", "0.05"};
    args.insert(args.end(), extra.begin(), extra.end());
    daemon_ = TriaxdProcess::Start(TRIAXD_PATH, args, dir_ + "/triaxd.log");
    ASSERT_TRUE(daemon_) << "triaxd did not start; log: " << Log();
    channel_ = grpc::CreateChannel(daemon_->address(), grpc::InsecureChannelCredentials());
    stub_ = v1::Triax::NewStub(channel_);
  }
  std::string Log() { return testutil::ReadFile(dir_ + "/triaxd.log"); }
  std::string Cli(const std::string& args, int* rc = nullptr) {
    auto r =
        RunCommand(std::string(TRIAX_CLI_PATH) + " --server " + daemon_->address() + " " + args);
    if (rc) *rc = r.rc;
    return r.out;
  }

  static v1::JobSpec Tiny(const std::string& name = "", double stop_strain = 0.05) {
    v1::JobSpec s;
    s.set_name(name);
    s.set_num_clumps(30);
    s.mutable_shear()->set_inertial_number(5e-3);
    s.mutable_shear()->set_stop_strain(stop_strain);
    return s;
  }
  grpc::Status Submit(const v1::JobSpec& spec, std::string* id) {
    grpc::ClientContext ctx;
    v1::SubmitJobRequest req;
    *req.mutable_spec() = spec;
    v1::SubmitJobResponse resp;
    grpc::Status st = stub_->SubmitJob(&ctx, req, &resp);
    if (id) *id = resp.id();
    return st;
  }
  v1::Job Get(const std::string& id) {
    grpc::Status st;
    v1::Job j = testutil::GetJob(*stub_, id, &st);
    EXPECT_TRUE(st.ok());
    return j;
  }
  v1::Job WaitFinal(const std::string& id, std::chrono::seconds limit = 60s) {
    return testutil::WaitFinalJob(*stub_, id, limit, /*expect_ok=*/true);
  }
  v1::ServerInfo Info() {
    grpc::ClientContext ctx;
    v1::ServerInfo info;
    EXPECT_TRUE(stub_->GetServerInfo(&ctx, v1::GetServerInfoRequest(), &info).ok());
    return info;
  }
  std::vector<v1::Sample> Samples(const std::string& id) {
    grpc::ClientContext ctx;
    v1::GetSamplesRequest req;
    req.set_id(id);
    v1::GetSamplesResponse resp;
    EXPECT_TRUE(stub_->GetSamples(&ctx, req, &resp).ok());
    return {resp.samples().begin(), resp.samples().end()};
  }
  // grpc.health.v1.Health/Check for the whole server: 1 SERVING, 2 NOT_SERVING (the
  // response's field 1, read from its bytes: no generated health stubs needed).
  int Health() {
    grpc::GenericStub generic(channel_);
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + 5s);
    grpc::ByteBuffer req, resp;  // HealthCheckRequest{service: ""}: no bytes
    grpc::Slice empty("");
    req = grpc::ByteBuffer(&empty, 1);
    std::promise<grpc::Status> done;
    generic.UnaryCall(&ctx, "/grpc.health.v1.Health/Check", grpc::StubOptions(), &req, &resp,
                      [&](grpc::Status s) { done.set_value(s); });
    grpc::Status st = done.get_future().get();
    if (!st.ok()) return -1;
    std::vector<grpc::Slice> slices;
    if (!resp.Dump(&slices).ok()) return -1;
    std::string bytes;
    for (const auto& s : slices) bytes.append(reinterpret_cast<const char*>(s.begin()), s.size());
    if (bytes.size() == 2 && bytes[0] == 0x08) return bytes[1];
    return bytes.empty() ? 0 : -1;
  }
  int WaitHealth(int want, std::chrono::seconds limit = 10s) {
    const auto end = std::chrono::steady_clock::now() + limit;
    int h = -1;
    while (std::chrono::steady_clock::now() < end) {
      if ((h = Health()) == want) return h;
      std::this_thread::sleep_for(50ms);
    }
    return h;
  }

  std::string dir_, db_, mount_;
  bool mounted_ = false;
  std::unique_ptr<TriaxdProcess> daemon_;
  std::shared_ptr<grpc::Channel> channel_;
  std::unique_ptr<v1::Triax::Stub> stub_;
};

TEST_F(FaultE2eTest, HostileNamesArePrintedEscapedAndPlottingThemRunsNothing) {
  StartDaemon();
  char tmpl[] = "/tmp/tx-XXXXXX";  // short: the name holds it three times in 200 bytes
  ASSERT_NE(mkdtemp(tmpl), nullptr);
  const std::string marks = tmpl;
  const std::string name = "x `touch " + marks + "/bq`\n!touch " + marks + "/bang\n" +
                           "') . system('touch " + marks + "/sq') . ('" +
                           " \x1b]0;pwned\x07\x1b[31mRED\r\xc2\x9b"
                           "2J";
  std::string id;
  grpc::Status submitted = Submit(Tiny(name), &id);
  ASSERT_TRUE(submitted.ok()) << submitted.error_message();
  WaitFinal(id);
  int rc;
  // list cuts names to fit the terminal: wide enough here for the whole name.
  setenv("COLUMNS", "1000", 1);
  for (const std::string& cmd : std::vector<std::string>{"list", "show " + id, "campaign list"}) {
    const std::string out = Cli(cmd, &rc);
    EXPECT_EQ(rc, 0) << cmd << ": " << out;
    EXPECT_EQ(out.find('\x1b'), std::string::npos) << cmd << ": a raw ESC reached the terminal";
    EXPECT_EQ(out.find('\x07'), std::string::npos) << cmd;
    EXPECT_EQ(out.find('\r'), std::string::npos) << cmd;
    EXPECT_EQ(out.find("\xc2\x9b"), std::string::npos) << cmd;
    if (cmd != "campaign list") {
      EXPECT_NE(out.find("\\x1b]0;pwned\\x07\\x1b[31mRED\\r\\u009b2J"), std::string::npos)
          << cmd << ": " << out;
      EXPECT_NE(out.find("x `touch " + marks + "/bq`\\n!touch"), std::string::npos) << out;
    }
  }
  unsetenv("COLUMNS");
  if (RunCommand("command -v gnuplot").rc == 0) {
    const std::string out = Cli("plot " + id + " -o \"" + dir_ + "/it's.svg\"", &rc);
    EXPECT_EQ(rc, 0) << out;
    EXPECT_TRUE(fs::exists(dir_ + "/it's.svg"));
    // A path that cannot be written says why, and nothing is left in the temporary folder.
    const std::string bad = Cli("plot " + id + " -o " + dir_ + "/nodir/x.png", &rc);
    EXPECT_EQ(rc, 2);
    EXPECT_NE(bad.find("No such file or directory"), std::string::npos) << bad;
  }
  EXPECT_TRUE(fs::is_empty(marks)) << "a job name ran a command";
  fs::remove_all(marks);
}

TEST_F(FaultE2eTest, AFullDiskRefusesWritesDropsNoJobAndRecoversByItself) {
  mount_ = dir_ + "/disk";
  fs::create_directories(mount_);
  if (mount("tmpfs", mount_.c_str(), "tmpfs", 0, "size=6m,mode=0700") != 0)
    GTEST_SKIP() << "cannot mount a tmpfs here (" << std::strerror(errno)
                 << "); SqliteStoreTest.AFullDiskIsResourceExhaustedAndPasses covers the store";
  mounted_ = true;
  db_ = mount_ + "/triax.db";
  StartDaemon();
  EXPECT_EQ(WaitHealth(1), 1);
  // Three jobs waiting or running when the disk fills up (one worker).
  std::vector<std::string> ids(3);
  for (auto& id : ids) ASSERT_TRUE(Submit(Tiny("", 0.1), &id).ok());
  {
    std::ofstream fill(mount_ + "/filler", std::ios::binary);
    const std::string block(1 << 16, '\0');
    while (fill.write(block.data(), block.size())) {
    }
  }
  std::string id;
  grpc::Status st;
  for (int i = 0; i < 20 && (st = Submit(Tiny(), &id)).ok(); ++i) {
  }  // the free slack of the last pages may take a few rows
  ASSERT_EQ(st.error_code(), grpc::StatusCode::RESOURCE_EXHAUSTED) << st.error_message();
  EXPECT_NE(st.error_message().find("disk holding the database is full"), std::string::npos)
      << st.error_message();
  EXPECT_EQ(WaitHealth(2), 2) << "health must be NOT_SERVING while the disk is full";
  std::this_thread::sleep_for(1500ms);
  // Nothing dropped: every job is still queued or running (or done), in memory and on disk.
  v1::ServerInfo info = Info();
  int unfinished = 0;
  for (const auto& j : ids) unfinished += Get(j).state() < v1::JOB_STATE_COMPLETED ? 1 : 0;
  EXPECT_EQ(info.queued() + info.running(), unfinished) << "jobs dropped from the queue";
  EXPECT_GE(unfinished, 2);
  EXPECT_EQ(Health(), 2);

  fs::remove(mount_ + "/filler");  // room again: no restart
  EXPECT_EQ(WaitHealth(1), 1) << "health must come back by itself";
  for (const auto& j : ids) {
    v1::Job done = WaitFinal(j);
    EXPECT_GE(done.state(), v1::JOB_STATE_COMPLETED);
    EXPECT_NE(done.state(), v1::JOB_STATE_CANCELLED);
    const auto samples = Samples(j);
    EXPECT_EQ(static_cast<int64_t>(samples.size()), done.num_samples());
    for (size_t k = 0; k < samples.size(); ++k)
      ASSERT_EQ(samples[k].seq(), static_cast<int64_t>(k));
    EXPECT_GT(samples.size(), 5u);
  }
  ASSERT_TRUE(Submit(Tiny(), &id).ok()) << "writes must resume without a restart";
  EXPECT_NE(Log().find("is full"), std::string::npos);
}

TEST(FaultCliTest, ANegativeSeedIsRefusedNotWrapped) {
  for (const char* cmd : {"submit --seed -1", "run --local --seed -1", "submit --seed 1e3"}) {
    auto r = RunCommand(std::string(TRIAX_CLI_PATH) + " --server 127.0.0.1:1 " + cmd);
    EXPECT_NE(r.rc, 0) << cmd;
    EXPECT_NE(r.out.find("--seed: '"), std::string::npos) << cmd << ": " << r.out;
    EXPECT_NE(r.out.find("is not a whole number in [0, 18446744073709551615]"), std::string::npos)
        << r.out;
  }
}

TEST_F(FaultE2eTest, TheDatabaseIsOwnerOnlyAndAReadableTokenFileIsWarnedAbout) {
  { std::ofstream(dir_ + "/token") << "tok-123456\n"; }
  fs::permissions(dir_ + "/token", fs::perms::owner_read | fs::perms::owner_write |
                                       fs::perms::group_read | fs::perms::others_read);
  StartDaemon({"--token-file", dir_ + "/token"});
  std::string id;
  {
    grpc::ClientContext ctx;
    ctx.AddMetadata("authorization", "Bearer tok-123456");
    v1::SubmitJobRequest req;
    *req.mutable_spec() = Tiny();
    v1::SubmitJobResponse resp;
    ASSERT_TRUE(stub_->SubmitJob(&ctx, req, &resp).ok());
  }
  for (const std::string& f :
       std::vector<std::string>{db_, db_ + "-wal", db_ + "-shm", db_ + ".lock"}) {
    struct stat st {};
    ASSERT_EQ(stat(f.c_str(), &st), 0) << f;
    EXPECT_EQ(st.st_mode & 0777, 0600u) << f;
  }
  EXPECT_NE(Log().find("is readable by group or others (mode 0644)"), std::string::npos) << Log();
}

// A job's physics, for comparing runs (the name and campaign do not enter it).
std::string PhysicsKey(const v1::JobSpec& s) {
  v1::JobSpec k = s;
  k.clear_name();
  k.clear_campaign_id();
  k.clear_priority();
  return k.SerializeAsString();
}

// A result without its wall times (the only fields a resume may change).
std::string Physics(v1::JobResult r) {
  r.clear_wall_time_s();
  r.mutable_compaction()->clear_wall_time_s();
  r.mutable_shear()->clear_wall_time_s();
  return r.SerializeAsString();
}

TEST_F(FaultE2eTest, ChaosKillNineAtRandomMomentsLosesNothingAndChangesNoResult) {
  std::mt19937 rng(20261216);  // seeded: the same kill schedule every run
  constexpr int kRounds = 24;
  constexpr int kMaxLoneJobs = 24;
  constexpr int kMaxCampaigns = 5;
  std::mutex mu;
  std::vector<std::string> acked;  // every acknowledged job id
  std::vector<std::string> cancelled;
  int lone = 0, campaigns = 0;
  const auto t0 = std::chrono::steady_clock::now();
  for (int round = 0; round < kRounds; ++round) {
    SCOPED_TRACE("round " + std::to_string(round));
    StartDaemon();
    std::atomic<bool> dead{false};
    const unsigned action_seed = rng();
    std::thread actor([&, action_seed] {
      std::mt19937 r(action_seed);
      while (!dead.load()) {
        const int what = static_cast<int>(r() % 10);
        grpc::ClientContext ctx;
        ctx.set_deadline(std::chrono::system_clock::now() + 2s);
        if (what < 4 && lone < kMaxLoneJobs) {
          // Long enough (~0.3 s) to be killed while running and checkpointing.
          v1::SubmitJobRequest req;
          *req.mutable_spec() = Tiny("lone", 0.15);
          req.mutable_spec()->set_num_clumps(60);
          req.mutable_spec()->set_seed(1 + r() % 3);
          v1::SubmitJobResponse resp;
          if (stub_->SubmitJob(&ctx, req, &resp).ok()) {
            std::lock_guard lock(mu);
            acked.push_back(resp.id());
            ++lone;
          }
        } else if (what < 5 && campaigns < kMaxCampaigns) {
          v1::SubmitCampaignRequest req;
          req.set_name("chaos");
          *req.mutable_base() = Tiny();
          auto* a = req.add_axes();
          a->set_field("confining_pressure_pa");
          for (double p : {50e3, 100e3, 200e3}) a->add_values(p);
          v1::SubmitCampaignResponse resp;
          if (stub_->SubmitCampaign(&ctx, req, &resp).ok()) {
            std::lock_guard lock(mu);
            acked.insert(acked.end(), resp.job_ids().begin(), resp.job_ids().end());
            ++campaigns;
          }
        } else if (what < 6) {
          std::string victim;
          {
            std::lock_guard lock(mu);
            if (!acked.empty()) victim = acked[r() % acked.size()];
          }
          if (!victim.empty()) {
            v1::CancelJobRequest req;
            req.set_id(victim);
            v1::Job j;
            if (stub_->CancelJob(&ctx, req, &j).ok()) {
              std::lock_guard lock(mu);
              cancelled.push_back(victim);
            }
          }
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(10 + r() % 60));
      }
    });
    std::this_thread::sleep_for(std::chrono::milliseconds(30 + rng() % 400));
    daemon_->Signal(SIGKILL);
    EXPECT_EQ(daemon_->Wait(), 128 + SIGKILL);
    dead = true;
    actor.join();
  }
  // The last start runs everything to its end.
  StartDaemon();
  std::map<std::string, std::vector<v1::Job>> by_physics;
  for (const std::string& id : acked) {
    grpc::ClientContext ctx;
    v1::GetJobRequest req;
    req.set_id(id);
    v1::Job j;
    const grpc::Status got = stub_->GetJob(&ctx, req, &j);
    ASSERT_TRUE(got.ok()) << "acknowledged job lost: " << id << " (GetJob: code "
                          << got.error_code() << ", " << got.error_message() << ")";
    j = WaitFinal(id, 90s);
    ASSERT_GE(j.state(), v1::JOB_STATE_COMPLETED) << id;
    const auto samples = Samples(id);
    ASSERT_EQ(static_cast<int64_t>(samples.size()), j.num_samples()) << id;
    for (size_t k = 0; k < samples.size(); ++k)
      ASSERT_EQ(samples[k].seq(), static_cast<int64_t>(k)) << id << ": a seq gap or duplicate";
    if (j.state() != v1::JOB_STATE_CANCELLED) by_physics[PhysicsKey(j.spec())].push_back(j);
  }
  EXPECT_GE(acked.size(), 20u);
  // Each distinct job again, uninterrupted: the interrupted ones must equal it.
  int compared = 0;
  for (const auto& [key, jobs] : by_physics) {
    v1::JobSpec spec;
    ASSERT_TRUE(spec.ParseFromString(key));
    std::string ref_id;
    ASSERT_TRUE(Submit(spec, &ref_id).ok());
    const v1::Job ref = WaitFinal(ref_id);
    const auto ref_samples = Samples(ref_id);
    for (const v1::Job& j : jobs) {
      SCOPED_TRACE(j.id());
      EXPECT_EQ(j.state(), ref.state()) << j.error() << " vs " << ref.error();
      EXPECT_EQ(Physics(j.result()), Physics(ref.result()));
      const auto samples = Samples(j.id());
      ASSERT_EQ(samples.size(), ref_samples.size());
      for (size_t k = 0; k < samples.size(); ++k) {
        v1::Sample a = samples[k], b = ref_samples[k];
        a.clear_wall_time_s();
        b.clear_wall_time_s();
        ASSERT_EQ(a.SerializeAsString(), b.SerializeAsString()) << "sample " << k;
      }
      ++compared;
    }
  }
  EXPECT_GT(compared, 10);
  daemon_->Signal(SIGTERM);
  EXPECT_EQ(daemon_->Wait(), 0);
  sqlite3* db = nullptr;
  ASSERT_EQ(sqlite3_open(db_.c_str(), &db), SQLITE_OK);
  sqlite3_stmt* st = nullptr;
  ASSERT_EQ(sqlite3_prepare_v2(db, "PRAGMA integrity_check", -1, &st, nullptr), SQLITE_OK);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  EXPECT_STREQ(reinterpret_cast<const char*>(sqlite3_column_text(st, 0)), "ok");
  sqlite3_finalize(st);
  // Finished jobs keep no checkpoint.
  ASSERT_EQ(sqlite3_prepare_v2(db,
                               "SELECT COUNT(*) FROM checkpoints c JOIN jobs j USING(job_order) "
                               "WHERE j.state NOT IN (1, 2)",
                               -1, &st, nullptr),
            SQLITE_OK);
  ASSERT_EQ(sqlite3_step(st), SQLITE_ROW);
  EXPECT_EQ(sqlite3_column_int(st, 0), 0);
  sqlite3_finalize(st);
  sqlite3_close(db);
  const double took = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  std::printf(
      "chaos: %d kills, %zu acknowledged jobs (%zu cancel calls), %d compared with "
      "uninterrupted runs, %.1f s\n",
      kRounds, acked.size(), cancelled.size(), compared, took);
  EXPECT_LT(took, 120.0);
}

}  // namespace
}  // namespace triax
