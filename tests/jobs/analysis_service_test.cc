// AnalysisService over a real SqliteStore: it finds a campaign's jobs, fetches the shear
// samples of the completed ones for the curve analyses (skipping compaction samples and other
// campaigns' jobs), and maps unknown campaigns and bad requests to their codes.
#include "server/jobs/analysis_service.h"

#include <gtest/gtest.h>

#include <cmath>
#include <filesystem>

#include "server/store/sqlite_store.h"

namespace triax::server {
namespace {

class AnalysisServiceTest : public ::testing::Test {
 protected:
  void SetUp() override {
    path_ = ::testing::TempDir() + "/analysis_service_test_" +
            ::testing::UnitTest::GetInstance()->current_test_info()->name() + ".db";
    std::filesystem::remove(path_);
    auto s = SqliteStore::Open(path_);
    ASSERT_TRUE(s.ok());
    store_ = std::move(*s);
  }

  // A job of `campaign` with N clumps at P_c, finished COMPLETED (or FAILED) with two
  // compaction samples and shear samples eps = 0, 0.1, 0.2 of q = 1e5 eps + q_offset [Pa].
  void AddJob(const std::string& id, const std::string& campaign, int n, double pc, double q_offset,
              bool completed = true) {
    JobRecord rec;
    rec.id = id;
    rec.spec.set_campaign_id(campaign);
    rec.spec.set_num_clumps(n);
    rec.spec.set_confining_pressure_pa(pc);
    rec.spec.mutable_sampling()->set_strain_interval(0.1);
    rec.spec.mutable_shear()->set_stop_strain(0.2);
    ASSERT_TRUE(store_->CreateJob(&rec).ok());
    ASSERT_TRUE(store_->MarkRunning(id, 1000).ok());
    std::vector<v1::Sample> samples;
    for (int i = 0; i < 5; ++i) {
      v1::Sample s;
      s.set_seq(i);
      s.set_phase(i < 2 ? v1::PHASE_COMPACTION : v1::PHASE_SHEAR);
      // Compaction samples carry a wild q: if they reached the curves, the errors would show it.
      s.set_eps_ax(i < 2 ? 0.0 : 0.1 * (i - 2));
      s.set_q_pa(i < 2 ? 1e9 : 1e5 * s.eps_ax() + q_offset);
      samples.push_back(s);
    }
    FinalState fin;
    fin.finished_unix_ms = 2000;
    if (completed) {
      fin.state = v1::JOB_STATE_COMPLETED;
      v1::JobResult r;
      r.set_p_crit_pa(pc);
      r.set_e_crit(0.6);
      r.set_e_wor_crit(0.7);
      r.set_wall_time_s(n / 100.0);
      fin.result = r;
    } else {
      fin.state = v1::JOB_STATE_FAILED;
      fin.reason = v1::FAILURE_REASON_SERVO_STALLED;
      fin.error = "servo stalled";
    }
    ASSERT_TRUE(store_->FinishJob(id, samples, fin).ok());
  }

