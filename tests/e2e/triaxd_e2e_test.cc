// End to end: a real triaxd process on an ephemeral 127.0.0.1 port with a temporary
// database, driven through gRPC and the `triax` CLI. Specs are tiny (N 30, I_n 5e-3,
// stop strain 0.05-0.1) and timeouts generous (60 s) so the real runner fits too.
#include <google/protobuf/util/json_util.h>
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>

#include <cctype>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <set>
#include <sstream>
#include <thread>

#include "testutil/job_wait.h"
#include "testutil/triaxd_process.h"
#include "triax/v1/json.h"
#include "triax/v1/triax.grpc.pb.h"

namespace triax {
namespace {

using namespace std::chrono_literals;
using testutil::RunCommand;
using testutil::TriaxdProcess;

constexpr auto kJobTimeout = 60s;

class E2eTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "/e2e_" +
           ::testing::UnitTest::GetInstance()->current_test_info()->name();
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    db_ = dir_ + "/triax.db";
  }

  void StartDaemon(std::vector<std::string> extra = {}) {
    std::vector<std::string> args = {
        "--listen", "127.0.0.1:0",      "--db", db_, "--workers", "1", "--checkpoint-interval",
        "0.2",      "--flush-interval", "0.05"};
    args.insert(args.end(), extra.begin(), extra.end());
    daemon_ = TriaxdProcess::Start(TRIAXD_PATH, args, dir_ + "/triaxd.log");
    ASSERT_TRUE(daemon_) << "triaxd did not start; log: " << Log();
    stub_ = v1::Triax::NewStub(
        grpc::CreateChannel(daemon_->address(), grpc::InsecureChannelCredentials()));
  }

  std::string Log() { return testutil::ReadFile(dir_ + "/triaxd.log"); }

  std::string Cli(const std::string& args, int* rc = nullptr) {
    auto r =
        RunCommand(std::string(TRIAX_CLI_PATH) + " --server " + daemon_->address() + " " + args);
    if (rc) *rc = r.rc;
    return r.out;
  }

  // A real test that takes ~0.1 s (N 30, I_n 5e-3: faster shear makes the lateral servo lose
  // P_c and the job fail SERVO_STALLED, as it should).
  static v1::JobSpec Tiny(double stop_strain = 0.05, const std::string& name = "") {
    v1::JobSpec s;
    s.set_name(name);
    s.set_num_clumps(30);
    s.mutable_shear()->set_inertial_number(5e-3);
    s.mutable_shear()->set_stop_strain(stop_strain);
    return s;
  }
  // Long enough (~1-3 s) to be killed or stopped while running with samples stored.
  static v1::JobSpec Medium(const std::string& name = "") {
    v1::JobSpec s = Tiny(0.4, name);
    s.set_num_clumps(200);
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

  v1::Job Get(const std::string& id, grpc::Status* out = nullptr) {
    return testutil::GetJob(*stub_, id, out);
  }

  // Polls the job until it is in `want` or `limit` passes; returns the last state seen.
  v1::JobState WaitState(const std::string& id, v1::JobState want,
                         std::chrono::milliseconds limit) {
    const auto end = std::chrono::steady_clock::now() + limit;
    v1::JobState now = Get(id).state();
    while (now != want && std::chrono::steady_clock::now() < end) {
      std::this_thread::sleep_for(5ms);
      now = Get(id).state();
    }
    return now;
  }

  v1::Job WaitFinal(const std::string& id) {
    return testutil::WaitFinalJob(*stub_, id, kJobTimeout);
  }

  std::vector<v1::Sample> Samples(const std::string& id) {
    grpc::ClientContext ctx;
    v1::GetSamplesRequest req;
    req.set_id(id);
    v1::GetSamplesResponse resp;
    EXPECT_TRUE(stub_->GetSamples(&ctx, req, &resp).ok());
    return {resp.samples().begin(), resp.samples().end()};
  }

  // Every event of a watch, as text (sample seq and values, job states).
  std::vector<std::string> Watch(const std::string& id) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + kJobTimeout);
    v1::WatchJobRequest req;
    req.set_id(id);
    auto reader = stub_->WatchJob(&ctx, req);
    std::vector<std::string> ev;
    v1::WatchEvent e;
    while (reader->Read(&e)) {
      if (e.has_sample()) {
        v1::Sample s = e.sample();
        s.clear_wall_time_s();
        std::string text = "S";
        text += s.SerializeAsString();
        ev.push_back(std::move(text));
      } else {
        std::string text = "J";
        text += v1::JobState_Name(e.job().state());
        ev.push_back(std::move(text));
      }
    }
    EXPECT_TRUE(reader->Finish().ok());
    return ev;
  }

  static void ExpectContinuous(const std::vector<v1::Sample>& s) {
    ASSERT_FALSE(s.empty());
    for (size_t i = 0; i < s.size(); ++i) ASSERT_EQ(s[i].seq(), static_cast<int64_t>(i));
  }

  static std::vector<std::string> SampleEvents(const std::vector<std::string>& ev) {
    std::vector<std::string> out;
    for (const auto& e : ev)
      if (e[0] == 'S') out.push_back(e);
    return out;
  }

  std::string dir_, db_;
  std::unique_ptr<TriaxdProcess> daemon_;
  std::unique_ptr<v1::Triax::Stub> stub_;
};

