// client/report/progress.h: the watch / run --local progress line fits the terminal, one
// progress runs over the whole test, compaction's line shows p and u_F against their
// targets, and shear's ETA is extrapolated from its own rate (compaction time is not counted
// at shear's rate).
#include "client/report/progress.h"

#include <gtest/gtest.h>

#include <cstdlib>

namespace triax::client {
namespace {

v1::JobSpec Spec() {
  v1::JobSpec s;
  s.set_num_clumps(7500);
  s.set_confining_pressure_pa(1e5);
  s.mutable_compaction()->set_unbalanced_max(1e-2);
  s.mutable_shear()->set_stop_strain(0.8);
  return s;
}

v1::Sample Sample(v1::Phase phase, double wall_s, double p_pa, double u, double eps_ax) {
  v1::Sample s;
  s.set_phase(phase);
  s.set_wall_time_s(wall_s);
  s.set_p_pa(p_pa);
  s.set_unbalanced(u);
  s.set_eps_ax(eps_ax);
  s.set_q_pa(123456.789);
  s.set_eps_v(-0.012345);
  s.set_rattlers(1234);
  return s;
}

TEST(Progress, TheLineFitsEveryTerminalWidth) {
  ProgressTracker t(Spec());
  t.Add(Sample(v1::PHASE_SHEAR, 100, 1e5, 0.001, 0.4));
  for (int w : {20, 40, 60, 79, 80, 81, 120, 200}) {
    const std::string line = t.Line(w);
    EXPECT_LT(static_cast<int>(line.size()), w) << w << ": " << line;
    EXPECT_EQ(line.front(), '[') << line;
    EXPECT_NE(line.find("%"), std::string::npos) << line;
  }
  // On 80 columns the whole line is there: phase, eps_ax, q, eps_V, rattlers, ETA.
  const std::string l80 = t.Line(80);
  for (const char* part : {"shear", "eps_ax=0.4000", "ETA", "q=123.5kPa"})
    EXPECT_NE(l80.find(part), std::string::npos) << part << " in " << l80;
  EXPECT_NE(t.Line(200).find("rattlers=1234 (16.5%)"), std::string::npos) << t.Line(200);
}

// One progress over the whole test: compaction fills the first 20 %, shear the rest; it
// never goes back (it used to be one per phase: 100 % at compaction's end, then 20 %...).
TEST(Progress, OneProgressOverTheWholeTestNeverGoingBack) {
  constexpr double kShare = protocol::ProgressEstimator::kCompactionShare;
  ProgressTracker t(Spec());
  t.Add(Sample(v1::PHASE_COMPACTION, 0, 0, 0, 0));
  EXPECT_EQ(t.progress(), 0);
  t.Add(Sample(v1::PHASE_COMPACTION, 1, 5e4, 0.3, 0));
  EXPECT_NEAR(t.progress(), kShare * 0.25, 1e-12);        // half the pressure
  EXPECT_NEAR(t.eta_s(), 1.0 * (1 - 0.05) / 0.05, 1e-9);  // the whole test at this rate
  t.Add(Sample(v1::PHASE_COMPACTION, 2, 1e5, 1.0, 0));    // P_c reached, u_F at its largest
  EXPECT_NEAR(t.progress(), kShare * 0.5, 1e-12);
  t.Add(Sample(v1::PHASE_COMPACTION, 3, 1e5, 0.1, 0));  // half way to 1e-2 in log
  EXPECT_NEAR(t.progress(), kShare * 0.75, 1e-12);
  EXPECT_NE(t.Line(80).find(" 15% compaction"), std::string::npos) << t.Line(80);
  t.Add(Sample(v1::PHASE_COMPACTION, 3.5, 0.999e5, 0.5, 0));  // never backwards
  EXPECT_NEAR(t.progress(), kShare * 0.75, 1e-12);
  t.Add(Sample(v1::PHASE_COMPACTION, 4, 1e5, 0.005, 0));  // compaction done
  EXPECT_NEAR(t.progress(), kShare, 1e-12);
  // Shear still to come: the ETA is the whole test's, not 0 ("97 %, ETA 0 s").
  EXPECT_NEAR(t.eta_s(), 4.0 * (1 - kShare) / kShare, 1e-9);
  double before = t.progress();
  for (double eps : {0.0, 0.004, 0.2, 0.4, 0.8}) {
    t.Add(Sample(v1::PHASE_SHEAR, 5 + 10 * eps, 1e5, 0.01, eps));
    EXPECT_GE(t.progress(), before) << eps;
    before = t.progress();
    if (eps == 0.4) {
      EXPECT_NEAR(t.progress(), kShare + (1 - kShare) * 0.5, 1e-12);
    }
  }
  EXPECT_EQ(t.progress(), 1.0);
  EXPECT_EQ(t.eta_s(), 0);
}

// During compaction the line says what compaction waits for: p against P_c and u_F against
// its gate, not eps_ax and eps_V of a box still shrinking from its cloud.
TEST(Progress, CompactionLineShowsPressureAndUnbalancedForceAgainstTheirTargets) {
  ProgressTracker t(Spec());
  v1::Sample s = Sample(v1::PHASE_COMPACTION, 2, 97.3e3, 0.034, 0.52);
  s.set_eps_v(1.456);
  s.set_e(0.6123);
  t.Add(s);
  const std::string line = t.Line(120);
  for (const char* part : {"compaction", "p=97.3/100kPa", "u_F=0.034/0.01", "ETA", "e=0.6123"})
    EXPECT_NE(line.find(part), std::string::npos) << part << " in " << line;
  for (const char* part : {"eps_ax", "eps_V", "q="})
    EXPECT_EQ(line.find(part), std::string::npos) << part << " in " << line;
  EXPECT_NE(t.Record().find("p_kpa=97.3 u_f=0.034"), std::string::npos) << t.Record();
  // The targets of this job, not the study's defaults.
  v1::JobSpec low = Spec();
  low.set_confining_pressure_pa(250);
  low.mutable_compaction()->set_unbalanced_max(1e-3);
  ProgressTracker l(low);
  l.Add(Sample(v1::PHASE_COMPACTION, 2, 240, 0.5, 0.1));
  EXPECT_NE(l.Line(120).find("p=0.24/0.25kPa u_F=0.5/0.001"), std::string::npos) << l.Line(120);
}

TEST(Progress, ShearEtaCountsShearTimeOnly) {
  ProgressTracker t(Spec());
  t.Add(Sample(v1::PHASE_COMPACTION, 0, 0, 0, 0));
  t.Add(Sample(v1::PHASE_COMPACTION, 50, 1e5, 0.005, 0));  // 50 s of compaction
  t.Add(Sample(v1::PHASE_SHEAR, 60, 1e5, 0.005, 0.2));     // 10 s for a quarter of shear
  EXPECT_NEAR(t.progress(), 0.2 + 0.8 * 0.25, 1e-12);
  EXPECT_NEAR(t.eta_s(), 30.0, 1e-9);  // not 60 s * 3 = 180 s
  EXPECT_EQ(FormatEta(30), "30s");
  EXPECT_EQ(FormatEta(185), "3m05s");
  EXPECT_EQ(FormatEta(-1), "--");
}

TEST(Progress, TerminalWidthFromColumnsElseEighty) {
  setenv("COLUMNS", "132", 1);
  EXPECT_EQ(TerminalWidth(-1), 132);
  setenv("COLUMNS", "junk", 1);
  EXPECT_EQ(TerminalWidth(-1), 80);  // not a terminal, no usable COLUMNS
  unsetenv("COLUMNS");
  EXPECT_EQ(TerminalWidth(-1), 80);
}

}  // namespace
}  // namespace triax::client