  std::string path_;
  std::unique_ptr<SqliteStore> store_;
};

v1::AnalyzeRequest Req(const std::string& campaign, v1::AnalysisKind kind) {
  v1::AnalyzeRequest r;
  r.set_campaign_id(campaign);
  r.set_kind(kind);
  return r;
}

TEST_F(AnalysisServiceTest, CurvesComeFromTheStoredShearSamplesOfTheCampaign) {
  AddJob("j-big", "c-1", 400, 100e3, 0.0);
  AddJob("j-small", "c-1", 100, 100e3, 3000.0);
  AddJob("j-failed", "c-1", 200, 100e3, 0.0, /*completed=*/false);
  AddJob("j-other", "c-2", 800, 100e3, 0.0);  // another campaign, larger N: not the reference
  AnalysisService svc(store_.get());
  auto r = svc.Analyze(Req("c-1", v1::ANALYSIS_KIND_RVE));
  ASSERT_TRUE(r.ok()) << r.status().message();
  ASSERT_EQ(r->tables_size(), 2);  // per job, then per N
  const auto& t = r->tables(0);
  EXPECT_EQ(r->tables(1).name(), "rve_by_n");
  ASSERT_EQ(t.rows_size(), 2);  // the failed job is left out
  // Sorted by N: j-small has a constant 3 kPa offset from the reference j-big (Eq. 4 on
  // eps = 0, 0.1, 0.2): q_rms = 3 kPa exactly; the reference itself 0.
  EXPECT_EQ(t.rows(0).cells(0).text(), "j-small");
  EXPECT_NEAR(t.rows(0).cells(2).number(), 3.0, 1e-9);
  EXPECT_EQ(t.rows(1).cells(0).text(), "j-big");
  EXPECT_NEAR(t.rows(1).cells(2).number(), 0.0, 1e-12);
  bool noted = false;
  for (const auto& n : r->notes()) noted = noted || n.find("j-failed FAILED") != std::string::npos;
  EXPECT_TRUE(noted);

  r = svc.Analyze(Req("c-1", v1::ANALYSIS_KIND_CSL));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->tables(0).rows_size(), 2);
  r = svc.Analyze(Req("c-1", v1::ANALYSIS_KIND_STABILITY));
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(r->tables(0).rows_size(), 3);  // failed jobs are stability's data
}

TEST_F(AnalysisServiceTest, UnknownCampaignAndBadRequestsAreRefused) {
  AddJob("j-1", "c-1", 100, 100e3, 0.0);
  AnalysisService svc(store_.get());
  auto r = svc.Analyze(Req("c-none", v1::ANALYSIS_KIND_CSL));
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
  EXPECT_EQ(r.status().message().rfind("campaign_id:", 0), 0u) << r.status().message();
  r = svc.Analyze(Req("c-1", v1::ANALYSIS_KIND_UNSPECIFIED));
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(r.status().message().rfind("kind:", 0), 0u);
  auto req = Req("c-1", v1::ANALYSIS_KIND_RVE);
  req.set_reference_job_id("j-nope");
  r = svc.Analyze(req);
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(r.status().message().rfind("reference_job_id:", 0), 0u);
  // More campaigns: an unknown one is named by its field; a repeat is refused.
  req = Req("c-1", v1::ANALYSIS_KIND_CSL);
  req.add_more_campaign_ids("c-none");
  r = svc.Analyze(req);
  EXPECT_EQ(r.status().code(), StatusCode::kNotFound);
  EXPECT_EQ(r.status().message().rfind("more_campaign_ids[0]:", 0), 0u) << r.status().message();
  req = Req("c-1", v1::ANALYSIS_KIND_CSL);
  req.add_more_campaign_ids("c-1");
  r = svc.Analyze(req);
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(r.status().message().rfind("more_campaign_ids[0]:", 0), 0u) << r.status().message();
}

// A study run in parts: the jobs of several campaigns analysed together.
TEST_F(AnalysisServiceTest, MoreCampaignsJoinTheAnalysis) {
  AddJob("j-big", "c-1", 400, 100e3, 0.0);
  AddJob("j-small", "c-1", 100, 100e3, 3000.0);
  AddJob("j-other", "c-2", 800, 100e3, 0.0);
  AnalysisService svc(store_.get());
  auto req = Req("c-1", v1::ANALYSIS_KIND_RVE);
  req.add_more_campaign_ids("c-2");
  auto r = svc.Analyze(req);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const auto& t = r->tables(0);
  ASSERT_EQ(t.rows_size(), 3);
  EXPECT_EQ(t.rows(2).cells(0).text(), "j-other");  // the largest N of both: the reference
  EXPECT_EQ(t.rows(0).cells(7).text(), "j-other");
  auto csl = svc.Analyze([] {
    auto q = Req("c-2", v1::ANALYSIS_KIND_CSL);
    q.add_more_campaign_ids("c-1");
    return q;
  }());
  ASSERT_TRUE(csl.ok());
  EXPECT_EQ(csl->tables(0).rows_size(), 3);
}

}  // namespace
}  // namespace triax::server