TEST_F(E2eTest, SubmitWatchCompletedWithResultAndSamplesStored) {
  StartDaemon();
  const std::string id = Submit(Tiny());
  std::vector<std::string> early;
  std::thread t([&] { early = Watch(id); });
  v1::Job j = WaitFinal(id);
  t.join();
  EXPECT_EQ(j.state(), v1::JOB_STATE_COMPLETED) << j.error();
  EXPECT_GT(j.result().steps(), 0);
  auto samples = Samples(id);
  ExpectContinuous(samples);
  EXPECT_EQ(static_cast<int64_t>(samples.size()), j.num_samples());
  ASSERT_FALSE(early.empty());
  EXPECT_EQ(early.front()[0], 'J');
  EXPECT_EQ(early.back(), "JJOB_STATE_COMPLETED");
  EXPECT_EQ(SampleEvents(early).size(), samples.size());
  // A late watcher gets the same sequence of samples.
  EXPECT_EQ(SampleEvents(Watch(id)), SampleEvents(early));

  // The CLI: show --json, export, list, plot.
  int rc;
  std::string out = Cli("show " + id + " --json", &rc);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("\"id\":\"" + id + "\""), std::string::npos);
  EXPECT_NE(out.find("\"state\":\"JOB_STATE_COMPLETED\""), std::string::npos);
  EXPECT_NE(out.find("\"result\":{"), std::string::npos);
  EXPECT_NE(out.find("\"num_clumps\":30"), std::string::npos);
  EXPECT_NE(out.find("\"q_crit_pa\""), std::string::npos);
  out = Cli("export " + id + " --format csv", &rc);
  ASSERT_EQ(rc, 0);
  EXPECT_EQ(std::count(out.begin(), out.end(), '\n'), static_cast<long>(samples.size()) + 1);
  EXPECT_EQ(out.rfind("seq,phase,step,", 0), 0u);
  out = Cli("export " + id + " --format json -o " + dir_ + "/x.json", &rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_GT(std::filesystem::file_size(dir_ + "/x.json"), 100u);
  out = Cli("list", &rc);
  EXPECT_EQ(rc, 0);
  EXPECT_NE(out.find(id), std::string::npos);
  {  // the table's header: short, to fit 80 columns (client/list.cc)
    std::istringstream header(out.substr(0, out.find('\n')));
    std::vector<std::string> names{std::istream_iterator<std::string>(header), {}};
    EXPECT_EQ(names, (std::vector<std::string>{"id", "state", "N", "P_c[kPa]", "phase", "progress",
                                               "eta", "name"}))
        << out;
    EXPECT_NE(out.find("COMPLETED"), std::string::npos) << out;
    EXPECT_NE(out.find("100.0%"), std::string::npos) << out;
  }
  out = Cli("show " + id, &rc);
  EXPECT_EQ(rc, 0) << out;
  for (const char* line : {"\nconfining_pressure_pa ", "\nprogress ", "\nq_crit_pa ", "\ne0 ",
                           "\nshear.critical_strain_min "})
    EXPECT_NE(out.find(line), std::string::npos) << line << " in\n" << out;
  // The protocol it runs with, grouped, with units: what the test set (I_n 5e-3, stop strain
  // 0.05) and the defaults (phi_comp, the servo's speed cap) alike.
  {
    const size_t proto = out.find("\nprotocol (the resolved spec");
    ASSERT_NE(proto, std::string::npos) << out;
    const size_t comp = out.find("\n  compaction\n", proto), shear = out.find("\n  shear\n", proto);
    ASSERT_NE(comp, std::string::npos) << out;
    ASSERT_NE(shear, std::string::npos) << out;
    auto group = [&](size_t at) {  // to the next line indented by less than a field
      size_t end = at + 1;
      do end = out.find('\n', end + 1);
      while (end != std::string::npos && out.compare(end, 5, "\n    ") == 0);
      return out.substr(at, end == std::string::npos ? std::string::npos : end + 1 - at);
    };
    const std::string c = group(comp), sh = group(shear);
    EXPECT_NE(c.find("friction_deg "), std::string::npos) << c;
    EXPECT_NE(c.find(" deg\n"), std::string::npos) << c;
    EXPECT_NE(c.find(" m/s\n"), std::string::npos) << c;  // max_wall_speed_m_s
    EXPECT_NE(sh.find("    inertial_number "), std::string::npos) << sh;
    EXPECT_NE(sh.find("  0.005\n"), std::string::npos) << sh;
    EXPECT_NE(sh.find("    stop_strain "), std::string::npos) << sh;
    EXPECT_NE(sh.find("  0.05\n"), std::string::npos) << sh;
    EXPECT_NE(out.find("\n  numerics\n", proto), std::string::npos) << out;
    EXPECT_NE(out.find("    particle_particle.friction_deg_min ", proto), std::string::npos);
    EXPECT_NE(out.find(" N/m\n", proto), std::string::npos) << out;  // k_n_n_per_m
  }
  if (RunCommand("command -v gnuplot").rc == 0) {
    for (const char* ext : {".png", ".svg"}) {
      const std::string f = dir_ + "/plot" + ext;
      out = Cli("plot " + id + " -o " + f, &rc);
      EXPECT_EQ(rc, 0) << out;
      EXPECT_TRUE(std::filesystem::exists(f) && std::filesystem::file_size(f) > 1000) << f;
    }
  }
}

