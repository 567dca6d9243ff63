// The `triax` CLI against a real triaxd (ephemeral port, temporary database): a late `watch`
// of an ended job, usage errors, pressure units, the one flag vocabulary of submit / run
// --local / campaign --set, --json outputs read back by pandas, CSV from export and from run
// --local, and the SQL view job_summary. Specs are tiny (N 30, I_n 5e-3, stop strain 0.05).
// Every CLI call runs under `timeout` so a hang fails the test instead of blocking it.
#include <google/protobuf/util/json_util.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <filesystem>
#include <fstream>
#include <regex>
#include <sstream>
#include <thread>

#include "testutil/triaxd_process.h"
#include "triax/v1/triax.grpc.pb.h"

namespace triax {
namespace {

using namespace std::chrono_literals;
using testutil::RunCommand;
using testutil::TriaxdProcess;

class CliTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "/cli_e2e_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = dir_ + "/triax.db";
  }

  void StartDaemon() {
    daemon_ = TriaxdProcess::Start(TRIAXD_PATH,
                                   {"--listen", "127.0.0.1:0", "--db", db_, "--workers", "1",
                                    "--checkpoint-interval", "0.2", "--flush-interval", "0.05"},
                                   dir_ + "/triaxd.log");
    ASSERT_TRUE(daemon_) << "triaxd did not start; log: "
                         << testutil::ReadFile(dir_ + "/triaxd.log");
    stub_ = v1::Triax::NewStub(
        grpc::CreateChannel(daemon_->address(), grpc::InsecureChannelCredentials()));
  }

  // `triax ARGS` (stdout and stderr), killed after 30 s (rc 124).
  std::string Cli(const std::string& args, int* rc) {
    std::string server = daemon_ ? " --server " + daemon_->address() : "";
    auto r = RunCommand("timeout 30 " + std::string(TRIAX_CLI_PATH) + server + " " + args);
    *rc = r.rc;
    return r.out;
  }

  static v1::JobSpec Tiny() {
    v1::JobSpec s;
    s.set_num_clumps(30);
    s.mutable_shear()->set_inertial_number(5e-3);
    s.mutable_shear()->set_stop_strain(0.05);
    return s;
  }

  std::string Submit(const v1::JobSpec& spec) {
    grpc::ClientContext ctx;
    v1::SubmitJobRequest req;
    *req.mutable_spec() = spec;
    v1::SubmitJobResponse resp;
    grpc::Status st = stub_->SubmitJob(&ctx, req, &resp);
    EXPECT_TRUE(st.ok()) << st.error_message();
    return resp.id();
  }

  v1::Job WaitFinal(const std::string& id) {
    const auto end = std::chrono::steady_clock::now() + 60s;
    v1::Job j;
    while (std::chrono::steady_clock::now() < end) {
      grpc::ClientContext ctx;
      v1::GetJobRequest req;
      req.set_id(id);
      (void)stub_->GetJob(&ctx, req, &j);
      if (j.state() >= v1::JOB_STATE_COMPLETED) return j;
      std::this_thread::sleep_for(20ms);
    }
    ADD_FAILURE() << "job " << id << " did not finish";
    return j;
  }

  // The seq= values of `watch --lines` output, in order.
  static std::vector<int> Seqs(const std::string& out) {
    std::vector<int> seqs;
    std::regex re("seq=([0-9]+)");
    for (auto it = std::sregex_iterator(out.begin(), out.end(), re); it != std::sregex_iterator();
         ++it)
      seqs.push_back(std::stoi((*it)[1]));
    return seqs;
  }

  std::string dir_, db_;
  std::unique_ptr<TriaxdProcess> daemon_;
  std::unique_ptr<v1::Triax::Stub> stub_;
};

// SPEC §7: a late watcher gets the history first. Before the fix, `watch` of an ended job
// printed nothing and never returned (the server corked its first write).
TEST_F(CliTest, WatchOfAnEndedJobPrintsTheHistoryTheFinalStateAndExits) {
  StartDaemon();
  const std::string id = Submit(Tiny());
  const v1::Job j = WaitFinal(id);
  ASSERT_EQ(j.state(), v1::JOB_STATE_COMPLETED) << j.error();
  ASSERT_GT(j.num_samples(), 5);
  int rc;
  std::string out = Cli("watch " + id + " --lines", &rc);
  EXPECT_EQ(rc, 0) << out;
  std::vector<int> seqs = Seqs(out);
  ASSERT_EQ(static_cast<int64_t>(seqs.size()), j.num_samples()) << out;
  for (size_t i = 0; i < seqs.size(); ++i) EXPECT_EQ(seqs[i], static_cast<int>(i));
  EXPECT_NE(out.find(id + " COMPLETED"), std::string::npos) << out;

  out = Cli("watch " + id + " --lines --from-seq 3", &rc);
  EXPECT_EQ(rc, 0) << out;
  seqs = Seqs(out);
  ASSERT_EQ(static_cast<int64_t>(seqs.size()), j.num_samples() - 3) << out;
  EXPECT_EQ(seqs.front(), 3);
  EXPECT_NE(out.find(id + " COMPLETED"), std::string::npos) << out;

  // FAILED with no sample at all (a supercritical time step fails at once): the final state,
  // the reason, a non-zero exit.
  v1::JobSpec bad = Tiny();
  bad.mutable_numerics()->set_time_step_factor(2.0);
  const std::string fid = Submit(bad);
  const v1::Job f = WaitFinal(fid);
  ASSERT_EQ(f.state(), v1::JOB_STATE_FAILED);
  out = Cli("watch " + fid, &rc);
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find(fid + " FAILED"), std::string::npos) << out;
  EXPECT_NE(out.find("TIME_STEP_TOO_LARGE"), std::string::npos) << out;
}

}  // namespace
}  // namespace triax
