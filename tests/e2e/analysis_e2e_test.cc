// End to end: a tiny campaign (N 60 and 100, I_n 5e-3, stop strain 0.05; ~1 s a job) run by
// a real triaxd, then the Analyze RPC (csl, rve, stability) and `triax analyze` (tables,
// --json, --plot, errors) on its stored results.
#include <grpcpp/grpcpp.h>
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <filesystem>
#include <fstream>
#include <map>
#include <set>
#include <sstream>
#include <thread>

#include "testutil/triaxd_process.h"
#include "triax/v1/triax.grpc.pb.h"

namespace triax {
namespace {

using namespace std::chrono_literals;
using testutil::RunCommand;
using testutil::TriaxdProcess;

class AnalysisE2eTest : public ::testing::Test {
 protected:
  void SetUp() override {
    dir_ = ::testing::TempDir() + "/analysis_e2e";
    std::filesystem::remove_all(dir_);
    std::filesystem::create_directories(dir_);
    daemon_ = TriaxdProcess::Start(
        TRIAXD_PATH, {"--listen", "127.0.0.1:0", "--db", dir_ + "/triax.db", "--workers", "1"},
        dir_ + "/triaxd.log");
    ASSERT_TRUE(daemon_) << "triaxd did not start";
    stub_ = v1::Triax::NewStub(
        grpc::CreateChannel(daemon_->address(), grpc::InsecureChannelCredentials()));
  }

  std::string Cli(const std::string& args, int* rc) {
    auto r =
        RunCommand(std::string(TRIAX_CLI_PATH) + " --server " + daemon_->address() + " " + args);
    *rc = r.rc;
    return r.out;
  }

  grpc::Status Analyze(const v1::AnalyzeRequest& req, v1::AnalysisReport* out) {
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + 30s);
    return stub_->Analyze(&ctx, req, out);
  }