TEST_F(E2eTest, FiftyConcurrentWatchersGetIdenticalSequences) {
  StartDaemon();
  const std::string id = Submit(Tiny(0.1));
  constexpr int kWatchers = 50;
  std::vector<std::vector<std::string>> got(kWatchers);
  std::vector<std::thread> threads;
  for (int w = 0; w < kWatchers; ++w) {
    threads.emplace_back([&, w] {
      if (w % 5 == 4)
        std::this_thread::sleep_for(std::chrono::milliseconds(20 * w));  // some join late
      got[w] = Watch(id);
    });
  }
  for (auto& t : threads) t.join();
  const auto samples = Samples(id);
  ExpectContinuous(samples);
  const auto reference = SampleEvents(got[0]);
  EXPECT_EQ(reference.size(), samples.size());
  for (int w = 0; w < kWatchers; ++w) {
    SCOPED_TRACE(w);
    EXPECT_EQ(SampleEvents(got[w]), reference);
    ASSERT_FALSE(got[w].empty());
    EXPECT_EQ(got[w].back(), "JJOB_STATE_COMPLETED");
  }
}

TEST_F(E2eTest, CliSubmitWatchAndErrors) {
  StartDaemon();
  int rc;
  std::string out =
      Cli("submit --clumps 30 --inertial-number 0.05 --stop-strain 0.05 --watch", &rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("COMPLETED"), std::string::npos) << out;
  // Rejected requests: the server's message, non-zero exit, nothing stored.
  out = Cli("submit --clumps 0", &rc);
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("INVALID_ARGUMENT"), std::string::npos) << out;
  EXPECT_NE(out.find("num_clumps: 0 is outside [1, 200000]"), std::string::npos) << out;
  // Several bad fields: each on its own line, from the status details (google.rpc.BadRequest).
  out = Cli("submit --clumps 0 --stop-strain 2", &rc);
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("INVALID_ARGUMENT: 2 fields are invalid:\n"), std::string::npos) << out;
  EXPECT_NE(out.find("\n  num_clumps: 0 is outside [1, 200000]\n"), std::string::npos) << out;
  EXPECT_NE(out.find("\n  shear.stop_strain: 2 is outside (0, 1.5]\n"), std::string::npos) << out;
  { std::ofstream(dir_ + "/bad.json") << "{\"num_clumps\": 30, \"shear\": {"; }
  out = Cli("submit " + dir_ + "/bad.json", &rc);
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("not a valid job spec"), std::string::npos) << out;
  { std::ofstream(dir_ + "/unknown.json") << "{\"num_clumps\": 30, \"no_such_field\": 1}"; }
  out = Cli("submit " + dir_ + "/unknown.json", &rc);
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("no_such_field"), std::string::npos) << out;
  {
    std::ofstream(dir_ + "/good.json")
        << "{\"name\": \"from-file\", \"num_clumps\": 30, \"shear\": {\"inertial_number\": 0.05, "
           "\"stop_strain\": 0.05}}";
  }
  out = Cli("submit " + dir_ + "/good.json", &rc);
  EXPECT_EQ(rc, 0) << out;
  // --dry-run: the resolved spec (defaults filled in), validated, nothing stored.
  out = Cli("submit --dry-run --clumps 30 --material-contact-model hertz-mindlin", &rc);
  EXPECT_EQ(rc, 0) << out;
  for (const char* part :
       {"\"num_clumps\": 30", "\"contact_model\": \"CONTACT_MODEL_HERTZ_MINDLIN\"",
        "\"time_step_factor\": 0.3", "\"stop_strain\": 0.8", "--dry-run: nothing submitted"})
    EXPECT_NE(out.find(part), std::string::npos) << part << " in\n" << out;
  out = Cli("submit --dry-run --clumps 0", &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("num_clumps: 0 is outside [1, 200000]"), std::string::npos) << out;
  // A file and the flags, one rule: an enum as the flag spells it, no camelCase key, no
  // trailing comma.
  {
    std::ofstream(dir_ + "/hertz.json")
        << R"({"num_clumps": 30, "material": {"contact_model": "hertz-mindlin"}})";
  }
  out = Cli("submit --dry-run " + dir_ + "/hertz.json", &rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("CONTACT_MODEL_HERTZ_MINDLIN"), std::string::npos) << out;
  { std::ofstream(dir_ + "/camel.json") << R"({"numClumps": 30})"; }
  out = Cli("submit " + dir_ + "/camel.json", &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("numClumps: not a field name; write num_clumps"), std::string::npos) << out;
  { std::ofstream(dir_ + "/comma.json") << "{\"num_clumps\": 30,\n}"; }
  out = Cli("submit " + dir_ + "/comma.json", &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("line 1: a trailing comma before '}'"), std::string::npos) << out;
  // A bare submit queues the study's full test: it says so first (here to a server that is
  // not there, so that nothing is queued).
  auto bare = RunCommand(std::string(TRIAX_CLI_PATH) + " --server 127.0.0.1:1 submit");
  EXPECT_NE(bare.rc, 0);
  EXPECT_NE(bare.out.find("submitting the study's full test, N = 7500 clumps at P_c = 100 kPa"),
            std::string::npos)
      << bare.out;
  EXPECT_LT(bare.out.find("full test"), bare.out.find("cannot reach triaxd")) << bare.out;
  out = Cli("submit --clumps 30 --dry-run", &rc);
  EXPECT_EQ(out.find("full test"), std::string::npos) << out;  // flags given: no note
  out = Cli("show j-doesnotexist", &rc);
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("NOT_FOUND"), std::string::npos) << out;
  out = Cli("list --json", &rc);
  EXPECT_EQ(std::count(out.begin(), out.end(), '{') > 0, true);
  // Exactly two jobs were stored: the --watch one and good.json.
  grpc::ClientContext ctx;
  v1::ListJobsResponse list;
  ASSERT_TRUE(stub_->ListJobs(&ctx, v1::ListJobsRequest(), &list).ok());
  EXPECT_EQ(list.jobs_size(), 2);
}

