// The study's analyses (study.h) on synthetic campaigns: jobs built here with values whose
// analysis is derived by hand in each test's comment.
#include "analysis/study.h"

#include <gtest/gtest.h>

#include <cmath>
#include <map>
#include <string>

namespace triax::analysis {
namespace {

// "j<k>" (appended: GCC 12 warns falsely on "literal" + std::string at -O3).
std::string Id(int k) { return std::string("j").append(std::to_string(k)); }

// A completed job at P_c [Pa] with the given critical state.
StudyJob Completed(const std::string& id, double pc_pa, double phi_deg = 10.0) {
  StudyJob j;
  j.job.set_id(id);
  j.job.set_state(v1::JOB_STATE_COMPLETED);
  auto* s = j.job.mutable_spec();
  s->set_num_clumps(1000);
  s->set_confining_pressure_pa(pc_pa);
  s->set_campaign_id("c-test");
  s->mutable_shear()->set_inertial_number(2e-4);
  s->mutable_shear()->set_stop_strain(0.8);
  s->mutable_numerics()->set_time_step_factor(0.1);
  s->mutable_numerics()->set_skin_factor(0.3);
  s->mutable_sampling()->set_strain_interval(0.002);
  s->mutable_compaction()->set_friction_deg(phi_deg);
  s->mutable_compaction()->set_servo_gain(0.25);
  s->mutable_shear()->set_servo_gain(0.25);
  auto* r = j.job.mutable_result();
  r->set_compaction_friction_deg(phi_deg);
  r->set_p_crit_pa(pc_pa);
  r->set_wall_time_s(10.0);
  return j;
}

StudyJob Failed(const std::string& id, v1::FailureReason reason, const std::string& error) {
  StudyJob j = Completed(id, 100e3);
  j.job.clear_result();
  j.job.set_state(v1::JOB_STATE_FAILED);
  j.job.set_failure_reason(reason);
  j.job.set_error(error);
  return j;
}

// Shear samples (eps_ax, q [Pa], eps_V).
void AddCurve(StudyJob* j, const std::vector<double>& eps, double (*q)(double),
              double (*ev)(double)) {
  for (size_t i = 0; i < eps.size(); ++i) {
    v1::Sample s;
    s.set_seq(static_cast<int64_t>(i));
    s.set_phase(v1::PHASE_SHEAR);
    s.set_eps_ax(eps[i]);
    s.set_q_pa(q(eps[i]));
    s.set_eps_v(ev(eps[i]));
    j->samples.push_back(s);
  }
}

v1::AnalyzeRequest Req(v1::AnalysisKind kind) {
  v1::AnalyzeRequest r;
  r.set_campaign_id("c-test");
  r.set_kind(kind);
  return r;
}

const v1::AnalysisTable& Table(const v1::AnalysisReport& r, const std::string& name) {
  for (const auto& t : r.tables())
    if (t.name() == name) return t;
  ADD_FAILURE() << "no table " << name;
  static v1::AnalysisTable none;
  return none;
}

int Col(const v1::AnalysisTable& t, const std::string& name) {
  for (int i = 0; i < t.columns_size(); ++i)
    if (t.columns(i).name() == name) return i;
  ADD_FAILURE() << "no column " << name << " in " << t.name();
  return 0;
}

double Num(const v1::AnalysisTable& t, int row, const std::string& col) {
  const auto& c = t.rows(row).cells(Col(t, col));
  EXPECT_EQ(c.kind_case(), v1::AnalysisValue::kNumber) << t.name() << "." << col << " row " << row;
  return c.number();
}

bool Missing(const v1::AnalysisTable& t, int row, const std::string& col) {
  return t.rows(row).cells(Col(t, col)).kind_case() == v1::AnalysisValue::KIND_NOT_SET;
}

std::string Text(const v1::AnalysisTable& t, int row, const std::string& col) {
  return t.rows(row).cells(Col(t, col)).text();
}

// The row of the shifts table for one setting and quantity, or -1.
int ShiftRow(const v1::AnalysisTable& sh, const std::string& setting, const std::string& quantity) {
  for (int i = 0; i < sh.rows_size(); ++i)
    if (Text(sh, i, "setting") == setting && Text(sh, i, "quantity") == quantity) return i;
  return -1;
}

const v1::AnalysisFit& Fit(const v1::AnalysisReport& r, const std::string& name) {
  for (const auto& f : r.fits())
    if (f.name() == name) return f;
  ADD_FAILURE() << "no fit " << name;
  static v1::AnalysisFit none;
  return none;
}

bool HasNote(const v1::AnalysisReport& r, const std::string& part) {
  for (const auto& n : r.notes())
    if (n.find(part) != std::string::npos) return true;
  return false;
}

// Every row has one cell per column, and charts name existing tables.
void ExpectWellFormed(const v1::AnalysisReport& r) {
  for (const auto& t : r.tables())
    for (int i = 0; i < t.rows_size(); ++i)
      EXPECT_EQ(t.rows(i).cells_size(), t.columns_size()) << t.name() << " row " << i;
  for (const auto& c : r.charts()) {
    bool found = false;
    for (const auto& t : r.tables()) found = found || t.name() == c.table();
    EXPECT_TRUE(found) << c.name();
  }
}

TEST(StudyCslTest, FitsSyntheticCriticalPointsOfKnownSlopeOnBothBranches) {
  // Exact lines in x = log10(p / kPa): below 40 kPa e = 0.50 + 0.02 x and e_WOR = 0.70 - 0.03 x;
  // from 40 kPa e = 0.90 - 0.05 x, e_WOR = 1.00 - 0.08 x. Each P_c has p_crit = 1.3 P_c and
  // 1.7 P_c (two points), so the x ranges are log10(1.3 * 0.25) .. log10(1.7 * 10) and
  // log10(1.3 * 40) .. log10(1.7 * 400).
  std::vector<StudyJob> jobs;
  int k = 0;
  for (double pc : {250.0, 2e3, 10e3, 40e3, 100e3, 400e3}) {
    for (double f : {1.3, 1.7}) {
      StudyJob j = Completed(Id(k++), pc, f == 1.3 ? 0.01 : 27.0);
      const double p = f * pc, x = std::log10(p / 1e3);
      // Figure 2's curves: shear samples of the two jobs at 100 kPa.
      if (pc == 100e3)
        AddCurve(
            &j, {0.0, 0.1, 0.2}, [](double e) { return 1e5 * e; }, [](double e) { return -e; });
      const bool low = pc < 40e3;
      j.job.mutable_result()->set_p_crit_pa(p);
      j.job.mutable_result()->set_e_crit(low ? 0.50 + 0.02 * x : 0.90 - 0.05 * x);
      j.job.mutable_result()->set_e_wor_crit(low ? 0.70 - 0.03 * x : 1.00 - 0.08 * x);
      jobs.push_back(j);
    }
  }
  jobs.push_back(Failed("jf", v1::FAILURE_REASON_SERVO_STALLED, "servo lost P_c"));
  auto r = Analyze(Req(v1::ANALYSIS_KIND_CSL), jobs);
  ASSERT_TRUE(r.ok()) << r.status().message();
  ExpectWellFormed(*r);
  const auto& t = Table(*r, "critical_points");
  ASSERT_EQ(t.rows_size(), 12);                       // the failed job is left out ...
  EXPECT_TRUE(HasNote(*r, "1 of 13 jobs left out"));  // ... with a note naming it
  EXPECT_TRUE(HasNote(*r, "jf FAILED (SERVO_STALLED)"));
  EXPECT_NEAR(Num(t, 0, "p_crit"), 1.3 * 0.25, 1e-12);  // kPa
  EXPECT_NEAR(Num(t, 0, "log10_p_crit"), std::log10(0.325), 1e-12);
  EXPECT_EQ(t.columns(4).name(), "log10_p_crit");
  EXPECT_EQ(t.columns(4).symbol(), "log₁₀(p_crit / 1 kPa)");  // what the axis shows
  struct Want {
    const char* name;
    double slope, intercept, x_min, x_max;
  };
  const Want want[] = {
      {"e, P_c < 40 kPa", 0.02, 0.50, std::log10(0.325), std::log10(17.0)},
      {"e_wor, P_c < 40 kPa", -0.03, 0.70, std::log10(0.325), std::log10(17.0)},
      {"e, P_c >= 40 kPa", -0.05, 0.90, std::log10(52.0), std::log10(680.0)},
      {"e_wor, P_c >= 40 kPa", -0.08, 1.00, std::log10(52.0), std::log10(680.0)},
  };
  ASSERT_EQ(r->fits_size(), 4);
  for (const Want& w : want) {
    const auto& f = Fit(*r, w.name);
    ASSERT_TRUE(f.ok()) << w.name;
    EXPECT_NEAR(f.slope(), w.slope, 1e-9) << w.name;
    EXPECT_NEAR(f.intercept(), w.intercept, 1e-9) << w.name;
    EXPECT_NEAR(f.r2(), 1.0, 1e-9) << w.name;
    EXPECT_EQ(f.n(), 6) << w.name;
    EXPECT_NEAR(f.x_min(), w.x_min, 1e-12) << w.name;
    EXPECT_NEAR(f.x_max(), w.x_max, 1e-12) << w.name;
    EXPECT_EQ(f.table(), "critical_points");
  }
  // The study's signs are reported beside ours.
  EXPECT_TRUE(
      HasNote(*r, "e, P_c < 40 kPa: +0.0200 +- 0.0000 per decade, R2 1.000, n 6 (increasing)"));
  EXPECT_TRUE(
      HasNote(*r, "e_wor, P_c < 40 kPa: -0.0300 +- 0.0000 per decade, R2 1.000, n 6 (decreasing)"));
  ASSERT_EQ(r->charts_size(), 3);
  EXPECT_EQ(r->charts(0).fits_size(), 4);
  EXPECT_EQ(r->charts(0).y_columns_size(), 2);
  // Figure 2: the curves of the two jobs at 100 kPa (3 samples each), a colour per phi_comp.
  const auto& curves = Table(*r, "curves");
  ASSERT_EQ(curves.rows_size(), 6);
  EXPECT_DOUBLE_EQ(Num(curves, 1, "q"), 10.0);  // 1e5 Pa * 0.1 in kPa
  EXPECT_DOUBLE_EQ(Num(curves, 1, "eps_v"), -0.1);
  EXPECT_DOUBLE_EQ(Num(curves, 3, "phi_comp"), 27.0);
  EXPECT_EQ(r->charts(1).table(), "curves");
  EXPECT_EQ(r->charts(1).series_column(), "phi_comp");
  EXPECT_EQ(r->charts(1).curve_column(), "job");

  // A split at 5 kPa moves 10 kPa to the upper fit: 4 points below, 8 above.
  auto req = Req(v1::ANALYSIS_KIND_CSL);
  req.set_split_pressure_pa(5e3);
  r = Analyze(req, jobs);
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(Fit(*r, "e, P_c < 5 kPa").n(), 4);
  EXPECT_EQ(Fit(*r, "e, P_c >= 5 kPa").n(), 8);
}

// Issue 30 item 6: a stored NaN/Inf (a forged archive or row) made the CSL fits NaN and
// `analyze csl --plot` fail in gnuplot ("undefined variable: nan"). A job with a non-finite
// result is left out with a note, a sample with one is skipped with a note, the fits are
// finite, and a non-finite reference is refused.
TEST(StudyCslTest, NonFiniteResultsAndSamplesAreLeftOutWithANote) {
  std::vector<StudyJob> jobs;
  int k = 0;
  for (double pc : {1e3, 2e3, 50e3, 100e3, 200e3}) {
    StudyJob j = Completed(Id(k++), pc, 27.0);
    j.job.mutable_result()->set_p_crit_pa(1.3 * pc);
    j.job.mutable_result()->set_e_crit(0.8 - 0.01 * k);
    j.job.mutable_result()->set_e_wor_crit(0.9 - 0.01 * k);
    if (pc == 100e3)
      AddCurve(
          &j, {0.0, 0.1, 0.2}, [](double e) { return 1e5 * e; }, [](double e) { return -e; });
    jobs.push_back(j);
  }
  jobs[4].job.mutable_result()->set_e_crit(std::nan(""));
  jobs[1].job.mutable_result()->mutable_shear()->set_wall_time_s(INFINITY);
  jobs[3].samples[1].set_q_pa(std::nan(""));
  auto r = Analyze(Req(v1::ANALYSIS_KIND_CSL), jobs);
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ(Table(*r, "critical_points").rows_size(), 3);
  EXPECT_TRUE(HasNote(*r, "2 of 5 jobs left out")) << r->DebugString();
  EXPECT_TRUE(HasNote(*r, Id(4) + " COMPLETED with a non-finite result.e_crit"));
  EXPECT_TRUE(HasNote(*r, Id(1) + " COMPLETED with a non-finite result.shear.wall_time_s"));
  EXPECT_TRUE(
      HasNote(*r, "1 samples with a non-finite number skipped: " + Id(3) + " (seq 1: q_pa)"));
  EXPECT_EQ(Table(*r, "curves").rows_size(), 2);
  for (const auto& f : r->fits()) {
    EXPECT_TRUE(std::isfinite(f.slope()) && std::isfinite(f.intercept())) << f.name();
    EXPECT_TRUE(std::isfinite(f.x_min()) && std::isfinite(f.x_max())) << f.name();
  }
  for (const auto& t : r->tables())
    for (const auto& row : t.rows())
      for (const auto& c : row.cells()) {
        if (c.kind_case() == v1::AnalysisValue::kNumber) {
          EXPECT_TRUE(std::isfinite(c.number())) << t.name();
        }
      }
  // A reference with a non-finite result cannot be one.
  auto req = Req(v1::ANALYSIS_KIND_RVE);
  req.set_reference_job_id(Id(4));
  EXPECT_EQ(Analyze(req, jobs).status().code(), StatusCode::kFailedPrecondition);
}

TEST(StudyCslTest, TooFewPointsGiveAFitMarkedNotOk) {
  std::vector<StudyJob> jobs = {Completed("a", 1e3), Completed("b", 100e3)};
  auto r = Analyze(Req(v1::ANALYSIS_KIND_CSL), jobs);
  ASSERT_TRUE(r.ok());
  ASSERT_EQ(r->fits_size(), 4);
  for (const auto& f : r->fits()) {
    EXPECT_FALSE(f.ok()) << f.name();
    EXPECT_EQ(f.n(), 1);
  }
  EXPECT_TRUE(HasNote(*r, "no fit"));
}

TEST(StudyCslTest, ASampleStillDilatingInItsWindowIsFlaggedWithItsSlope) {
  // Two jobs at 100 kPa, window [0.6, 0.8]: "flat" holds e = 0.70 and q = 150 kPa; "dilating"
  // has e rising 0.1 per unit eps_ax and q falling 50 kPa per unit (a dense sample short of
  // its critical state).
  std::vector<StudyJob> jobs = {Completed("flat", 100e3, 27), Completed("dilating", 100e3, 0.01)};
  for (StudyJob& j : jobs) {
    j.job.mutable_spec()->mutable_shear()->set_critical_strain_min(0.6);
    j.job.mutable_spec()->mutable_shear()->set_critical_strain_max(0.8);
    j.job.mutable_result()->set_q_crit_pa(150e3);
    const bool dil = j.job.id() == "dilating";
    for (int i = 0; i <= 40; ++i) {
      const double eps = 0.02 * i;
      v1::Sample x;
      x.set_seq(i);
      x.set_phase(v1::PHASE_SHEAR);
      x.set_eps_ax(eps);
      // Outside the window the curves differ wildly: only the window counts.
      x.set_e(eps < 0.6 ? 0.3 + eps : (dil ? 0.63 + 0.1 * eps : 0.70));
      x.set_q_pa(eps < 0.6 ? 1e6 * eps : (dil ? 190e3 - 50e3 * eps : 150e3));
      j.samples.push_back(x);
    }
  }
  auto r = Analyze(Req(v1::ANALYSIS_KIND_CSL), jobs);
  ASSERT_TRUE(r.ok()) << r.status().ToString();
  const auto& cp = Table(*r, "critical_points");
  ASSERT_EQ(cp.rows_size(), 2);
  EXPECT_NEAR(Num(cp, 0, "de_deps_crit"), 0.0, 1e-12);
  EXPECT_NEAR(Num(cp, 0, "dq_deps_crit"), 0.0, 1e-12);
  EXPECT_NEAR(Num(cp, 1, "de_deps_crit"), 0.1, 1e-9);
  EXPECT_NEAR(Num(cp, 1, "dq_deps_crit"), -50e3 / 150e3, 1e-9);
  EXPECT_TRUE(HasNote(*r, "1 of 2 jobs have not reached a critical state"));
  EXPECT_TRUE(HasNote(*r, "dilating (P_c 100 kPa"));
  EXPECT_FALSE(HasNote(*r, "flat (P_c"));
}

TEST(StudyCompactionTest, E0PerJobAndTheRangePerPcBesideTable2) {
  // 250 Pa: e0 0.70, 0.55, 0.62 -> min 0.55, max 0.70, study 0.473 / 0.722.
  // 5 kPa (not in the study): e0 0.60 -> study cells missing.
  std::vector<StudyJob> jobs;
  const std::pair<double, double> pts[] = {{250, 0.70}, {250, 0.55}, {250, 0.62}, {5e3, 0.60}};
  int k = 0;
  for (auto [pc, e0] : pts) {
    StudyJob j = Completed(Id(k), pc, 5.0 * k);
    j.job.mutable_result()->set_e0(e0);
    j.job.mutable_result()->mutable_compaction()->set_steps(1000 * (k + 1));
    j.job.mutable_result()->mutable_compaction()->set_wall_time_s(60.0 * (k + 1));
    jobs.push_back(j);
    ++k;
  }
  auto r = Analyze(Req(v1::ANALYSIS_KIND_COMPACTION), jobs);
  ASSERT_TRUE(r.ok());
  ExpectWellFormed(*r);
  const auto& e0 = Table(*r, "e0");
  ASSERT_EQ(e0.rows_size(), 6);  // 4 jobs, then the study's two ends at 250 Pa
  EXPECT_EQ(Text(e0, 0, "source"), "triax");
  EXPECT_EQ(Text(e0, 4, "source"), "study (Table 2)");
  EXPECT_DOUBLE_EQ(Num(e0, 4, "phi_comp"), 0.01);
  EXPECT_DOUBLE_EQ(Num(e0, 4, "e0"), 0.473);
  EXPECT_DOUBLE_EQ(Num(e0, 5, "phi_comp"), 27.0);
  EXPECT_DOUBLE_EQ(Num(e0, 5, "e0"), 0.722);
  EXPECT_DOUBLE_EQ(Num(e0, 2, "phi_comp"), 10.0);
  EXPECT_DOUBLE_EQ(Num(e0, 2, "e0"), 0.62);
  EXPECT_DOUBLE_EQ(Num(e0, 0, "p_c"), 0.25);
  // Each job's compaction cost beside its e_0 (issue 11: < 10 min at every cell); none for
  // the study's rows.
  EXPECT_DOUBLE_EQ(Num(e0, 2, "compaction_steps"), 3000);
  EXPECT_DOUBLE_EQ(Num(e0, 3, "compaction_wall"), 240.0);
  EXPECT_TRUE(Missing(e0, 4, "compaction_wall"));
  const auto& t2 = Table(*r, "table2");
  ASSERT_EQ(t2.rows_size(), 2);  // sorted by P_c
  EXPECT_DOUBLE_EQ(Num(t2, 0, "p_c"), 0.25);
  EXPECT_DOUBLE_EQ(Num(t2, 0, "jobs"), 3);
  EXPECT_DOUBLE_EQ(Num(t2, 0, "e0_min"), 0.55);
  EXPECT_DOUBLE_EQ(Num(t2, 0, "e0_max"), 0.70);
  EXPECT_DOUBLE_EQ(Num(t2, 0, "study_e0_min"), 0.473);
  EXPECT_DOUBLE_EQ(Num(t2, 0, "study_e0_max"), 0.722);
  EXPECT_DOUBLE_EQ(Num(t2, 1, "p_c"), 5.0);
  EXPECT_DOUBLE_EQ(Num(t2, 0, "diff_e0_min"), 0.55 - 0.473);
  EXPECT_DOUBLE_EQ(Num(t2, 0, "diff_e0_max"), 0.70 - 0.722);
  EXPECT_TRUE(Missing(t2, 1, "study_e0_min"));
  EXPECT_TRUE(Missing(t2, 1, "diff_e0_min"));
  ASSERT_EQ(r->charts_size(), 1);
  EXPECT_EQ(r->charts(0).series_column(), "p_c");
  EXPECT_EQ(r->charts(0).dash_column(), "source");
}

double Zero(double) { return 0.0; }

TEST(StudyRattlersTest, ThinnedCurvesCriticalTableAndTheZFitBelowTheSplit) {
  // Job a (2 kPa): 10 shear samples, rattlers = seq of N = 1000; thinned to at most 4
  // points: every ceil(10/4) = 3rd sample -> seq 0, 3, 6, 9. Job b (1 kPa) the same.
  // Z_crit = 4.5 - 5 f for the jobs at P_c <= 40 kPa (f = 0.2, 0.1, 0.05); the job at 100 kPa
  // is off that line and outside the fit.
  std::vector<StudyJob> jobs;
  const std::pair<double, double> pf[] = {{2e3, 0.2}, {1e3, 0.1}, {40e3, 0.05}, {100e3, 0.01}};
  int k = 0;
  for (auto [pc, f] : pf) {
    StudyJob j = Completed(Id(k++), pc);
    j.job.mutable_result()->set_rattler_fraction_crit(f);
    j.job.mutable_result()->set_z_crit(pc > 40e3 ? 9.0 : 4.5 - 5 * f);
    if (k <= 2) {
      for (int i = 0; i < 10; ++i) {
        v1::Sample s;
        s.set_seq(i);
        s.set_phase(v1::PHASE_SHEAR);
        s.set_eps_ax(0.01 * i);
        s.set_rattlers(10 * i);
        j.samples.push_back(s);
      }
    }
    jobs.push_back(j);
  }
  auto req = Req(v1::ANALYSIS_KIND_RATTLERS);
  req.set_max_curve_points(4);
  auto r = Analyze(req, jobs);
  ASSERT_TRUE(r.ok());
  ExpectWellFormed(*r);
  const auto& c = Table(*r, "rattler_curves");
  EXPECT_TRUE(c.bulk());
  ASSERT_EQ(c.rows_size(), 8);
  EXPECT_EQ(Text(c, 0, "job"), "j0");
  EXPECT_NEAR(Num(c, 1, "eps_ax"), 0.03, 1e-12);
  EXPECT_NEAR(Num(c, 1, "rattler_fraction"), 0.03, 1e-12);  // 30 / 1000
  EXPECT_NEAR(Num(c, 3, "eps_ax"), 0.09, 1e-12);
  EXPECT_EQ(Text(c, 4, "job"), "j1");
  const auto& t = Table(*r, "critical");
  ASSERT_EQ(t.rows_size(), 4);
  EXPECT_DOUBLE_EQ(Num(t, 3, "z_crit"), 9.0);
  const auto& f = Fit(*r, "z_crit, P_c <= 40 kPa");
  ASSERT_TRUE(f.ok());
  EXPECT_EQ(f.n(), 3);
  EXPECT_NEAR(f.slope(), -5.0, 1e-9);
  EXPECT_NEAR(f.intercept(), 4.5, 1e-9);
  ASSERT_EQ(r->charts_size(), 2);
  EXPECT_EQ(r->charts(0).curve_column(), "job");
  // Below the split only the 40 kPa pressure (two jobs): a line through one P_c fits their
  // scatter, not a trend, and is refused as the CSL fits are.
  std::vector<StudyJob> one_pc = {jobs[2], jobs[2], jobs[3]};
  one_pc[1].job.set_id("j2b");
  one_pc[1].job.mutable_result()->set_z_crit(4.0);
  one_pc[1].job.mutable_result()->set_rattler_fraction_crit(0.06);
  auto r1 = Analyze(req, one_pc);
  ASSERT_TRUE(r1.ok());
  const auto& f1 = Fit(*r1, "z_crit, P_c <= 40 kPa");
  EXPECT_FALSE(f1.ok());
  EXPECT_EQ(f1.n(), 2);
  EXPECT_EQ(f1.y_column(), "z_crit");
  EXPECT_TRUE(HasNote(*r1, "z_crit, P_c <= 40 kPa: 2 points but a single P_c, not fitted"));
}

TEST(StudyRveTest, Eq4AgainstTheLargestNByHand) {
  // Reference (N = 4000): q = 1e5 eps [Pa], eps_V = 0. Grid step 0.05 up to 0.1: eps_k = 0,
  // 0.05, 0.1 (both curves reach 0.1). Job "small" (N = 1000): q = 1e5 eps + 2000 Pa,
  // eps_V = eps, sampled at other strains (linear, so interpolation is exact):
  //   q_rms = 2 kPa; eps_v_rms = sqrt((0 + 0.05^2 + 0.1^2) / 3) = 0.0645497224...
  // Job "mid" (N = 2000): q = ref, eps_V = -0.01 -> q_rms 0, eps_v_rms 0.01.
  StudyJob ref = Completed("ref", 100e3), small = Completed("small", 100e3),
           mid = Completed("mid", 100e3);
  ref.job.mutable_spec()->set_num_clumps(4000);
  small.job.mutable_spec()->set_num_clumps(1000);
  mid.job.mutable_spec()->set_num_clumps(2000);
  small.job.mutable_result()->set_wall_time_s(1.0);
  mid.job.mutable_result()->set_wall_time_s(2.0);
  ref.job.mutable_result()->set_wall_time_s(4.0);
  AddCurve(
      &ref, {0, 0.02, 0.05, 0.08, 0.1, 0.12}, [](double e) { return 1e5 * e; }, Zero);
  AddCurve(
      &small, {0, 0.03, 0.07, 0.1}, [](double e) { return 1e5 * e + 2000; },
      [](double e) { return e; });
  AddCurve(
      &mid, {0, 0.04, 0.11}, [](double e) { return 1e5 * e; }, [](double) { return -0.01; });
  std::vector<StudyJob> jobs = {small, ref, mid, Failed("bad", v1::FAILURE_REASON_NON_FINITE, "x")};
  auto req = Req(v1::ANALYSIS_KIND_RVE);
  req.set_grid_step(0.05);
  req.set_grid_eps_max(0.1);
  auto r = Analyze(req, jobs);
  ASSERT_TRUE(r.ok()) << r.status().message();
  ExpectWellFormed(*r);
  const auto& t = Table(*r, "rve");
  ASSERT_EQ(t.rows_size(), 3);  // sorted by N: small, mid, ref
  EXPECT_EQ(Text(t, 0, "job"), "small");
  EXPECT_NEAR(Num(t, 0, "q_rms"), 2.0, 1e-9);  // kPa
  EXPECT_NEAR(Num(t, 0, "eps_v_rms"), std::sqrt((0.05 * 0.05 + 0.1 * 0.1) / 3), 1e-12);
  EXPECT_DOUBLE_EQ(Num(t, 0, "wall_time"), 1.0);
  EXPECT_EQ(Text(t, 1, "job"), "mid");
  EXPECT_NEAR(Num(t, 1, "q_rms"), 0.0, 1e-9);
  EXPECT_NEAR(Num(t, 1, "eps_v_rms"), 0.01, 1e-12);
  EXPECT_EQ(Text(t, 2, "job"), "ref");
  EXPECT_DOUBLE_EQ(Num(t, 2, "q_rms"), 0.0);
  EXPECT_TRUE(HasNote(*r, "reference: job ref (N = 4000)"));
  EXPECT_TRUE(HasNote(*r, "bad FAILED (NON_FINITE)"));
  EXPECT_EQ(r->charts_size(), 3);

  // Another reference by id; a job outside the campaign; a failed one.
  req.set_reference_job_id("mid");
  r = Analyze(req, jobs);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(Num(Table(*r, "rve"), 1, "q_rms"), 0.0, 1e-12);
  EXPECT_NEAR(Num(Table(*r, "rve"), 0, "q_rms"), 2.0, 1e-9);
  req.set_reference_job_id("nope");
  r = Analyze(req, jobs);
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("reference_job_id"), std::string::npos);
  req.set_reference_job_id("bad");
  r = Analyze(req, jobs);
  EXPECT_EQ(r.status().code(), StatusCode::kFailedPrecondition);