  std::string dir_;
  std::unique_ptr<TriaxdProcess> daemon_;
  std::unique_ptr<v1::Triax::Stub> stub_;
};

const v1::AnalysisTable* FindTable(const v1::AnalysisReport& r, const std::string& name) {
  for (const auto& t : r.tables())
    if (t.name() == name) return &t;
  return nullptr;
}

int Col(const v1::AnalysisTable& t, const std::string& name) {
  for (int i = 0; i < t.columns_size(); ++i)
    if (t.columns(i).name() == name) return i;
  return -1;
}

TEST_F(AnalysisE2eTest, TinyCampaignThroughTheDaemonThenEveryKindOfAnalysis) {
  v1::SubmitCampaignRequest req;
  req.set_name("tiny analyses");
  auto* base = req.mutable_base();
  base->mutable_shear()->set_inertial_number(5e-3);
  base->mutable_shear()->set_stop_strain(0.05);
  auto* a = req.add_axes();
  a->set_field("confining_pressure_pa");
  a->add_values(2e3);
  a->add_values(100e3);
  auto* b = req.add_axes();
  b->set_field("num_clumps");
  b->add_values(60);
  b->add_values(100);
  v1::SubmitCampaignResponse resp;
  {
    grpc::ClientContext ctx;
    ASSERT_TRUE(stub_->SubmitCampaign(&ctx, req, &resp).ok());
  }
  ASSERT_EQ(resp.job_ids_size(), 4);
  const std::string cid = resp.id();
  // Wait for all four (generous: ~1 s each alone, slower on a loaded machine).
  const auto end = std::chrono::steady_clock::now() + 120s;
  int completed = 0;
  while (std::chrono::steady_clock::now() < end) {
    completed = 0;
    bool all = true;
    for (const auto& id : resp.job_ids()) {
      grpc::ClientContext ctx;
      v1::GetJobRequest g;
      g.set_id(id);
      v1::Job j;
      ASSERT_TRUE(stub_->GetJob(&ctx, g, &j).ok());
      all = all && j.state() >= v1::JOB_STATE_COMPLETED;
      completed += j.state() == v1::JOB_STATE_COMPLETED;
    }
    if (all) break;
    std::this_thread::sleep_for(50ms);
  }
  ASSERT_EQ(completed, 4);

  // csl: one row per job with a positive p_crit near its P_c.
  v1::AnalyzeRequest ar;
  ar.set_campaign_id(cid);
  ar.set_kind(v1::ANALYSIS_KIND_CSL);
  v1::AnalysisReport rep;
  grpc::Status st = Analyze(ar, &rep);
  ASSERT_TRUE(st.ok()) << st.error_message();
  const auto* cp = FindTable(rep, "critical_points");
  ASSERT_NE(cp, nullptr);
  ASSERT_EQ(cp->rows_size(), 4);
  for (const auto& row : cp->rows()) {
    const double pc = row.cells(Col(*cp, "p_c")).number();
    const double p = row.cells(Col(*cp, "p_crit")).number();
    EXPECT_GT(p, 0.2 * pc);  // kPa: p under triaxial compression exceeds P_c, within reason
    EXPECT_LT(p, 5.0 * pc);
    const double e = row.cells(Col(*cp, "e_crit")).number();
    EXPECT_GT(e, 0.3);
    EXPECT_LT(e, 1.5);
    EXPECT_GE(row.cells(Col(*cp, "e_wor_crit")).number(), e - 1e-12);  // Eq. 5: e_WOR >= e
  }
  // Each side of the 40 kPa split holds one P_c (two N): a line through one P_c would fit
  // the scatter of p_crit, not a CSL, so the four fits are refused with a note.
  ASSERT_EQ(rep.fits_size(), 4);
  for (const auto& f : rep.fits()) EXPECT_FALSE(f.ok()) << f.name();
  int single = 0;
  for (const auto& n : rep.notes())
    if (n.find("2 points but a single P_c, not fitted") != std::string::npos) ++single;
  EXPECT_EQ(single, 4);

  // rve: one group per P_c (every spec field equal but N and the seed), each against its own
  // N = 100 job: the references' errors are 0, the others' positive, and the 2 kPa job is
  // compared with the 2 kPa reference, not with the 100 kPa one (a ~100 kPa mixture).
  ar.set_kind(v1::ANALYSIS_KIND_RVE);
  st = Analyze(ar, &rep);
  ASSERT_TRUE(st.ok()) << st.error_message();
  const auto* rve = FindTable(rep, "rve");
  ASSERT_NE(rve, nullptr);
  ASSERT_EQ(rve->rows_size(), 4);
  std::map<std::string, double> n_of, pc_of;  // job id -> N, P_c [Pa]
  for (const auto& id : resp.job_ids()) {
    grpc::ClientContext ctx;
    v1::GetJobRequest g;
    g.set_id(id);
    v1::Job j;
    ASSERT_TRUE(stub_->GetJob(&ctx, g, &j).ok());
    n_of[id] = j.spec().num_clumps();
    pc_of[id] = j.spec().confining_pressure_pa();
  }
  int zeros = 0;
  std::map<std::string, std::set<std::string>> groups;  // group label -> its jobs
  for (const auto& row : rve->rows()) {
    const std::string id = row.cells(Col(*rve, "job")).text();
    const std::string ref = row.cells(Col(*rve, "reference")).text();
    const std::string group = row.cells(Col(*rve, "group")).text();
    const double q = row.cells(Col(*rve, "q_rms")).number();
    EXPECT_GE(q, 0.0);
    EXPECT_GT(row.cells(Col(*rve, "wall_time")).number(), 0.0);
    zeros += q == 0.0;
    EXPECT_EQ(n_of[ref], 100) << id;         // the group's largest N
    EXPECT_EQ(pc_of[ref], pc_of[id]) << id;  // at the job's own pressure
    EXPECT_EQ(group,
              pc_of[id] == 2e3 ? "confining_pressure_pa=2000" : "confining_pressure_pa=100000");
    if (pc_of[id] == 2e3) {
      EXPECT_LT(q, 10.0) << id;  // kPa: a 2 kPa test against its own P_c
    }
    groups[group].insert(id);
  }
  EXPECT_EQ(zeros, 2);  // one reference per pressure
  EXPECT_EQ(groups.size(), 2u);
  for (const auto& [label, ids] : groups) EXPECT_EQ(ids.size(), 2u) << label;
  bool note = false;
  for (const auto& n : rep.notes()) note = note || n.find("2 groups") != std::string::npos;
  EXPECT_TRUE(note);

  // stability: every job is a finished run with its outcome.
  ar.set_kind(v1::ANALYSIS_KIND_STABILITY);
  st = Analyze(ar, &rep);
  ASSERT_TRUE(st.ok()) << st.error_message();
  const auto* runs = FindTable(rep, "runs");
  ASSERT_NE(runs, nullptr);
  ASSERT_EQ(runs->rows_size(), 4);
  EXPECT_EQ(runs->rows(0).cells(Col(*runs, "outcome")).text(), "COMPLETED");

  // Codes: an unknown campaign, no kind.
  ar.set_campaign_id("c-unknown");
  EXPECT_EQ(Analyze(ar, &rep).error_code(), grpc::StatusCode::NOT_FOUND);
  ar.set_campaign_id(cid);
  ar.set_kind(v1::ANALYSIS_KIND_UNSPECIFIED);
  EXPECT_EQ(Analyze(ar, &rep).error_code(), grpc::StatusCode::INVALID_ARGUMENT);

  // The CLI: a table, JSON, a chart with one series per P_c, and its errors.
  int rc = 0;
  std::string out = Cli("analyze compaction --campaign " + cid, &rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("e0 [-]"), std::string::npos) << out;
  EXPECT_NE(out.find("study_e0_min"), std::string::npos) << out;
  out = Cli("analyze csl --campaign " + cid + " --json", &rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("\"name\":\"critical_points\""), std::string::npos) << out;
  EXPECT_NE(out.find("\"ok\":false"), std::string::npos) << out;  // single-P_c fits refused
  EXPECT_NE(out.find("\"slope_se\""), std::string::npos) << out;
  EXPECT_NE(out.find("\"symbol\":\"e_WOR,crit\""), std::string::npos) << out;
  const std::string svg = dir_ + "/rattlers.svg";
  out = Cli("analyze rattlers --campaign " + cid + " --plot " + svg, &rc);
  EXPECT_EQ(rc, 0) << out;
  std::ifstream f(svg);
  std::stringstream ss;
  ss << f.rdbuf();
  for (const char* series : {">P_c = 2 kPa<", ">P_c = 100 kPa<", "rattlers / N [-]"})
    EXPECT_NE(ss.str().find(series), std::string::npos) << series;
  out = Cli("analyze speed-accuracy --campaign " + cid + " --plot " + dir_ + "/sa.png", &rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_TRUE(std::filesystem::exists(dir_ + "/sa.png"));
  out = Cli("analyze csl --campaign c-unknown", &rc);
  EXPECT_EQ(rc, 1);
  EXPECT_NE(out.find("NOT_FOUND"), std::string::npos) << out;
  out = Cli("analyze csl --campaign " + cid + " --plot x.pdf", &rc);
  EXPECT_EQ(rc, 2);
  EXPECT_NE(out.find("--plot"), std::string::npos) << out;
  // A whole id not in the campaign (a short one would be resolved, and refused, by the CLI).
  out = Cli("analyze rve --campaign " + cid + " --reference j-000000000000", &rc);
  EXPECT_EQ(rc, 1);
  EXPECT_NE(out.find("INVALID_ARGUMENT: reference_job_id"), std::string::npos) << out;

  // Any selection of jobs: two of the campaign's by id, without the campaign (job_ids).
  out = Cli("analyze csl --job " + resp.job_ids(0) + " --job " + resp.job_ids(3) + " --json", &rc);
  EXPECT_EQ(rc, 0) << out;
  EXPECT_NE(out.find(resp.job_ids(0)), std::string::npos) << out;
  EXPECT_NE(out.find(resp.job_ids(3)), std::string::npos) << out;
  EXPECT_EQ(out.find(resp.job_ids(1)), std::string::npos) << out;
  EXPECT_NE(out.find("2 jobs selected by id"), std::string::npos) << out;
  out = Cli("analyze csl", &rc);
  EXPECT_EQ(rc, 2) << out;
  EXPECT_NE(out.find("give --campaign ID or --job ID"), std::string::npos) << out;

  // The campaign carried to another database (`triax campaign export`, `triaxd --import`):
  // a daemon there gives the same analysis, to the last digit.
  const std::string archive = dir_ + "/tiny.archive.json";
  { std::ofstream(archive + ".tmp") << "stale"; }  // a stale temporary file, 0644 by umask
  std::filesystem::permissions(archive + ".tmp", std::filesystem::perms(0644));
  out = Cli("campaign export " + cid + " -o " + archive, &rc);
  ASSERT_EQ(rc, 0) << out;
  EXPECT_NE(out.find("4 jobs"), std::string::npos) << out;
  {
    // Issue 30 item 9: owner-only, as the database (it holds every spec, name and sample).
    struct stat st {};
    ASSERT_EQ(stat(archive.c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 0777, 0600u);
  }
  const std::string db2 = dir_ + "/other.db";
  auto imp = RunCommand(std::string(TRIAXD_PATH) + " --db " + db2 + " --import " + archive);
  ASSERT_EQ(imp.rc, 0) << imp.out;
  EXPECT_NE(imp.out.find("4 completed, 0 failed, 0 cancelled, 0 to run"), std::string::npos)
      << imp.out;
  imp = RunCommand(std::string(TRIAXD_PATH) + " --db " + db2 + " --import " + archive);
  EXPECT_EQ(imp.rc, 1) << imp.out;
  EXPECT_NE(imp.out.find("already in this database; nothing imported"), std::string::npos)
      << imp.out;
  auto daemon2 =
      TriaxdProcess::Start(TRIAXD_PATH, {"--listen", "127.0.0.1:0", "--db", db2, "--workers", "1"},
                           dir_ + "/triaxd2.log");
  ASSERT_TRUE(daemon2) << "triaxd on the imported database did not start";
  // The import takes the daemon's lock: not while a daemon runs on the database.
  imp = RunCommand(std::string(TRIAXD_PATH) + " --db " + db2 + " --import " + archive);
  EXPECT_EQ(imp.rc, 1) << imp.out;
  EXPECT_NE(imp.out.find("in use by another triaxd"), std::string::npos) << imp.out;
  auto stub2 = v1::Triax::NewStub(
      grpc::CreateChannel(daemon2->address(), grpc::InsecureChannelCredentials()));
  for (auto kind : {v1::ANALYSIS_KIND_CSL, v1::ANALYSIS_KIND_RVE}) {
    v1::AnalyzeRequest req2;
    req2.set_campaign_id(cid);
    req2.set_kind(kind);
    v1::AnalysisReport here, there;
    ASSERT_TRUE(Analyze(req2, &here).ok());
    grpc::ClientContext ctx;
    ctx.set_deadline(std::chrono::system_clock::now() + 30s);
    st = stub2->Analyze(&ctx, req2, &there);
    ASSERT_TRUE(st.ok()) << st.error_message();
    ASSERT_EQ(there.tables_size(), here.tables_size());
    for (int i = 0; i < here.tables_size(); ++i)
      EXPECT_EQ(there.tables(i).SerializeAsString(), here.tables(i).SerializeAsString())
          << v1::AnalysisKind_Name(kind) << " table " << here.tables(i).name();
  }
}

}  // namespace
}  // namespace triax