TEST_F(E2eTest, KillNineThenRestartLosesNoAcknowledgedJobAndResumes) {
  StartDaemon();
  std::vector<std::string> ids = {Submit(Medium("a")), Submit(Tiny(0.1, "b")),
                                  Submit(Tiny(0.05, "c"))};
  // Kill it while the first job is running with samples stored.
  const auto end = std::chrono::steady_clock::now() + kJobTimeout;
  while (std::chrono::steady_clock::now() < end && Get(ids[0]).num_samples() < 15)
    std::this_thread::sleep_for(5ms);
  const v1::Job before = Get(ids[0]);
  daemon_->Signal(SIGKILL);
  EXPECT_EQ(daemon_->Wait(), 128 + SIGKILL);
  StartDaemon();
  for (const auto& id : ids) {
    grpc::Status st;
    Get(id, &st);
    ASSERT_TRUE(st.ok()) << "acknowledged job lost: " << id;
  }
  for (const auto& id : ids) {
    v1::Job j = WaitFinal(id);
    EXPECT_EQ(j.state(), v1::JOB_STATE_COMPLETED) << id << ": " << j.error();
    auto s = Samples(id);
    ExpectContinuous(s);
    EXPECT_EQ(static_cast<int64_t>(s.size()), j.num_samples());
  }
  EXPECT_GE(Get(ids[0]).num_samples(), before.num_samples());
  EXPECT_NE(Log().find("resum"), std::string::npos);
}

TEST_F(E2eTest, SigtermCheckpointsAndRestartResumes) {
  StartDaemon();
  const std::string id = Submit(Medium());
  const auto end = std::chrono::steady_clock::now() + kJobTimeout;
  while (std::chrono::steady_clock::now() < end && Get(id).num_samples() < 10)
    std::this_thread::sleep_for(5ms);
  ASSERT_EQ(Get(id).state(), v1::JOB_STATE_RUNNING);
  daemon_->Signal(SIGTERM);
  EXPECT_EQ(daemon_->Wait(), 0);
  EXPECT_NE(Log().find("resumes on the next start"), std::string::npos) << Log();
  StartDaemon();
  v1::Job j = WaitFinal(id);
  EXPECT_EQ(j.state(), v1::JOB_STATE_COMPLETED);
  ExpectContinuous(Samples(id));
}

TEST_F(E2eTest, CancelQueuedAndRunning) {
  StartDaemon();
  v1::JobSpec slow = Medium("slow");  // long enough to be cancelled while running
  slow.mutable_shear()->set_inertial_number(2e-4);
  slow.mutable_shear()->set_stop_strain(1.5);
  const std::string running = Submit(slow);
  const std::string queued = Submit(Tiny());
  const auto end = std::chrono::steady_clock::now() + kJobTimeout;
  while (std::chrono::steady_clock::now() < end && Get(running).state() != v1::JOB_STATE_RUNNING)
    std::this_thread::sleep_for(5ms);
  int rc;
  std::string out = Cli("cancel " + queued, &rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("CANCELLED"), std::string::npos) << out;
  {
    // Timed on the RPC itself (a CLI process start can take long on a loaded machine).
    const auto t0 = std::chrono::steady_clock::now();
    grpc::ClientContext ctx;
    v1::CancelJobRequest req;
    req.set_id(running);
    v1::Job j;
    ASSERT_TRUE(stub_->CancelJob(&ctx, req, &j).ok());
    EXPECT_LT(std::chrono::steady_clock::now() - t0, 300ms);  // it does not wait for the end
    EXPECT_TRUE(j.state() == v1::JOB_STATE_RUNNING || j.state() == v1::JOB_STATE_CANCELLED)
        << v1::JobState_Name(j.state());
    EXPECT_EQ(WaitState(running, v1::JOB_STATE_CANCELLED, 1000ms), v1::JOB_STATE_CANCELLED);
  }
  out = Cli("cancel " + running, &rc);
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("FAILED_PRECONDITION"), std::string::npos) << out;
  // The worker is free: a new job completes.
  EXPECT_EQ(WaitFinal(Submit(Tiny())).state(), v1::JOB_STATE_COMPLETED);
}

// The largest job (200,000 clumps) cancelled during its set-up (generation ~1.3 s here) and
// during its first steps: the rpc answers at once and the job is CANCELLED within ~1 s (it
// took 3.5-6.3 s: generation did not poll the stop, and a 59 MB checkpoint was encoded and
// stored for a job about to be deleted).
TEST_F(E2eTest, CancelOfTheLargestJobIsPrompt) {
  StartDaemon();
  v1::JobSpec big;
  big.set_num_clumps(200000);
  for (auto after : {0ms, 2500ms}) {
    const std::string id = Submit(big);
    ASSERT_EQ(WaitState(id, v1::JOB_STATE_RUNNING, 10000ms), v1::JOB_STATE_RUNNING);
    std::this_thread::sleep_for(after);
    const auto t0 = std::chrono::steady_clock::now();
    grpc::ClientContext ctx;
    v1::CancelJobRequest req;
    req.set_id(id);
    v1::Job j;
    ASSERT_TRUE(stub_->CancelJob(&ctx, req, &j).ok());
    EXPECT_LT(std::chrono::steady_clock::now() - t0, 300ms) << after.count();
    EXPECT_EQ(WaitState(id, v1::JOB_STATE_CANCELLED, 1500ms), v1::JOB_STATE_CANCELLED)
        << after.count();
    EXPECT_LT(std::chrono::steady_clock::now() - t0, 1500ms) << after.count();
  }
}