  // A job with no stored curve keeps its row with its errors missing.
  jobs.push_back(Completed("nocurve", 100e3));
  req.clear_reference_job_id();
  r = Analyze(req, jobs);
  ASSERT_TRUE(r.ok());
  const auto& t2 = Table(*r, "rve");
  bool seen = false;
  for (int i = 0; i < t2.rows_size(); ++i) {
    if (Text(t2, i, "job") != "nocurve") continue;
    seen = true;
    EXPECT_TRUE(Missing(t2, i, "q_rms"));
    EXPECT_TRUE(Missing(t2, i, "eps_v_rms"));
  }
  EXPECT_TRUE(seen);
  EXPECT_TRUE(HasNote(*r, "share no grid point"));
}

// An N x P_c sweep (50 and 400 kPa, N 1000 and 4000, one more seed at 50 kPa): one group
// per P_c, each against its own largest N. q = P_c (1 + 10 eps) [+ 1 kPa for the small N],
// eps_V = 0: every small-N job is 1 kPa off its reference; against a single reference (the
// old behaviour, the first 400 kPa N = 4000 job) the 50 kPa jobs were 350-700 kPa off.
TEST(StudyRveTest, PerNSeedMeansAndSdsAndTheScatterBetweenSeeds) {
  // Reference N = 4000: q = 1e5 eps. Two seeds at N = 1000: q = 1e5 eps + 2000 and + 4000 Pa
  // (eps_V = 0 everywhere): against the reference 2 and 4 kPa -> mean 3, SD sqrt(2); between
  // the two seeds 2 kPa; wall times 1 and 3 s -> mean 2, SD sqrt(2).
  StudyJob ref = Completed("ref", 100e3), a = Completed("a", 100e3), b = Completed("b", 100e3);
  ref.job.mutable_spec()->set_num_clumps(4000);
  for (StudyJob* j : {&a, &b}) j->job.mutable_spec()->set_num_clumps(1000);
  b.job.mutable_spec()->set_seed(2);
  a.job.mutable_result()->set_wall_time_s(1.0);
  b.job.mutable_result()->set_wall_time_s(3.0);
  ref.job.mutable_result()->set_wall_time_s(9.0);
  AddCurve(
      &ref, {0, 0.05, 0.1}, [](double e) { return 1e5 * e; }, Zero);
  AddCurve(
      &a, {0, 0.05, 0.1}, [](double e) { return 1e5 * e + 2000; }, Zero);
  AddCurve(
      &b, {0, 0.05, 0.1}, [](double e) { return 1e5 * e + 4000; }, Zero);
  auto req = Req(v1::ANALYSIS_KIND_RVE);
  req.set_grid_step(0.05);
  req.set_grid_eps_max(0.1);
  auto r = Analyze(req, {a, b, ref});
  ASSERT_TRUE(r.ok()) << r.status().message();
  ExpectWellFormed(*r);
  const auto& t = Table(*r, "rve_by_n");
  ASSERT_EQ(t.rows_size(), 3);  // N = 1000 against, N = 1000 between, N = 4000 against
  EXPECT_EQ(Text(t, 0, "measure"), "against the largest N");
  EXPECT_DOUBLE_EQ(Num(t, 0, "jobs"), 2);
  EXPECT_NEAR(Num(t, 0, "q_rms"), 3.0, 1e-9);
  EXPECT_NEAR(Num(t, 0, "q_rms_sd"), std::sqrt(2.0), 1e-9);
  EXPECT_NEAR(Num(t, 0, "eps_v_rms"), 0.0, 1e-15);
  EXPECT_NEAR(Num(t, 0, "wall_time"), 2.0, 1e-12);
  EXPECT_NEAR(Num(t, 0, "wall_time_sd"), std::sqrt(2.0), 1e-12);
  EXPECT_EQ(Text(t, 1, "measure"), "between seeds");
  EXPECT_DOUBLE_EQ(Num(t, 1, "jobs"), 1);  // one pair
  EXPECT_NEAR(Num(t, 1, "q_rms"), 2.0, 1e-9);
  EXPECT_TRUE(Missing(t, 1, "wall_time"));
  EXPECT_DOUBLE_EQ(Num(t, 2, "n"), 4000);
  EXPECT_TRUE(Missing(t, 2, "q_rms"));  // the reference alone: no error to average
  EXPECT_DOUBLE_EQ(Num(t, 2, "wall_time"), 9.0);
  ASSERT_EQ(r->charts_size(), 3);
  EXPECT_EQ(r->charts(0).table(), "rve_by_n");
  EXPECT_EQ(r->charts(0).y_error_column(), "q_rms_sd");
  EXPECT_EQ(r->charts(0).series_column(), "measure");
}

TEST(StudyRveTest, EachPressureIsItsOwnGroupWithItsOwnReference) {
  auto job = [](const std::string& id, double pc, int n, uint64_t seed, double offset_pa) {
    StudyJob j = Completed(id, pc);
    j.job.mutable_spec()->set_num_clumps(n);
    j.job.mutable_spec()->set_seed(seed);
    j.job.mutable_spec()->set_name(id);  // labels do not split a group
    for (double e : {0.0, 0.05, 0.1}) {
      v1::Sample s;
      s.set_phase(v1::PHASE_SHEAR);
      s.set_eps_ax(e);
      s.set_q_pa(pc * (1 + 10 * e) + offset_pa);
      j.samples.push_back(s);
    }
    return j;
  };
  std::vector<StudyJob> jobs = {
      job("hi_big", 400e3, 4000, 1, 0), job("lo_small", 50e3, 1000, 1, 1e3),
      job("hi_small", 400e3, 1000, 1, 1e3), job("lo_big", 50e3, 4000, 1, 0),
      job("lo_small_s2", 50e3, 1000, 2, 1e3)};
  auto req = Req(v1::ANALYSIS_KIND_RVE);
  req.set_grid_step(0.05);
  req.set_grid_eps_max(0.1);
  auto r = Analyze(req, jobs);
  ASSERT_TRUE(r.ok()) << r.status().message();
  ExpectWellFormed(*r);
  const auto& t = Table(*r, "rve");
  ASSERT_EQ(t.rows_size(), 5);
  std::map<std::string, std::string> group, reference;
  for (int i = 0; i < t.rows_size(); ++i) {
    const std::string id = Text(t, i, "job");
    group[id] = Text(t, i, "group");
    reference[id] = Text(t, i, "reference");
    const bool big = id.find("big") != std::string::npos;
    EXPECT_NEAR(Num(t, i, "q_rms"), big ? 0.0 : 1.0, 1e-9) << id;  // kPa, within its group
  }
  EXPECT_EQ(group["hi_big"], "confining_pressure_pa=400000");
  EXPECT_EQ(group["hi_small"], "confining_pressure_pa=400000");
  EXPECT_EQ(group["lo_big"], "confining_pressure_pa=50000");
  EXPECT_EQ(group["lo_small"], group["lo_big"]);
  EXPECT_EQ(group["lo_small_s2"], group["lo_big"]);  // the seed does not split a group
  EXPECT_EQ(reference["hi_small"], "hi_big");
  EXPECT_EQ(reference["lo_small"], "lo_big");
  EXPECT_EQ(reference["lo_small_s2"], "lo_big");
  // Rows: group by group (first seen first), N ascending within each.
  EXPECT_EQ(Text(t, 0, "job"), "hi_small");
  EXPECT_EQ(Text(t, 1, "job"), "hi_big");
  EXPECT_TRUE(HasNote(*r, "group confining_pressure_pa=50000: reference: job lo_big (N = 4000)"));
  EXPECT_TRUE(HasNote(*r, "group confining_pressure_pa=400000: reference: job hi_big (N = 4000)"));
  EXPECT_TRUE(HasNote(*r, "2 groups"));
  ASSERT_EQ(r->charts_size(), 3);
  EXPECT_EQ(r->charts(0).series_column(), "measure");
  EXPECT_EQ(r->charts(0).dash_column(), "group");  // two groups: a dash type each

  // An explicit reference serves its own group; the other keeps its largest N.
  req.set_reference_job_id("lo_small");
  r = Analyze(req, jobs);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const auto& t2 = Table(*r, "rve");
  for (int i = 0; i < t2.rows_size(); ++i) {
    const std::string id = Text(t2, i, "job");
    EXPECT_EQ(Text(t2, i, "reference"), id.rfind("lo", 0) == 0 ? "lo_small" : "hi_big") << id;
  }
}

TEST(StudySpeedAccuracyTest, KnobsErrorsAndParetoFrontsByHand) {
  // The reference (first job): q_crit 100 kPa, e_crit 0.5, 100 s, q = 1e5 eps. (Void ratios
  // are binary fractions so that equal errors are exactly equal.)
  //   in5  I_n 5e-4:       q_crit  90 kPa -> 10 %, e_crit 0.625 -> 0.125, 10 s, q curve -1 kPa
  //   in1  I_n 1e-2:       q_crit  70 kPa -> 30 %, e_crit 0.375 -> 0.125,  5 s, q curve -3 kPa
  //   dt3  dt factor 0.3:  q_crit 101 kPa ->  1 %, e_crit 0.75  -> 0.25,  40 s, q curve +0.5 kPa
  //   both I_n + N:        q_crit 120 kPa -> 20 %, e_crit 0.5   -> 0,     50 s, no curve
  // Pareto front of (wall time, q_crit error): in1 (5 s, 30), in5 (10 s, 10), dt3 (40 s, 1),
  // ref (100 s, 0); "both" (50 s, 20) is dominated by dt3. Front of (time, e_crit error):
  // in1 (5, 0.125), both (50, 0): in5 ties in1's error at a larger cost; ref is dominated
  // by both. Front of (time, q_rms) over the jobs with a curve: in1, in5, dt3, ref.
  auto make = [](const std::string& id, double qk, double e, double t) {
    StudyJob j = Completed(id, 100e3);
    j.job.mutable_result()->set_q_crit_pa(qk * 1e3);
    j.job.mutable_result()->set_e_crit(e);
    j.job.mutable_result()->set_wall_time_s(t);
    return j;
  };
  StudyJob ref = make("ref", 100, 0.5, 100), in5 = make("in5", 90, 0.625, 10),
           in1 = make("in1", 70, 0.375, 5), dt3 = make("dt3", 101, 0.75, 40),
           both = make("both", 120, 0.5, 50);
  in5.job.mutable_spec()->mutable_shear()->set_inertial_number(5e-4);
  in1.job.mutable_spec()->mutable_shear()->set_inertial_number(1e-2);
  dt3.job.mutable_spec()->mutable_numerics()->set_time_step_factor(0.3);
  both.job.mutable_spec()->mutable_shear()->set_inertial_number(1e-3);
  both.job.mutable_spec()->set_num_clumps(500);
  const std::vector<double> eps = {0, 0.1, 0.2};
  AddCurve(
      &ref, eps, [](double e) { return 1e5 * e; }, Zero);
  AddCurve(
      &in5, eps, [](double e) { return 1e5 * e - 1000; }, Zero);
  AddCurve(
      &in1, eps, [](double e) { return 1e5 * e - 3000; }, Zero);
  AddCurve(
      &dt3, eps, [](double e) { return 1e5 * e + 500; }, Zero);
  std::vector<StudyJob> jobs = {
      ref, in5, in1, dt3, both, Failed("boom", v1::FAILURE_REASON_ENERGY_GROWTH, "energy")};
  auto r = Analyze(Req(v1::ANALYSIS_KIND_SPEED_ACCURACY), jobs);
  ASSERT_TRUE(r.ok()) << r.status().message();
  ExpectWellFormed(*r);
  const auto& t = Table(*r, "speed_accuracy");
  ASSERT_EQ(t.rows_size(), 5);
  std::map<std::string, int> row;
  for (int i = 0; i < t.rows_size(); ++i) row[Text(t, i, "job")] = i;
  EXPECT_EQ(Text(t, row["ref"], "knob"), "reference");
  EXPECT_EQ(Text(t, row["in5"], "knob"), "I_n");
  EXPECT_DOUBLE_EQ(Num(t, row["in5"], "knob_value"), 5e-4);
  EXPECT_EQ(Text(t, row["dt3"], "knob"), "dt factor");
  EXPECT_DOUBLE_EQ(Num(t, row["dt3"], "knob_value"), 0.3);
  EXPECT_EQ(Text(t, row["both"], "knob"), "I_n+N");
  EXPECT_TRUE(Missing(t, row["both"], "knob_value"));
  // A change outside the knobs is named as such.
  {
    StudyJob pc = make("pc", 100, 0.5, 1);
    pc.job.mutable_spec()->set_confining_pressure_pa(2e3);
    StudyJob pc_in = pc;
    pc_in.job.set_id("pc_in");
    pc_in.job.mutable_spec()->mutable_shear()->set_inertial_number(1e-3);
    auto ro = Analyze(Req(v1::ANALYSIS_KIND_SPEED_ACCURACY), {ref, pc, pc_in});
    ASSERT_TRUE(ro.ok());
    const auto& to = Table(*ro, "speed_accuracy");
    EXPECT_EQ(Text(to, 1, "knob"), "other");
    EXPECT_EQ(Text(to, 2, "knob"), "I_n+other");
    EXPECT_TRUE(Missing(to, 2, "knob_value"));
  }
  EXPECT_NEAR(Num(t, row["in5"], "q_crit_err"), 10.0, 1e-9);
  EXPECT_NEAR(Num(t, row["in1"], "q_crit_err"), 30.0, 1e-9);
  EXPECT_DOUBLE_EQ(Num(t, row["dt3"], "e_crit_err"), 0.25);
  EXPECT_DOUBLE_EQ(Num(t, row["in1"], "e_crit_err"), 0.125);
  EXPECT_NEAR(Num(t, row["in5"], "q_rms"), 1.0, 1e-9);
  EXPECT_NEAR(Num(t, row["in1"], "q_rms"), 3.0, 1e-9);
  EXPECT_NEAR(Num(t, row["dt3"], "q_rms"), 0.5, 1e-9);
  EXPECT_TRUE(Missing(t, row["both"], "q_rms"));
  auto front = [&](const std::string& col) {
    std::string s;
    for (int i = 0; i < t.rows_size(); ++i)
      if (Num(t, i, col) != 0) s += Text(t, i, "job") + " ";
    return s;
  };
  EXPECT_EQ(front("pareto_q_crit_err"), "ref in5 in1 dt3 ");
  EXPECT_EQ(front("pareto_e_crit_err"), "in1 both ");
  EXPECT_EQ(front("pareto_q_rms"), "ref in5 in1 dt3 ");
  EXPECT_TRUE(HasNote(*r, "reference: job ref"));
  EXPECT_TRUE(HasNote(*r, "boom FAILED (ENERGY_GROWTH)"));
  ASSERT_EQ(r->charts_size(), 4);
  EXPECT_EQ(r->charts(0).highlight_column(), "pareto_q_crit_err");
  EXPECT_TRUE(r->charts(0).x_log());

  // A first job that failed is no default reference: FAILED_PRECONDITION naming the way out.
  std::vector<StudyJob> bad = {jobs.back(), ref};
  auto r2 = Analyze(Req(v1::ANALYSIS_KIND_SPEED_ACCURACY), bad);
  EXPECT_EQ(r2.status().code(), StatusCode::kFailedPrecondition);
  EXPECT_NE(r2.status().message().find("reference_job_id"), std::string::npos);
  auto req = Req(v1::ANALYSIS_KIND_SPEED_ACCURACY);
  req.set_reference_job_id("ref");
  EXPECT_TRUE(Analyze(req, bad).ok());
}

TEST(StudySpeedAccuracyTest, SeededSettingsShiftsInReferenceSdsByHand) {
  // Three settings x 3 seeds (names and threads differ: they do not define a setting).
  //   reference dt 0.05: q_crit 90/100/110 kPa (mean 100, SD 10), e_crit 0.48/0.5/0.52
  //                      (SD 0.02), wall 100 s, q curves 1e5 eps + {-1, 0, +1} kPa
  //   dt 0.2:            q_crit 92/102/112 (shift +2 kPa = 0.2 SD), e_crit as the ref,
  //                      wall 25 s, q curves 1e5 eps + 3 kPa
  //   dt 0.4:            q_crit 120/130/140 (shift 3 SD), wall 12 s, no curve
  // SE of the dt 0.2 shift: sqrt(10^2/3 + 10^2/3) = 8.165 kPa -> shift_se 0.2449, se_sd 0.8165.
  // Reference seed-mean q curve: 1e5 eps, so the reference's own q_rms are 1, 0, 1 kPa
  // (mean 2/3) and dt 0.2's are 3 kPa. Pareto of (wall, worst shift): all three.
  std::vector<StudyJob> jobs;
  const double dts[] = {0.05, 0.2, 0.4}, walls[] = {100, 25, 12}, dq[] = {0, 2, 30};
  int k = 0;
  for (int si = 0; si < 3; ++si)
    for (int seed = 1; seed <= 3; ++seed) {
      StudyJob j = Completed(Id(k), 100e3);
      j.job.mutable_spec()->set_name("job " + Id(k++));
      j.job.mutable_spec()->set_seed(static_cast<uint64_t>(seed));
      j.job.mutable_spec()->mutable_numerics()->set_threads(seed);
      j.job.mutable_spec()->mutable_numerics()->set_time_step_factor(dts[si]);
      auto* res = j.job.mutable_result();
      res->set_q_crit_pa((90.0 + 10.0 * (seed - 1) + dq[si]) * 1e3);
      res->set_e_crit(0.48 + 0.02 * (seed - 1));
      res->set_wall_time_s(walls[si]);
      res->set_steps(1000 * (si + 1));
      const std::vector<double> eps = {0, 0.1, 0.2};
      if (si == 0) {
        static double (*const kRef[])(double) = {[](double e) { return 1e5 * e - 1000; },
                                                 [](double e) { return 1e5 * e; },
                                                 [](double e) { return 1e5 * e + 1000; }};
        AddCurve(&j, eps, kRef[seed - 1], Zero);
      } else if (si == 1) {
        AddCurve(
            &j, eps, [](double e) { return 1e5 * e + 3000; }, Zero);
      }
      jobs.push_back(j);
    }
  auto r = Analyze(Req(v1::ANALYSIS_KIND_SPEED_ACCURACY), jobs);
  ASSERT_TRUE(r.ok()) << r.status().message();
  ExpectWellFormed(*r);
  const auto& st = Table(*r, "settings");
  ASSERT_EQ(st.rows_size(), 3);
  EXPECT_EQ(Text(st, 0, "setting"), "reference");
  EXPECT_EQ(Text(st, 1, "knob"), "numerics.time_step_factor");
  EXPECT_EQ(Text(st, 1, "setting"), "numerics.time_step_factor=0.2");
  EXPECT_DOUBLE_EQ(Num(st, 1, "knob_value"), 0.2);
  for (int i = 0; i < 3; ++i) EXPECT_EQ(Num(st, i, "seeds"), 3);
  EXPECT_DOUBLE_EQ(Num(st, 2, "wall_time"), 12);
  EXPECT_DOUBLE_EQ(Num(st, 1, "steps"), 2000);
  EXPECT_NEAR(Num(st, 1, "worst_shift_sd"), 0.2, 1e-9);
  EXPECT_EQ(Text(st, 1, "worst_quantity"), "q_crit");
  EXPECT_EQ(Num(st, 1, "within_scatter"), 1);
  EXPECT_NEAR(Num(st, 2, "worst_shift_sd"), 3.0, 1e-9);
  EXPECT_EQ(Num(st, 2, "within_scatter"), 0);
  EXPECT_NEAR(Num(st, 0, "q_rms"), 2.0 / 3.0, 1e-9);
  EXPECT_NEAR(Num(st, 1, "q_rms"), 3.0, 1e-9);
  EXPECT_TRUE(Missing(st, 2, "q_rms"));
  for (int i = 0; i < 3; ++i) EXPECT_EQ(Num(st, i, "pareto"), 1) << i;
  const auto& sh = Table(*r, "shifts");
  const int i = ShiftRow(sh, "numerics.time_step_factor=0.2", "q_crit");
  ASSERT_GE(i, 0);
  EXPECT_NEAR(Num(sh, i, "mean"), 102, 1e-9);
  EXPECT_NEAR(Num(sh, i, "sd"), 10, 1e-9);
  EXPECT_NEAR(Num(sh, i, "ref_sd"), 10, 1e-9);
  EXPECT_NEAR(Num(sh, i, "shift"), 2, 1e-9);
  EXPECT_NEAR(Num(sh, i, "shift_sd"), 0.2, 1e-9);
  EXPECT_NEAR(Num(sh, i, "se_sd"), std::sqrt(2.0 / 3.0), 1e-9);
  EXPECT_NEAR(Num(sh, i, "shift_se"), 2.0 / std::sqrt(200.0 / 3.0), 1e-9);
  // Seeded charts replace the per-job ones: shifts with error bars, one panel per quantity.
  ASSERT_EQ(r->charts_size(), 2);
  EXPECT_EQ(r->charts(0).y_error_column(), "se_sd");
  EXPECT_EQ(r->charts(0).panel_column(), "quantity");
  EXPECT_EQ(r->charts(1).highlight_column(), "pareto");
  EXPECT_TRUE(HasNote(*r, "3 with >= 2 seeds"));
}

TEST(StudySpeedAccuracyTest, APeakStrainOnTheSampleGridIsJudgedAgainstTheGrid) {
  // Three reference seeds peak at the same sample (SD 0 but for rounding), a second setting
  // 6e-6 earlier: without a floor that shift reads as 1e9 SDs. The floor is the grid's
  // quantization noise, strain_interval / sqrt(12) = 0.002 / 3.4641 = 5.7735e-4.
  std::vector<StudyJob> jobs;
  int k = 0;
  for (int si = 0; si < 2; ++si)
    for (int seed = 1; seed <= 3; ++seed) {
      StudyJob j = Completed(Id(k++), 100e3);
      j.job.mutable_spec()->set_seed(static_cast<uint64_t>(seed));
      j.job.mutable_spec()->mutable_sampling()->set_strain_interval(0.002);
      j.job.mutable_spec()->mutable_numerics()->set_time_step_factor(si == 0 ? 0.3 : 0.05);
      j.job.mutable_result()->set_eps_ax_peak(si == 0 ? 0.082 + 1e-17 * seed : 0.082 - 6e-6);
      j.job.mutable_result()->set_q_crit_pa((100.0 + seed + si) * 1e3);  // +1 SD at 0.05
      jobs.push_back(j);
    }
  auto r = Analyze(Req(v1::ANALYSIS_KIND_SPEED_ACCURACY), jobs);
  ASSERT_TRUE(r.ok()) << r.status().message();
  const auto& sh = Table(*r, "shifts");
  const int i = ShiftRow(sh, "numerics.time_step_factor=0.05", "eps_ax_peak");
  ASSERT_GE(i, 0);
  EXPECT_NEAR(Num(sh, i, "shift_sd"), -6e-6 / (0.002 / std::sqrt(12.0)), 1e-9);
  EXPECT_EQ(Text(Table(*r, "settings"), 1, "worst_quantity"), "q_crit");
}

TEST(StudyStabilityTest, TheTimeStepAgainstTheDensePackingBound) {
  StudyJob ok = Completed("ok", 100e3), bad = Failed("bad", v1::FAILURE_REASON_ENERGY_GROWTH, "e");
  ok.job.mutable_result()->set_dt_s(1e-5);
  ok.job.mutable_result()->set_dt_crit_s(5e-5);
  ok.job.mutable_result()->set_dt_crit_packing_s(2.5e-5);  // bound factor 0.5, dt 0.4 of it
  bad.job.mutable_result()->set_dt_s(3e-5);
  bad.job.mutable_result()->set_dt_crit_s(5e-5);
  bad.job.mutable_result()->set_dt_crit_packing_s(2e-5);  // 1.5 times the bound
  auto r = Analyze(Req(v1::ANALYSIS_KIND_STABILITY), {ok, bad});
  ASSERT_TRUE(r.ok()) << r.status().message();
  ExpectWellFormed(*r);
  const auto& t = Table(*r, "runs");
  EXPECT_DOUBLE_EQ(Num(t, 0, "bound_factor"), 0.5);
  EXPECT_NEAR(Num(t, 0, "dt_over_bound"), 0.4, 1e-12);
  EXPECT_NEAR(Num(t, 1, "dt_over_bound"), 1.5, 1e-12);
  ASSERT_EQ(r->charts_size(), 2);
  EXPECT_EQ(r->charts(1).y_columns(0), "dt_over_bound");
  ASSERT_EQ(r->charts(1).y_reference_lines_size(), 1);
  EXPECT_EQ(r->charts(1).y_reference_lines(0), 1.0);
}

TEST(StudyStabilityTest, FailuresAreTheDataAndUnfinishedJobsAreLeftOut) {
  auto job = [](const std::string& id, double dt, double en, double gain) {
    StudyJob j = Completed(id, 100e3);
    auto* s = j.job.mutable_spec();
    s->mutable_numerics()->set_time_step_factor(dt);
    for (auto* c : {s->mutable_material()->mutable_particle_particle(),
                    s->mutable_material()->mutable_particle_wall()}) {
      c->set_restitution_min(en);
      c->set_restitution_max(en);
    }
    s->mutable_compaction()->set_servo_gain(gain);
    s->mutable_shear()->set_servo_gain(gain);
    j.job.mutable_result()->set_steps(5000);
    return j;
  };
  StudyJob ok = job("ok", 0.1, 0.5, 0.25);
  StudyJob blow = job("blow", 2.5, 0.99, 0.25);
  blow.job.clear_result();
  blow.job.set_state(v1::JOB_STATE_FAILED);
  blow.job.set_failure_reason(v1::FAILURE_REASON_ENERGY_GROWTH);
  blow.job.set_error("energy grew 3x beyond the work put in");
  blow.job.set_started_unix_ms(1000);
  blow.job.set_finished_unix_ms(3500);
  blow.job.mutable_last_sample()->set_phase(v1::PHASE_COMPACTION);
  blow.job.mutable_last_sample()->set_step(1234);
  StudyJob blow2 = blow;
  blow2.job.set_id("blow2");
  blow2.job.mutable_spec()->mutable_numerics()->set_time_step_factor(1.5);
  blow2.job.mutable_spec()->mutable_compaction()->set_servo_gain(1.0);
  StudyJob queued = job("q", 1.0, 0.5, 1.0);
  queued.job.set_state(v1::JOB_STATE_QUEUED);
  auto r = Analyze(Req(v1::ANALYSIS_KIND_STABILITY), {ok, blow, blow2, queued});
  ASSERT_TRUE(r.ok());
  ExpectWellFormed(*r);
  const auto& t = Table(*r, "runs");
  ASSERT_EQ(t.rows_size(), 3);
  EXPECT_EQ(Text(t, 0, "outcome"), "COMPLETED");
  EXPECT_DOUBLE_EQ(Num(t, 0, "steps"), 5000);
  EXPECT_DOUBLE_EQ(Num(t, 0, "e_n"), 0.5);
  EXPECT_EQ(Text(t, 1, "outcome"), "ENERGY_GROWTH");
  EXPECT_EQ(Text(t, 1, "phase"), "compaction");
  EXPECT_TRUE(Missing(t, 1, "eps_ax"));
  EXPECT_DOUBLE_EQ(Num(t, 1, "steps"), 1234);
  EXPECT_DOUBLE_EQ(Num(t, 1, "wall_time"), 2.5);
  EXPECT_EQ(Text(t, 1, "error"), "energy grew 3x beyond the work put in");
  EXPECT_DOUBLE_EQ(Num(t, 2, "servo_gain"), 1.0);
  const auto& o = Table(*r, "outcomes");
  ASSERT_EQ(o.rows_size(), 2);
  EXPECT_EQ(Text(o, 1, "outcome"), "ENERGY_GROWTH");
  EXPECT_DOUBLE_EQ(Num(o, 1, "jobs"), 2);
  EXPECT_DOUBLE_EQ(Num(o, 1, "dt_factor_min"), 1.5);
  EXPECT_DOUBLE_EQ(Num(o, 1, "dt_factor_max"), 2.5);
  EXPECT_TRUE(HasNote(*r, "q QUEUED"));
  ASSERT_EQ(r->charts_size(), 1);
  EXPECT_EQ(r->charts(0).panel_column(), "servo_gain");
  EXPECT_EQ(r->charts(0).series_column(), "outcome");
}

TEST(StudyRequestTest, BadRequestsNameTheField) {
  std::vector<StudyJob> jobs = {Completed("a", 1e3)};
  auto code_and_field = [&](const v1::AnalyzeRequest& req, const std::string& field) {
    auto r = Analyze(req, jobs);
    EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument) << field;
    EXPECT_EQ(r.status().message().rfind(field + ":", 0), 0u) << r.status().message();
  };
  auto req = Req(v1::ANALYSIS_KIND_UNSPECIFIED);
  code_and_field(req, "kind");
  req.set_kind(static_cast<v1::AnalysisKind>(42));
  code_and_field(req, "kind");
  req = Req(v1::ANALYSIS_KIND_RVE);
  req.set_grid_step(-0.1);
  code_and_field(req, "grid_step");
  req = Req(v1::ANALYSIS_KIND_RVE);
  req.set_grid_eps_max(NAN);
  code_and_field(req, "grid_eps_max");
  req = Req(v1::ANALYSIS_KIND_CSL);
  req.set_split_pressure_pa(-1);
  code_and_field(req, "split_pressure_pa");
  req = Req(v1::ANALYSIS_KIND_RATTLERS);
  req.set_max_curve_points(-3);
  code_and_field(req, "max_curve_points");
  req = Req(v1::ANALYSIS_KIND_CSL);
  req.set_reference_job_id("a");
  code_and_field(req, "reference_job_id");
  req = Req(v1::ANALYSIS_KIND_CSL);
  req.clear_campaign_id();
  code_and_field(req, "campaign_id");
  // Names round-trip for the CLI.
  for (int k = 1; k <= 6; ++k) {
    const auto kind = static_cast<v1::AnalysisKind>(k);
    EXPECT_EQ(ParseAnalysisKind(AnalysisKindName(kind)), kind);
  }
  EXPECT_EQ(ParseAnalysisKind("cls"), v1::ANALYSIS_KIND_UNSPECIFIED);
  EXPECT_TRUE(NeedsCurves(v1::ANALYSIS_KIND_RVE));
  EXPECT_TRUE(NeedsCurves(v1::ANALYSIS_KIND_CSL));  // figure 2
  EXPECT_FALSE(NeedsCurves(v1::ANALYSIS_KIND_COMPACTION));
}

}  // namespace
}  // namespace triax::analysis