// The browser view's JSON is the one convention (triax/v1/json.h): /api/jobs/ID is byte for
// byte v1::ToJson of the job GetJob returns, and the jobs list holds the same object.
TEST_F(E2eTest, TheBrowserViewsJsonIsTheOneConvention) {
  const std::string port_file = dir_ + "/http.port";
  StartDaemon({"--http-listen", "127.0.0.1:0", "--http-port-file", port_file});
  const std::string id = Submit(Tiny(0.05, "browser json"));
  ASSERT_EQ(WaitFinal(id).state(), v1::JOB_STATE_COMPLETED);
  std::string port;
  for (int i = 0; i < 500 && port.empty(); ++i) {
    port = testutil::ReadFile(port_file);
    if (port.empty()) std::this_thread::sleep_for(10ms);
  }
  while (!port.empty() && std::isspace(static_cast<unsigned char>(port.back()))) port.pop_back();
  ASSERT_FALSE(port.empty());
  const std::string base = "http://127.0.0.1:" + port;
  auto job = RunCommand("curl -s " + base + "/api/jobs/" + id);
  ASSERT_EQ(job.rc, 0) << job.out;
  const std::string want = v1::ToJson(Get(id));
  EXPECT_EQ(job.out, want);
  auto list = RunCommand("curl -s " + base + "/api/jobs");
  ASSERT_EQ(list.rc, 0) << list.out;
  EXPECT_NE(list.out.find(want), std::string::npos) << list.out;
}

// Issue 30, HTTP items 3-5 (loopback only, every loop bounded by curl's --max-time).
TEST_F(E2eTest, TheBrowserViewRefusesRebindingCrossOriginUrlTokensAndTooManyStreams) {
  // 5: the loopback rule parses the address: a name that starts like one is not.
  int status = 0;
  auto refused = TriaxdProcess::Start(TRIAXD_PATH,
                                      {"--listen", "127.0.0.1:0", "--db", dir_ + "/x.db",
                                       "--http-listen", "127.0.0.1.example.com:0"},
                                      dir_ + "/refused.log", &status);
  EXPECT_FALSE(refused);
  EXPECT_EQ(status, 2);
  { std::ofstream(dir_ + "/token") << "tok-http\n"; }
  const std::string port_file = dir_ + "/http.port";
  StartDaemon({"--http-listen", "127.0.0.1:0", "--http-port-file", port_file, "--token-file",
               dir_ + "/token"});
  std::string port;
  for (int i = 0; i < 500 && port.empty(); ++i) {
    port = testutil::ReadFile(port_file);
    if (port.empty()) std::this_thread::sleep_for(10ms);
  }
  while (!port.empty() && std::isspace(static_cast<unsigned char>(port.back()))) port.pop_back();
  ASSERT_FALSE(port.empty());
  const std::string base = "http://127.0.0.1:" + port;
  auto code = [](const std::string& args) {
    auto r = RunCommand("curl -s -o /dev/null -D - --max-time 5 " + args);
    return r.out;
  };
  // 4: a token in the URL is refused (no cookie), even with an empty body.
  std::string h = code("--data '' '" + base + "/login?token=tok-http'");
  EXPECT_NE(h.find(" 400"), std::string::npos) << h;
  EXPECT_EQ(h.find("Set-Cookie"), std::string::npos) << h;
  // A login POST from another site's page is refused; from the view's own page it works.
  h = code("-H 'Origin: http://evil.example' --data token=tok-http " + base + "/login");
  EXPECT_NE(h.find(" 403"), std::string::npos) << h;
  EXPECT_EQ(h.find("Set-Cookie"), std::string::npos) << h;
  h = code("-H 'Origin: " + base + "' --data token=tok-http " + base + "/login");
  EXPECT_NE(h.find(" 303"), std::string::npos) << h;
  EXPECT_NE(h.find("Set-Cookie: triax_token=tok-http"), std::string::npos) << h;
  // 2: a body past the limit is refused before any handler (no 303, no 404).
  auto big = RunCommand(
      "head -c 2000000 /dev/zero | curl -s -o /dev/null -w '%{http_code}' "
      "--max-time 5 --data-binary @- " +
      base + "/login");
  EXPECT_EQ(big.out, "413") << big.out;
  // 3: streams past the cap get 503 at once, and a page and /api/jobs still answer while
  // the others stay open (32 handler threads, 8 kept for pages: 24 streams).
  const std::string auth = "-H 'Authorization: Bearer tok-http' ";
  auto bg = RunCommand("for i in $(seq 30); do curl -sN --max-time 8 " + auth + base +
                       "/api/events/jobs >/dev/null 2>&1 & done; sleep 3; "
                       "curl -s -o /dev/null -w '%{http_code} ' --max-time 3 " +
                       auth + base +
                       "/api/events/jobs; "
                       "curl -s -o /dev/null -w '%{http_code} %{time_total} ' --max-time 3 " +
                       auth + base +
                       "/api/jobs; "
                       "curl -s -o /dev/null -w '%{http_code} %{time_total}' --max-time 3 " +
                       auth + base + "/; wait");
  std::istringstream in(bg.out);
  std::string stream_code, jobs_code, page_code;
  double jobs_s = 99, page_s = 99;
  in >> stream_code >> jobs_code >> jobs_s >> page_code >> page_s;
  EXPECT_EQ(stream_code, "503") << bg.out;
  EXPECT_EQ(jobs_code, "200") << bg.out;
  EXPECT_EQ(page_code, "200") << bg.out;
  EXPECT_LT(jobs_s, 0.2) << bg.out;
  EXPECT_LT(page_s, 0.2) << bg.out;
}

TEST_F(E2eTest, TheLoopbackViewAnswersOnlyToALoopbackHost) {
  const std::string port_file = dir_ + "/http.port";
  StartDaemon({"--http-listen", "127.0.0.1:0", "--http-port-file", port_file});
  std::string port;
  for (int i = 0; i < 500 && port.empty(); ++i) {
    port = testutil::ReadFile(port_file);
    if (port.empty()) std::this_thread::sleep_for(10ms);
  }
  while (!port.empty() && std::isspace(static_cast<unsigned char>(port.back()))) port.pop_back();
  ASSERT_FALSE(port.empty());
  const std::string base = "http://127.0.0.1:" + port;
  // 4: DNS rebinding: another site's name resolving to 127.0.0.1 gets nothing.
  auto r = RunCommand("curl -s -w ' %{http_code}' --max-time 5 -H 'Host: attacker.example' " +
                      base + "/api/jobs");
  EXPECT_NE(r.out.find(" 421"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("[{"), std::string::npos) << r.out;
  for (const std::string& host : {"localhost:" + port, "127.0.0.1:" + port, "[::1]:" + port}) {
    r = RunCommand("curl -s -o /dev/null -w '%{http_code}' --max-time 5 -H 'Host: " + host + "' " +
                   base + "/api/jobs");
    EXPECT_EQ(r.out, "200") << host;
  }
}

TEST_F(E2eTest, OneDaemonPerDatabase) {
  StartDaemon();
  int status = 0;
  auto second = TriaxdProcess::Start(TRIAXD_PATH, {"--listen", "127.0.0.1:0", "--db", db_},
                                     dir_ + "/second.log", &status);
  EXPECT_FALSE(second);
  EXPECT_EQ(status, 1);
  // The first one is unaffected.
  EXPECT_EQ(WaitFinal(Submit(Tiny())).state(), v1::JOB_STATE_COMPLETED);
}

TEST_F(E2eTest, NonLoopbackNeedsATokenFile) {
  int status = 0;
  auto d = TriaxdProcess::Start(TRIAXD_PATH, {"--listen", "0.0.0.0:0", "--db", db_},
                                dir_ + "/triaxd.log", &status);
  EXPECT_FALSE(d);
  EXPECT_EQ(status, 2);
  EXPECT_FALSE(std::filesystem::exists(db_));  // refused before touching anything
  // With a token file every call needs the token (checked here on loopback: no traffic
  // leaves the machine in tests).
  { std::ofstream(dir_ + "/token") << "tok-123456\n"; }
  StartDaemon({"--token-file", dir_ + "/token"});
  int rc;
  std::string out = Cli("list", &rc);
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("UNAUTHENTICATED"), std::string::npos) << out;
  out = Cli("--token wrong list", &rc);
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("UNAUTHENTICATED"), std::string::npos) << out;
  out = Cli("--token tok-123456 info --json", &rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("\"workers\":1"), std::string::npos) << out;
  auto r = RunCommand("TRIAX_TOKEN=tok-123456 " + std::string(TRIAX_CLI_PATH) + " --server " +
                      daemon_->address() + " list");
  EXPECT_EQ(r.rc, 0) << r.out;
}

TEST_F(E2eTest, TlsWithTokenOffTheDefaults) {
  if (RunCommand("command -v openssl").rc != 0) GTEST_SKIP() << "no openssl to make a certificate";
  auto r = RunCommand(
      "openssl req -x509 -newkey rsa:2048 -nodes -days 1 -subj /CN=localhost "
      "-addext subjectAltName=DNS:localhost,IP:127.0.0.1 -keyout " +
      dir_ + "/key.pem -out " + dir_ + "/cert.pem");
  ASSERT_EQ(r.rc, 0) << r.out;
  { std::ofstream(dir_ + "/token") << "tls-token\n"; }
  StartDaemon({"--tls-cert", dir_ + "/cert.pem", "--tls-key", dir_ + "/key.pem", "--token-file",
               dir_ + "/token"});
  const std::string cli = std::string(TRIAX_CLI_PATH) + " --server " + daemon_->address() +
                          " --ca-file " + dir_ + "/cert.pem";
  r = RunCommand(cli + " --token tls-token info --json");
  EXPECT_EQ(r.rc, 0) << r.out;
  EXPECT_NE(r.out.find("\"version\""), std::string::npos) << r.out;
  r = RunCommand(cli + " info");
  EXPECT_NE(r.rc, 0);
  EXPECT_NE(r.out.find("UNAUTHENTICATED"), std::string::npos) << r.out;
  // A plaintext client cannot talk to a TLS daemon.
  r = RunCommand(std::string(TRIAX_CLI_PATH) + " --server " + daemon_->address() +
                 " --token tls-token info");
  EXPECT_NE(r.rc, 0);
}

TEST_F(E2eTest, CampaignSubmitShowAndCslAnalysis) {
  StartDaemon();
  v1::SubmitCampaignRequest req;
  req.set_name("mini");
  *req.mutable_base() = Tiny(0.05);
  auto* a = req.add_axes();
  a->set_field("confining_pressure_pa");
  for (double pc : {1e3, 2e3, 50e3, 100e3}) a->add_values(pc);
  v1::SubmitCampaignResponse resp;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub_->SubmitCampaign(&ctx, req, &resp).ok());
  }
  ASSERT_EQ(resp.job_ids_size(), 4);
  for (const std::string& id : resp.job_ids()) {
    v1::Job j = WaitFinal(id);
    EXPECT_EQ(j.state(), v1::JOB_STATE_COMPLETED) << j.error();
    EXPECT_EQ(j.spec().campaign_id(), resp.id());
  }
  int rc = 0;
  std::string out = Cli("campaign show " + resp.id(), &rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("4/4 completed"), std::string::npos) << out;
  out = Cli("analyze csl --campaign " + resp.id() + " --json", &rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("\"n\":2"), std::string::npos) << out;       // analysis.proto's report
  EXPECT_EQ(out.find("\"ok\":false"), std::string::npos) << out;  // 2 points in each range
  out = Cli("campaign submit s7", &rc);
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("INVALID_ARGUMENT"), std::string::npos) << out;
}

TEST_F(E2eTest, CampaignSurvivesKillNineAndTheCliFollowsListsAndCancels) {
  StartDaemon();
  // A campaign from a JSON file, with an override from the command line.
  v1::SubmitCampaignRequest req;
  *req.mutable_base() = Medium();
  auto* a = req.add_axes();
  a->set_field("seed");
  for (double s : {1, 2, 3}) a->add_values(s);
  std::string json = v1::ToJson(req);  // proto names, as every file the CLI reads
  const std::string file = dir_ + "/campaign.json";
  std::ofstream(file) << json;
  int rc = 0;
  std::string out =
      Cli("campaign submit " + file + " --name survive --set shear.stop_strain=0.3 -q", &rc);
  ASSERT_EQ(rc, 0) << out;
  const auto at = out.find("c-");
  ASSERT_NE(at, std::string::npos) << out;
  const std::string cid = out.substr(at, 14);
  ASSERT_NE(out.find("(3 jobs)"), std::string::npos) << out;
  // Kill the daemon while the first job runs with samples stored.
  v1::ListJobsRequest lr;
  lr.set_campaign_id(cid);
  v1::ListJobsResponse jobs;
  const auto end = std::chrono::steady_clock::now() + kJobTimeout;
  while (std::chrono::steady_clock::now() < end) {
    grpc::ClientContext ctx;
    jobs.Clear();
    ASSERT_TRUE(stub_->ListJobs(&ctx, lr, &jobs).ok());
    ASSERT_EQ(jobs.jobs_size(), 3);
    if (jobs.jobs(0).num_samples() >= 10) break;
    std::this_thread::sleep_for(5ms);
  }
  EXPECT_EQ(jobs.jobs(0).spec().shear().stop_strain(), 0.3);
  daemon_->Signal(SIGKILL);
  EXPECT_EQ(daemon_->Wait(), 128 + SIGKILL);
  StartDaemon();
  // The CLI follows it to the end (a line per job state change).
  out = Cli("campaign watch " + cid, &rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("3/3 completed"), std::string::npos) << out;
  {
    grpc::ClientContext ctx;
    jobs.Clear();
    ASSERT_TRUE(stub_->ListJobs(&ctx, lr, &jobs).ok());
  }
  ASSERT_EQ(jobs.jobs_size(), 3);  // nothing lost, nothing duplicated
  std::set<uint64_t> seeds;
  for (const v1::Job& j : jobs.jobs()) {
    EXPECT_EQ(j.state(), v1::JOB_STATE_COMPLETED) << j.error();
    seeds.insert(j.spec().seed());
    auto smp = Samples(j.id());
    ExpectContinuous(smp);
    EXPECT_EQ(static_cast<int64_t>(smp.size()), j.num_samples());
  }
  EXPECT_EQ(seeds, (std::set<uint64_t>{1, 2, 3}));
  out = Cli("campaign list", &rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find(cid), std::string::npos) << out;
  EXPECT_NE(out.find("DONE"), std::string::npos) << out;
  out = Cli("campaign cancel " + cid + " 2>&1", &rc);
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("FAILED_PRECONDITION"), std::string::npos) << out;

  // A second campaign cancelled while it runs: every job ends CANCELLED, the watch exits 1.
  // Its jobs shear 10x slower than Medium's (I_n 5e-4): with the near list a Medium job can
  // complete inside the 300 ms before the cancel (seen in CI: "1/3 completed, 2 cancelled").
  out = Cli("campaign submit " + file + " --name doomed --set shear.inertial_number=5e-4 -q", &rc);
  ASSERT_EQ(rc, 0) << out;
  const std::string cid2 = out.substr(out.find("c-"), 14);
  std::this_thread::sleep_for(300ms);
  out = Cli("campaign cancel " + cid2, &rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("CANCELLED"), std::string::npos) << out;
  out = Cli("campaign watch " + cid2, &rc);
  EXPECT_EQ(rc, 1) << out;
  EXPECT_NE(out.find("3 cancelled"), std::string::npos) << out;
  out = Cli("campaign show " + cid2 + " --json", &rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("CAMPAIGN_STATE_CANCELLED"), std::string::npos) << out;
  out = Cli("campaign submit " + file + " --set shear.colour=1 2>&1", &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("colour"), std::string::npos) << out;
}

// Particle snapshots end to end: stored by the daemon (ListSnapshots / GetSnapshot), written
// as VTK by `triax export --format vtk`, and byte for byte the same files from `triax run
// --local --snapshots` (same spec, seed and thread count: the same trajectory).
TEST_F(E2eTest, SnapshotsAreStoredExportedAsVtkAndTheSameFromALocalRun) {
  StartDaemon();
  v1::JobSpec spec = Tiny(0.05, "snapshots");
  spec.mutable_sampling()->set_snapshot_strain_interval(0.025);
  spec.mutable_numerics()->set_threads(1);
  const std::string id = Submit(spec);
  ASSERT_EQ(WaitFinal(id).state(), v1::JOB_STATE_COMPLETED) << Log();
  v1::ListSnapshotsResponse list;
  {
    grpc::ClientContext ctx;
    v1::ListSnapshotsRequest req;
    req.set_id(id);
    ASSERT_TRUE(stub_->ListSnapshots(&ctx, req, &list).ok());
  }
  ASSERT_EQ(list.snapshots_size(), 3);  // end of compaction, eps_ax 0.025, end of shear
  EXPECT_EQ(list.snapshots(0).kind(), v1::SNAPSHOT_KIND_COMPACTION_END);
  EXPECT_EQ(list.snapshots(1).kind(), v1::SNAPSHOT_KIND_SHEAR);
  EXPECT_EQ(list.snapshots(2).kind(), v1::SNAPSHOT_KIND_SHEAR_END);
  const std::vector<v1::Sample> samples = Samples(id);
  for (const v1::SnapshotInfo& i : list.snapshots()) {
    ASSERT_LT(i.seq(), static_cast<int64_t>(samples.size()));
    EXPECT_EQ(i.step(), samples[i.seq()].step());
    EXPECT_EQ(i.num_spheres(), 4 * 30);
    EXPECT_GT(i.num_contacts(), 0);
    EXPECT_GT(i.stored_bytes(), 0);
  }
  {
    grpc::ClientContext ctx;
    v1::GetSnapshotRequest req;
    req.set_id(id);
    req.set_seq(list.snapshots(2).seq());
    v1::ParticleSnapshot p;
    ASSERT_TRUE(stub_->GetSnapshot(&ctx, req, &p).ok());
    EXPECT_EQ(p.sphere_radius_m_size(), 120);
    EXPECT_EQ(p.contact_a_size(), list.snapshots(2).num_contacts());
    grpc::ClientContext ctx2;
    req.set_seq(list.snapshots(2).seq() + 1);
    EXPECT_EQ(stub_->GetSnapshot(&ctx2, req, &p).error_code(), grpc::StatusCode::NOT_FOUND);
  }
  int rc = 0;
  std::string out = Cli("export " + id + " --format vtk -o " + dir_ + "/vtk", &rc);
  ASSERT_EQ(rc, 0) << out;
  const std::string pvd = testutil::ReadFile(dir_ + "/vtk/snapshots.pvd");
  int sets = 0;
  for (size_t p = pvd.find("<DataSet"); p != std::string::npos; p = pvd.find("<DataSet", p + 1))
    ++sets;
  EXPECT_EQ(sets, 9) << pvd;
  // A job without snapshots says so.
  const std::string plain = Submit(Tiny(0.05, "no snapshots"));
  ASSERT_EQ(WaitFinal(plain).state(), v1::JOB_STATE_COMPLETED);
  out = Cli("export " + plain + " --format vtk -o " + dir_ + "/none", &rc);
  EXPECT_NE(rc, 0);
  EXPECT_NE(out.find("has no snapshots"), std::string::npos) << out;

  // The same test in this process writes the same files.
  const std::string json = v1::ToJson(spec);  // proto names, as every file the CLI reads
  { std::ofstream(dir_ + "/spec.json") << json; }
  auto local =
      RunCommand(std::string(TRIAX_CLI_PATH) + " run --local " + dir_ +
                 "/spec.json --quiet --out " + dir_ + "/local --snapshots " + dir_ + "/local_vtk");
  ASSERT_EQ(local.rc, 0) << local.out;
  EXPECT_EQ(testutil::ReadFile(dir_ + "/local_vtk/snapshots.pvd"), pvd);
  for (const v1::SnapshotInfo& i : list.snapshots()) {
    char tag[16];
    std::snprintf(tag, sizeof tag, "%06lld", static_cast<long long>(i.seq()));
    for (const char* kind : {"particles_", "contacts_", "walls_"}) {
      const std::string name = std::string(kind) + tag + ".vtp";
      const std::string a = testutil::ReadFile(dir_ + "/vtk/" + name);
      EXPECT_FALSE(a.empty()) << name;
      EXPECT_TRUE(a == testutil::ReadFile(dir_ + "/local_vtk/" + name)) << name;
    }
  }
}

}  // namespace
}  // namespace triax
