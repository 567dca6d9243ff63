// The triaxial protocol (SPEC §3-§4) on small samples: servo, e_0 trends, measurements,
// resume, cancellation, failures.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <memory>
#include <set>
#include <thread>

#include "dem/simulation.h"
#include "triaxial/compaction.h"
#include "triaxial/measure.h"
#include "triaxial/runner.h"
#include "triaxial/sample.h"

namespace triax::protocol {
namespace {

// A small, fast test: N clumps, shear fast (I_n 5e-4) and short.
v1::JobSpec Small(int n, double pc, double phi_comp, double stop_strain) {
  v1::JobSpec s;
  s.set_num_clumps(n);
  s.set_confining_pressure_pa(pc);
  s.mutable_compaction()->set_friction_deg(phi_comp);
  s.mutable_compaction()->set_max_wall_speed_m_s(1.0);
  s.mutable_shear()->set_inertial_number(5e-4);
  s.mutable_shear()->set_stop_strain(stop_strain);
  s.mutable_shear()->set_critical_strain_min(0.5 * stop_strain);
  s.mutable_sampling()->set_strain_interval(0.002);
  s.mutable_sampling()->set_compaction_interval_steps(500);
  s.set_seed(3);
  return s;
}

struct Recorded {
  JobOutcome outcome;
  std::vector<v1::Sample> samples;
};

Recorded RunSpec(const v1::JobSpec& spec) {
  Recorded r;
  RunCallbacks cb;
  cb.on_sample = [&](const v1::Sample& s) { r.samples.push_back(s); };
  r.outcome = RunTriaxialTest(spec, cb);
  return r;
}

double LastCompactionPressure(const Recorded& r) {
  double p = 0.0;
  for (const auto& s : r.samples)
    if (s.phase() == v1::PHASE_COMPACTION) p = s.p_pa();
  return p;
}

// Two samples equal in every field but the wall clock.
::testing::AssertionResult SameButWallTime(const v1::Sample& x, const v1::Sample& y) {
  v1::Sample a = x, b = y;
  a.clear_wall_time_s();
  b.clear_wall_time_s();
  if (a.SerializeAsString() == b.SerializeAsString()) return ::testing::AssertionSuccess();
  return ::testing::AssertionFailure() << "seq " << x.seq() << " differs";
}

// A loose cloud of n clumps with the default engine, initialized.
std::unique_ptr<dem::Simulation> InitializedCloud(int n) {
  CloudSpec cloud;
  cloud.n = n;
  auto sim = GenerateCloud(dem::ClumpTemplate::Tetrahedral(), dem::Material{}, dem::EngineOptions{},
                           cloud);
  EXPECT_TRUE(sim.ok());
  if (!sim.ok()) return nullptr;
  EXPECT_TRUE((*sim)->Initialize().ok());
  return std::move(*sim);
}

TEST(ServoTest, ReachesAndHoldsConfiningPressureAt1And100kPa) {
  for (double pc : {1e3, 100e3}) {
    // At the study's I_n and the default time step (factor 0.3). The lateral error grows
    // with dt x the strain rate: at 1 kPa, RMS 0.75 % / 0.70 % here (0.34 / 0.39 % at factor
    // 0.1); at I_n 5e-4 and factor 0.3 it reaches 1.0 / 1.7 % (docs/results.md).
    v1::JobSpec spec = Small(300, pc, 5.0, 0.03);
    spec.mutable_shear()->set_inertial_number(2e-4);
    Recorded r = RunSpec(spec);
    ASSERT_EQ(r.outcome.state, v1::JOB_STATE_COMPLETED) << r.outcome.message;
    // The last compaction sample is the state at the stop rule: 0.995 P_c < P_w < 1.005 P_c.
    EXPECT_NEAR(LastCompactionPressure(r) / pc, 1.0, 0.005) << pc;
    const v1::Sample* last = nullptr;
    for (const auto& s : r.samples)
      if (s.phase() == v1::PHASE_COMPACTION) last = &s;
    ASSERT_NE(last, nullptr);
    EXPECT_LT(last->unbalanced(), 1e-2);
    // Shear: each lateral wall holds P_c within 1% RMS.
    double sx = 0, sy = 0;
    int n = 0;
    for (const auto& s : r.samples) {
      if (s.phase() != v1::PHASE_SHEAR) continue;
      sx += std::pow(s.sigma_x_pa() / pc - 1.0, 2);
      sy += std::pow(s.sigma_y_pa() / pc - 1.0, 2);
      ++n;
    }
    ASSERT_GT(n, 10);
    EXPECT_LT(std::sqrt(sx / n), 0.01) << "P_c " << pc;
    EXPECT_LT(std::sqrt(sy / n), 0.01) << "P_c " << pc;
    EXPECT_GT(r.outcome.result.q_peak_pa(), 0.0);
  }
}

double E0(double pc, double phi) {
  v1::JobSpec s = Small(250, pc, phi, 0.002);
  Recorded r = RunSpec(s);
  EXPECT_EQ(r.outcome.state, v1::JOB_STATE_COMPLETED) << r.outcome.message;
  return r.outcome.result.e0();
}

TEST(CompactionTest, E0FallsWithCompactionFrictionAndWithPressure) {
  // SPEC §3 / Table 2: low phi_comp gives dense samples; at fixed phi_comp, higher P_c denser.
  const double loose = E0(100e3, 27.0), dense = E0(100e3, 0.01);
  EXPECT_GT(loose, dense + 0.03) << loose << " " << dense;
  const double low_p = E0(1e3, 10.0), high_p = E0(400e3, 10.0);
  EXPECT_GT(low_p, high_p) << low_p << " " << high_p;
}

TEST(CompactionTest, ServoMemoryIsAGeometricSeriesOnFreeWallsAndStillMeetsTheStopRule) {
  // A wall touching nothing asks for the cap; with memory m its speed after k steps is
  // gain cap (1 - m^k) / (1 - m) (YADE's steady-flow servo), beyond the cap from k = 3 on.
  auto sim = InitializedCloud(60);
  ASSERT_NE(sim, nullptr);
  dem::Simulation& s = *sim;
  CompactionControl c;
  c.pressure_pa = 100e3;
  c.servo_gain = 0.75;
  c.servo_memory = 0.8;
  c.max_wall_speed_m_s = 0.1;
  const Compactor compactor(c);
  double expected = 0.0;
  for (int k = 1; k <= 12; ++k) {
    for (int i = 0; i < 6; ++i) ASSERT_EQ(s.wall(i).contacts, 0) << "step " << k;
    compactor.Servo(s);
    expected = 0.75 * 0.1 + 0.8 * expected;
    for (int a = 0; a < 3; ++a)
      for (dem::Side side : {dem::Side::kLo, dem::Side::kHi})
        EXPECT_NEAR(s.box().InwardSpeed(a, side), expected, 1e-12) << "step " << k;
    ASSERT_TRUE(s.Step(1).ok());
  }
  EXPECT_GT(expected, 0.3);  // 0.75 x 0.1 x (1 - 0.8^12) / 0.2 = 0.349 m/s, 3.5x the cap
  // Without memory the same free wall moves at the cap.
  CompactionControl plain = c;
  plain.servo_memory = 0.0;
  Compactor(plain).Servo(s);
  EXPECT_DOUBLE_EQ(s.box().InwardSpeed(0, dem::Side::kLo), 0.1);

  // A whole compaction with it ends on the same stop rule.
  v1::JobSpec spec = Small(250, 100e3, 27.0, 0.002);
  spec.mutable_compaction()->set_servo_gain(0.75);
  spec.mutable_compaction()->set_servo_memory(0.8);
  spec.mutable_compaction()->set_servo_memory_dead_band(false);
  Recorded r = RunSpec(spec);
  ASSERT_EQ(r.outcome.state, v1::JOB_STATE_COMPLETED) << r.outcome.message;
  EXPECT_NEAR(LastCompactionPressure(r) / 100e3, 1.0, 0.005);
  // With the dead band as well: the same stop rule, and another trajectory.
  spec.mutable_compaction()->set_servo_memory_dead_band(true);
  Recorded held = RunSpec(spec);
  ASSERT_EQ(held.outcome.state, v1::JOB_STATE_COMPLETED) << held.outcome.message;
  EXPECT_NEAR(LastCompactionPressure(held) / 100e3, 1.0, 0.005);
  EXPECT_NE(held.outcome.result.e0(), r.outcome.result.e0());
}

// YADE's servo divides by K_n alone; at small time steps the dashpot's c_n/dt outgrows K_n,
// the wall's one-step response is twice what that form expects and its walls lock into a
// limit cycle (SERVO_STALLED at factors <= 0.1 here). Over K_n + c_n/dt the same servo
// compacts at every factor, in about the same simulated time.
TEST(CompactionTest, TheMemoryServoCompactsAtSmallTimeSteps) {
  std::vector<double> simulated_s;
  for (double factor : {0.05, 0.3}) {
    v1::JobSpec spec = Small(150, 50e3, 5.0, 0.0005);
    spec.mutable_numerics()->set_time_step_factor(factor);
    Recorded r = RunSpec(spec);
    ASSERT_EQ(r.outcome.state, v1::JOB_STATE_COMPLETED) << factor << ": " << r.outcome.message;
    EXPECT_NEAR(LastCompactionPressure(r) / 50e3, 1.0, 0.005) << factor;
    simulated_s.push_back(r.outcome.result.compaction().simulated_time_s());
  }
  EXPECT_NEAR(simulated_s[0] / simulated_s[1], 1.0, 0.5);
}

TEST(CompactionTest, TargetE0ModeLowersFrictionUntilReached) {
  v1::JobSpec s = Small(250, 100e3, 27.0, 0.002);
  s.mutable_compaction()->set_target_e0(0.62);
  Recorded r = RunSpec(s);
  ASSERT_EQ(r.outcome.state, v1::JOB_STATE_COMPLETED) << r.outcome.message;
  EXPECT_LT(r.outcome.result.e0(), 0.62 + 0.02);
  EXPECT_LT(r.outcome.result.compaction_friction_deg(), 27.0);
}

TEST(MeasureTest, StrainsVoidRatiosAndRattlersAgainstIndependentCounts) {
  auto sim = InitializedCloud(150);
  ASSERT_NE(sim, nullptr);
  dem::Simulation& s = *sim;
  const Vec3 l0 = BoxLengths(s);
  CompactionSpec cs;
  cs.pressure_pa = 10e3;
  cs.friction_deg = 20.0;
  ASSERT_TRUE(CompactIsotropic(s, cs).ok());
  const v1::Sample m = Measure(s, l0, v1::PHASE_COMPACTION, 0, 0.0);
  // Strains from the wall positions directly.
  double eps_v = 0.0;
  for (int a = 0; a < 3; ++a)
    eps_v += std::log(l0[a] / (s.wall(2 * a + 1).point_m[a] - s.wall(2 * a).point_m[a]));
  EXPECT_NEAR(m.eps_v(), eps_v, 1e-12);
  // Rattlers by brute force: body pairs with a touching sphere pair, plus wall contacts.
  std::vector<int> contacts(s.num_bodies(), 0);
  std::set<std::pair<int, int>> pairs;
  int pp = 0;
  for (int a = 0; a < s.num_spheres(); ++a) {
    for (int b = a + 1; b < s.num_spheres(); ++b) {
      const int ba = s.sphere_body(a), bb = s.sphere_body(b);
      if (ba == bb) continue;
      const double rs = s.sphere_radius(a) + s.sphere_radius(b);
      if ((s.sphere_position(a) - s.sphere_position(b)).squaredNorm() < rs * rs &&
          pairs.insert({std::min(ba, bb), std::max(ba, bb)}).second) {
        ++contacts[ba];
        ++contacts[bb];
        ++pp;
      }
    }
  }
  std::set<std::pair<int, int>> wall_pairs;
  for (int a = 0; a < s.num_spheres(); ++a)
    for (int w = 0; w < 6; ++w)
      if (s.wall(w).Distance(s.sphere_position(a)) < s.sphere_radius(a) &&
          wall_pairs.insert({s.sphere_body(a), w}).second)
        ++contacts[s.sphere_body(a)];
  int rattlers = 0;
  for (int c : contacts) rattlers += c <= 1;
  EXPECT_EQ(m.rattlers(), rattlers);
  EXPECT_NEAR(m.z(), 2.0 * pp / s.num_bodies(), 1e-12);
  EXPECT_GT(pp, s.num_bodies());  // a loaded network
  // Eq. 5 with the union volume of SPEC §1 and the box between the wall planes.
  const Vec3 l = BoxLengths(s);
  const double v_box = l.prod(), v_clp = dem::ClumpTemplate::Tetrahedral().volume_m3();
  const double v_part = s.num_bodies() * v_clp;
  EXPECT_NEAR(m.e(), v_box / v_part - 1.0, 1e-12);
  EXPECT_NEAR(m.e_wor(), (v_box - v_part + rattlers * v_clp) / (v_part - rattlers * v_clp), 1e-12);
  // Stresses: q and p from the wall stresses.
  EXPECT_NEAR(m.p_pa(), (m.sigma_x_pa() + m.sigma_y_pa() + m.sigma_z_pa()) / 3, 1e-9);
  EXPECT_NEAR(m.q_pa(), m.sigma_z_pa() - 0.5 * (m.sigma_x_pa() + m.sigma_y_pa()), 1e-9);
  EXPECT_NEAR(m.p_pa() / 10e3, 1.0, 0.005);
  // The contact forces' stress (Love-Weber over the box) against the walls' at equilibrium:
  // the same mean stress within the stop rule's slack (u_F < 0.01), a deviator near zero.
  ASSERT_TRUE(m.has_p_contact_pa());
  EXPECT_NEAR(m.p_contact_pa() / m.p_pa(), 1.0, 0.02);
  EXPECT_LT(std::abs(m.q_contact_pa()), 0.05 * m.p_pa());
  // One clump size: the rattlers' volume share is their count over N.
  EXPECT_NEAR(m.rattler_volume_fraction(), static_cast<double>(m.rattlers()) / s.num_bodies(),
              1e-12);
}

TEST(ResumeTest, ResumedRunGivesTheSameSamples) {
  v1::JobSpec spec = Small(120, 50e3, 5.0, 0.04);
  Recorded straight = RunSpec(spec);
  ASSERT_EQ(straight.outcome.state, v1::JOB_STATE_COMPLETED) << straight.outcome.message;
  // Checkpoint at every sample; keep the one taken in mid-shear.
  std::vector<std::pair<std::string, int64_t>> ckpts;
  RunCallbacks cb;
  cb.checkpoint_interval_s = 1e-9;
  cb.on_checkpoint = [&](const std::string& b, int64_t seq) { ckpts.emplace_back(b, seq); };
  Recorded first = RunSpec(spec);  // reference count of samples
  std::vector<v1::Sample> dummy;
  cb.on_sample = [&](const v1::Sample& s) { dummy.push_back(s); };
  JobOutcome o = RunTriaxialTest(spec, cb);
  ASSERT_EQ(o.state, v1::JOB_STATE_COMPLETED);
  ASSERT_GT(ckpts.size(), 10u);
  const auto& [bytes, next_seq] = ckpts[ckpts.size() * 2 / 3];
  std::vector<v1::Sample> resumed;
  RunCallbacks cb2;
  cb2.on_sample = [&](const v1::Sample& s) { resumed.push_back(s); };
  JobOutcome o2 = ResumeTriaxialTest(bytes, cb2);
  ASSERT_EQ(o2.state, v1::JOB_STATE_COMPLETED) << o2.message;
  ASSERT_EQ(resumed.front().seq(), next_seq);
  ASSERT_EQ(static_cast<int64_t>(resumed.size()),
            static_cast<int64_t>(straight.samples.size()) - next_seq);
  for (const auto& s : resumed) ASSERT_TRUE(SameButWallTime(s, straight.samples[s.seq()]));
  EXPECT_EQ(o2.result.q_crit_pa(), straight.outcome.result.q_crit_pa());
  EXPECT_EQ(o2.result.e_crit(), straight.outcome.result.e_crit());
  // A corrupt checkpoint is refused with a reason.
  std::string bad = bytes;
  bad[bad.size() / 2] ^= 1;
  JobOutcome o3 = ResumeTriaxialTest(bad, cb2);
  EXPECT_EQ(o3.state, v1::JOB_STATE_FAILED);
  EXPECT_NE(o3.message.find("checkpoint"), std::string::npos);
  // Issue 30 item 8: given the job's spec, a checkpoint of another spec (another seed's
  // job, its bytes intact) is refused before a step is run; the job's own is taken, also
  // when the job's spec is the stored (resolved) one.
  v1::JobSpec other = spec;
  other.set_seed(spec.seed() + 1);
  resumed.clear();
  JobOutcome o4 = ResumeTriaxialTest(bytes, cb2, {}, &other);
  EXPECT_EQ(o4.state, v1::JOB_STATE_FAILED);
  EXPECT_EQ(o4.reason, v1::FAILURE_REASON_INTERNAL);
  EXPECT_NE(o4.message.find("another spec"), std::string::npos) << o4.message;
  EXPECT_TRUE(resumed.empty());
  const v1::JobSpec stored = WithDefaults(spec);
  JobOutcome o5 = ResumeTriaxialTest(bytes, cb2, {}, &stored);
  EXPECT_EQ(o5.state, v1::JOB_STATE_COMPLETED) << o5.message;
  EXPECT_EQ(o5.result.q_crit_pa(), straight.outcome.result.q_crit_pa());
}

TEST(ResumeTest, AResumeInMidCompactionWithServoMemoryGivesTheSameSamples) {
  // The memory servo's state is the walls' own velocity, which the checkpoint holds.
  v1::JobSpec spec = Small(120, 50e3, 27.0, 0.01);
  spec.mutable_compaction()->set_servo_gain(0.75);
  spec.mutable_compaction()->set_servo_memory(0.8);
  spec.mutable_sampling()->set_compaction_interval_steps(100);
  Recorded straight = RunSpec(spec);
  ASSERT_EQ(straight.outcome.state, v1::JOB_STATE_COMPLETED) << straight.outcome.message;
  std::vector<std::pair<std::string, int64_t>> ckpts;
  RunCallbacks cb;
  cb.checkpoint_interval_s = 1e-9;
  cb.on_checkpoint = [&](const std::string& b, int64_t seq) { ckpts.emplace_back(b, seq); };
  ASSERT_EQ(RunTriaxialTest(spec, cb).state, v1::JOB_STATE_COMPLETED);
  // The last checkpoint whose next sample is still a compaction sample.
  const std::pair<std::string, int64_t>* mid = nullptr;
  for (const auto& c : ckpts)
    if (c.second > 2 && c.second < static_cast<int64_t>(straight.samples.size()) &&
        straight.samples[c.second].phase() == v1::PHASE_COMPACTION)
      mid = &c;
  ASSERT_NE(mid, nullptr);
  std::vector<v1::Sample> resumed;
  RunCallbacks cb2;
  cb2.on_sample = [&](const v1::Sample& s) { resumed.push_back(s); };
  JobOutcome o2 = ResumeTriaxialTest(mid->first, cb2);
  ASSERT_EQ(o2.state, v1::JOB_STATE_COMPLETED) << o2.message;
  ASSERT_EQ(static_cast<int64_t>(resumed.size()),
            static_cast<int64_t>(straight.samples.size()) - mid->second);
  for (const auto& s : resumed) ASSERT_TRUE(SameButWallTime(s, straight.samples[s.seq()]));
  EXPECT_EQ(o2.result.e0(), straight.outcome.result.e0());
}

// The second contact model through the whole protocol: a Hertz-Mindlin job compacts to P_c,
// shears with the lateral servo holding P_c, and resumes from a mid-shear checkpoint to the
// same samples (the model and its histories are in the checkpoint).
TEST(HertzJobTest, HertzMindlinJobHoldsPressureAndResumesExactly) {
  v1::JobSpec spec = Small(120, 50e3, 5.0, 0.03);
  spec.mutable_material()->set_contact_model(v1::CONTACT_MODEL_HERTZ_MINDLIN);
  std::vector<std::string> ckpts;
  std::vector<v1::Sample> straight;
  RunCallbacks cb;
  cb.checkpoint_interval_s = 1e-9;
  cb.on_checkpoint = [&](const std::string& b, int64_t) { ckpts.push_back(b); };
  cb.on_sample = [&](const v1::Sample& s) { straight.push_back(s); };
  JobOutcome o = RunTriaxialTest(spec, cb);
  ASSERT_EQ(o.state, v1::JOB_STATE_COMPLETED) << o.message;
  const v1::Sample& last = straight.back();
  EXPECT_NEAR(0.5 * (last.sigma_x_pa() + last.sigma_y_pa()) / 50e3, 1.0, 0.05);
  EXPECT_GT(o.result.q_crit_pa(), 0.0);
  EXPECT_TRUE(WithDefaults(spec).material().particle_particle().has_youngs_modulus_pa());
  EXPECT_FALSE(WithDefaults(Small(120, 50e3, 5.0, 0.03))
                   .material()
                   .particle_particle()
                   .has_youngs_modulus_pa());  // the linear default leaves them unset
  ASSERT_GT(ckpts.size(), 4u);
  std::vector<v1::Sample> resumed;
  RunCallbacks cb2;
  cb2.on_sample = [&](const v1::Sample& s) { resumed.push_back(s); };
  JobOutcome o2 = ResumeTriaxialTest(ckpts[ckpts.size() / 2], cb2);
  ASSERT_EQ(o2.state, v1::JOB_STATE_COMPLETED) << o2.message;
  ASSERT_FALSE(resumed.empty());
  for (const auto& s : resumed) ASSERT_TRUE(SameButWallTime(s, straight[s.seq()]));
}

// Snapshots read the engine only: same seed with and without them gives identical samples;
// they come at the end of compaction, at each snapshot_strain_interval in shear and at the
// end, each with the seq of its sample, and a resumed run repeats those it repeats.
TEST(SnapshotTest, SnapshotsFollowTheScheduleAndLeaveTheTrajectoryAlone) {
  v1::JobSpec spec = Small(60, 50e3, 5.0, 0.02);
  const Recorded plain = RunSpec(spec);
  ASSERT_EQ(plain.outcome.state, v1::JOB_STATE_COMPLETED) << plain.outcome.message;

  spec.mutable_sampling()->set_snapshot_strain_interval(0.008);
  std::vector<v1::Sample> samples;
  std::vector<v1::ParticleSnapshot> snaps;
  std::vector<std::pair<std::string, int64_t>> ckpts;
  RunCallbacks cb;
  cb.on_sample = [&](const v1::Sample& s) { samples.push_back(s); };
  cb.on_snapshot = [&](const v1::ParticleSnapshot& p) {
    ASSERT_FALSE(samples.empty());
    EXPECT_EQ(p.seq(), samples.back().seq());  // right after its sample
    snaps.push_back(p);
  };
  cb.checkpoint_interval_s = 1e-9;  // at every sample: a resume from mid-shear below
  cb.on_checkpoint = [&](const std::string& b, int64_t seq) { ckpts.emplace_back(b, seq); };
  const JobOutcome o = RunTriaxialTest(spec, cb);
  ASSERT_EQ(o.state, v1::JOB_STATE_COMPLETED) << o.message;

  ASSERT_EQ(samples.size(), plain.samples.size());
  for (size_t i = 0; i < samples.size(); ++i)
    ASSERT_TRUE(SameButWallTime(samples[i], plain.samples[i])) << "at " << i;
  EXPECT_EQ(o.result.q_crit_pa(), plain.outcome.result.q_crit_pa());

  // Compaction end, eps_ax ~0.008 and ~0.016 (the first samples at or past them), the end.
  ASSERT_EQ(snaps.size(), 4u);
  EXPECT_EQ(snaps[0].kind(), v1::SNAPSHOT_KIND_COMPACTION_END);
  EXPECT_EQ(snaps[0].phase(), v1::PHASE_COMPACTION);
  EXPECT_EQ(snaps[1].kind(), v1::SNAPSHOT_KIND_SHEAR);
  EXPECT_GE(snaps[1].eps_ax(), 0.008 - 1e-9);
  EXPECT_LT(snaps[1].eps_ax(), 0.008 + 0.002 + 1e-3);
  EXPECT_EQ(snaps[2].kind(), v1::SNAPSHOT_KIND_SHEAR);
  EXPECT_GE(snaps[2].eps_ax(), 0.016 - 1e-9);
  EXPECT_LT(snaps[2].eps_ax(), 0.016 + 0.002 + 1e-3);
  EXPECT_EQ(snaps[3].kind(), v1::SNAPSHOT_KIND_SHEAR_END);
  EXPECT_EQ(snaps[3].seq(), samples.back().seq());
  for (const v1::ParticleSnapshot& p : snaps) {
    const v1::Sample& at = samples[p.seq()];
    EXPECT_EQ(p.step(), at.step());
    EXPECT_EQ(p.eps_ax(), at.eps_ax());
    EXPECT_EQ(p.sphere_radius_m_size(), 4 * 60);
    EXPECT_EQ(p.sphere_xyz_m_size(), 3 * 4 * 60);
    EXPECT_EQ(p.clump_contacts_size(), 60);
    EXPECT_EQ(p.contact_b_size(), p.contact_a_size());
    EXPECT_EQ(p.contact_force_n_size(), p.contact_a_size());
    int rattlers = 0;
    for (int c : p.clump_contacts()) rattlers += c <= 1;
    EXPECT_EQ(rattlers, at.rattlers()) << "seq " << p.seq();
    double box_z = p.box_hi_m(2) - p.box_lo_m(2);
    EXPECT_GT(box_z, 0.0);
    for (float f : p.contact_force_n()) EXPECT_GE(f, 0.0f);
  }

  // Resume from a checkpoint taken before the second shear snapshot: it is delivered again,
  // with the same bytes.
  const auto it = std::find_if(ckpts.begin(), ckpts.end(), [&](const auto& c) {
    return c.second > snaps[1].seq() && c.second <= snaps[2].seq();
  });
  ASSERT_NE(it, ckpts.end());
  std::vector<v1::ParticleSnapshot> again;
  RunCallbacks cb2;
  cb2.on_snapshot = [&](const v1::ParticleSnapshot& p) { again.push_back(p); };
  ASSERT_EQ(ResumeTriaxialTest(it->first, cb2).state, v1::JOB_STATE_COMPLETED);
  ASSERT_EQ(again.size(), 2u);
  EXPECT_EQ(again[0].SerializeAsString(), snaps[2].SerializeAsString());
  EXPECT_EQ(again[1].SerializeAsString(), snaps[3].SerializeAsString());
}

TEST(SnapshotTest, TooManySnapshotsAreRefusedBeforeTheRun) {
  v1::JobSpec spec = WithDefaults(Small(60, 50e3, 5.0, 0.5));
  spec.mutable_sampling()->set_snapshot_strain_interval(0.001);  // 500 > 100
  const Status s = ValidateJobSpec(spec);
  EXPECT_EQ(s.code(), StatusCode::kInvalidArgument);
  EXPECT_NE(s.message().find("sampling.snapshot_strain_interval"), std::string::npos);
  spec.mutable_sampling()->set_snapshot_strain_interval(0.005);  // 100
  EXPECT_TRUE(ValidateJobSpec(spec).ok()) << ValidateJobSpec(spec).message();
}

TEST(CancelTest, StopFromAnotherThreadEndsTheRunPromptly) {
  v1::JobSpec spec = Small(400, 100e3, 5.0, 0.8);
  std::stop_source stop;
  JobOutcome o;
  std::thread t([&] { o = RunTriaxialTest(spec, RunCallbacks{}, stop.get_token()); });
  std::this_thread::sleep_for(std::chrono::milliseconds(300));
  const auto t0 = std::chrono::steady_clock::now();
  stop.request_stop();
  t.join();
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(o.state, v1::JOB_STATE_CANCELLED);
  EXPECT_LT(waited, 1.0);
}

TEST(CancelTest, ACancelNeedsNoCheckpointButAShutdownGetsOne) {
  for (bool wanted : {false, true}) {
    v1::JobSpec spec = Small(400, 100e3, 5.0, 0.8);
    std::stop_source stop;
    int checkpoints = 0;
    RunCallbacks cb;
    cb.on_checkpoint = [&](const std::string&, int64_t) { ++checkpoints; };
    cb.checkpoint_interval_s = 0.0;  // none but the one on stop
    cb.checkpoint_on_stop = [wanted] { return wanted; };
    bool stepping = false;
    cb.on_sample = [&](const v1::Sample& s) {
      if (s.step() > 0) stepping = true;  // past the set-up: the stop lands mid-compaction
      if (stepping) stop.request_stop();
    };
    const JobOutcome o = RunTriaxialTest(spec, cb, stop.get_token());
    EXPECT_EQ(o.state, v1::JOB_STATE_CANCELLED);
    EXPECT_TRUE(stepping);
    EXPECT_EQ(checkpoints, wanted ? 1 : 0) << wanted;
  }
}

// A cancel during the set-up of the largest job (200,000 clumps: ~1.3 s of generation, 0.3 s
// of Initialize here) ends it at once: generation polls the stop request. It took 3.3 s
// (generation, Initialize, then a 59 MB checkpoint) when only the steps polled it.
TEST(CancelTest, AStopDuringTheSetUpOfALargeJobEndsItPromptly) {
  v1::JobSpec spec;
  spec.set_num_clumps(200000);
  std::stop_source stop;
  int checkpoints = 0;
  RunCallbacks cb;
  cb.on_checkpoint = [&](const std::string&, int64_t) { ++checkpoints; };
  JobOutcome o;
  std::thread t([&] { o = RunTriaxialTest(spec, cb, stop.get_token()); });
  std::this_thread::sleep_for(std::chrono::milliseconds(100));  // inside generation
  const auto t0 = std::chrono::steady_clock::now();
  stop.request_stop();
  t.join();
  const double waited =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  EXPECT_EQ(o.state, v1::JOB_STATE_CANCELLED);
  EXPECT_LT(waited, 0.5);
  EXPECT_EQ(checkpoints, 0);  // no step taken: nothing to save

  // GenerateCloud itself: a stop already requested returns Cancelled before any work.
  std::stop_source done;
  done.request_stop();
  CloudSpec cloud;
  cloud.n = 200000;
  auto sim = GenerateCloud(dem::ClumpTemplate::Tetrahedral(), dem::Material{}, dem::EngineOptions{},
                           cloud, done.get_token());
  EXPECT_EQ(sim.status().code(), StatusCode::kCancelled);
  EXPECT_NE(sim.status().message().find("generation"), std::string::npos);
}

TEST(FailureTest, TooSmallSampleWallTimeAndTimeStepEndWithReasons) {
  Recorded tiny = RunSpec(Small(1, 10e3, 5.0, 0.1));
  EXPECT_EQ(tiny.outcome.state, v1::JOB_STATE_FAILED);
  EXPECT_EQ(tiny.outcome.reason, v1::FAILURE_REASON_SAMPLE_TOO_SMALL) << tiny.outcome.message;

  v1::JobSpec slow = Small(300, 100e3, 5.0, 0.8);
  slow.mutable_limits()->set_wall_time_s(0.3);
  Recorded timed = RunSpec(slow);
  EXPECT_EQ(timed.outcome.reason, v1::FAILURE_REASON_WALL_TIME_LIMIT) << timed.outcome.message;

  v1::JobSpec big_dt = Small(100, 100e3, 5.0, 0.1);
  big_dt.mutable_numerics()->set_time_step_factor(2.0);
  Recorded refused = RunSpec(big_dt);
  EXPECT_EQ(refused.outcome.reason, v1::FAILURE_REASON_TIME_STEP_TOO_LARGE);
  big_dt.mutable_numerics()->set_allow_supercritical_dt(true);
  big_dt.mutable_numerics()->set_time_step_factor(5.0);
  Recorded blown = RunSpec(big_dt);
  EXPECT_EQ(blown.outcome.state, v1::JOB_STATE_FAILED);
  EXPECT_TRUE(blown.outcome.reason == v1::FAILURE_REASON_ENERGY_GROWTH ||
              blown.outcome.reason == v1::FAILURE_REASON_NON_FINITE ||
              blown.outcome.reason == v1::FAILURE_REASON_EXCESSIVE_OVERLAP ||
              blown.outcome.reason == v1::FAILURE_REASON_THROUGH_WALL)
      << v1::FailureReason_Name(blown.outcome.reason) << ": " << blown.outcome.message;
  for (const auto& s : blown.samples) {
    EXPECT_TRUE(std::isfinite(s.q_pa()) && std::isfinite(s.e()) && std::isfinite(s.p_pa()));
  }
}

// limits.max_steps ends a job STEP_LIMIT in either phase, saying so (it was SERVO_STALLED,
// "did not reach", in compaction).
TEST(FailureTest, TheStepLimitEndsEitherPhaseAsStepLimit) {
  v1::JobSpec s = Small(60, 100e3, 5.0, 0.1);
  s.mutable_limits()->set_max_steps(100);
  Recorded compaction = RunSpec(s);
  EXPECT_EQ(compaction.outcome.state, v1::JOB_STATE_FAILED);
  EXPECT_EQ(compaction.outcome.reason, v1::FAILURE_REASON_STEP_LIMIT)
      << v1::FailureReason_Name(compaction.outcome.reason) << ": " << compaction.outcome.message;
  EXPECT_NE(compaction.outcome.message.find("step limit reached: limits.max_steps = 100 steps "
                                            "of compaction"),
            std::string::npos)
      << compaction.outcome.message;
  ASSERT_FALSE(compaction.samples.empty());
  EXPECT_EQ(compaction.samples.back().phase(), v1::PHASE_COMPACTION);
  // Enough steps to compact, too few to shear to the stop strain.
  Recorded full = RunSpec(Small(60, 100e3, 5.0, 0.1));
  ASSERT_EQ(full.outcome.state, v1::JOB_STATE_COMPLETED) << full.outcome.message;
  const int64_t compaction_steps = full.outcome.result.compaction().steps();
  const int64_t shear_steps = full.outcome.result.shear().steps();
  ASSERT_GT(shear_steps, compaction_steps + 2);  // max_steps counts per phase
  s.mutable_limits()->set_max_steps(
      std::max<int64_t>(100, (compaction_steps + 1 + shear_steps) / 2));
  Recorded shear = RunSpec(s);
  EXPECT_EQ(shear.outcome.reason, v1::FAILURE_REASON_STEP_LIMIT) << shear.outcome.message;
  EXPECT_NE(shear.outcome.message.find("steps of shear"), std::string::npos)
      << shear.outcome.message;
  EXPECT_EQ(shear.samples.back().phase(), v1::PHASE_SHEAR);
}

}  // namespace
}  // namespace triax::protocol

namespace triax::protocol {
namespace {

// e_n = 0.1 with servo gain 1: the walls fall into a period-2 limit cycle (P_w flips every
// step, the box frozen), which the stall watch ends with its reason instead of letting it
// run to the wall-time limit. At gain 0.25 the same sample compacts: the servo divides by
// the wall's one-step response K_n + c_n/dt (before it counted K_n alone, gain 1 stalled
// even at the default e_n, and gain 0.25 at dt factor 0.05).
TEST(FailureTest, ACompactionServoCaughtInALimitCycleEndsStalled) {
  v1::JobSpec s;
  s.set_num_clumps(30);
  for (auto* c : {s.mutable_material()->mutable_particle_particle(),
                  s.mutable_material()->mutable_particle_wall()}) {
    c->set_restitution_min(0.1);
    c->set_restitution_max(0.1);
  }
  // The damped servo (servo_memory 0) in the cloud it was tuned on: at gain 1 its walls
  // chase each other round a limit cycle.
  s.mutable_compaction()->set_servo_memory(0.0);
  s.mutable_compaction()->set_bounding_fraction(0.2);
  s.mutable_compaction()->set_servo_gain(1.0);
  s.mutable_shear()->set_servo_gain(1.0);
  s.mutable_shear()->set_stop_strain(0.02);
  s.mutable_shear()->set_inertial_number(5e-3);
  s.mutable_limits()->set_wall_time_s(60);
  // Factor 0.1: at e_n = 0.1 the dense-packing bound is factor 0.16 (time_step.h), and the
  // default 0.3 blows up (ENERGY_GROWTH) before any limit cycle can form.
  s.mutable_numerics()->set_time_step_factor(0.1);
  Recorded r = RunSpec(s);
  ASSERT_EQ(r.outcome.state, v1::JOB_STATE_FAILED) << r.outcome.message;
  EXPECT_EQ(r.outcome.reason, v1::FAILURE_REASON_SERVO_STALLED) << r.outcome.message;
  EXPECT_NE(r.outcome.message.find("compaction servo stalled"), std::string::npos)
      << r.outcome.message;
  ASSERT_FALSE(r.samples.empty());
  EXPECT_EQ(r.samples.back().phase(), v1::PHASE_COMPACTION);
  EXPECT_LT(r.outcome.result.steps(), 200000);  // caught within ~20,000 steps of the stall
  s.mutable_compaction()->set_servo_gain(0.25);
  s.mutable_shear()->set_servo_gain(0.25);
  Recorded ok = RunSpec(s);
  EXPECT_EQ(ok.outcome.state, v1::JOB_STATE_COMPLETED) << ok.outcome.message;
}

}  // namespace
}  // namespace triax::protocol

namespace triax::protocol {
namespace {

// Under gravity (job_spec.cc: along -z) the compaction holds the bottom wall and drives the
// other five to P_c: at the end the top and the lateral walls are at P_c within the stop
// rule's tolerance, and the bottom wall carries P_c plus the weight over its area (the
// lateral walls are frictionless: they take no vertical load) within 3 % of the weight: the
// stop rule (u_F < 0.01) leaves the packing not quite at rest (1.4 % here; the engine's
// column at rest carries its weight within 0.1 %, gravity_test.cc).
TEST(GravityJobTest, CompactionHoldsTheBottomWallWhichCarriesTheWeight) {
  CloudSpec cloud;
  cloud.n = 150;
  auto made = GenerateCloud(dem::ClumpTemplate::Tetrahedral(), dem::Material{},
                            dem::EngineOptions{}, cloud);
  ASSERT_TRUE(made.ok());
  dem::Simulation& s = **made;
  s.set_gravity(Vec3(0.0, 0.0, -9.81));
  ASSERT_TRUE(s.Initialize().ok());
  const double z_bottom = s.box().Position(2, dem::Side::kLo);
  CompactionSpec cs;
  cs.pressure_pa = 2e3;
  cs.friction_deg = 20.0;
  cs.max_wall_speed_m_s = 1.0;
  ASSERT_TRUE(CompactIsotropic(s, cs).ok());
  EXPECT_EQ(s.box().Position(2, dem::Side::kLo), z_bottom);  // never moved
  const dem::BoxBoundary& box = s.box();
  const Vec3 l = box.Lengths();
  const double area_z = dem::BoxBoundary::FaceArea(l, 2);
  double weight = 0.0;
  for (int b = 0; b < s.num_bodies(); ++b) weight += s.mass(b) * 9.81;
  const double top = box.NormalForce(2, dem::Side::kHi) / area_z;
  const double bottom = box.NormalForce(2, dem::Side::kLo) / area_z;
  EXPECT_NEAR(top / cs.pressure_pa, 1.0, 0.01);
  for (int a = 0; a < 2; ++a)
    for (dem::Side side : {dem::Side::kLo, dem::Side::kHi})
      EXPECT_NEAR(box.NormalForce(a, side) / dem::BoxBoundary::FaceArea(l, a) / cs.pressure_pa, 1.0,
                  0.02);
  EXPECT_GT(weight / area_z, 0.05 * cs.pressure_pa);  // the weight is worth measuring here
  EXPECT_NEAR((bottom - top) * area_z / weight, 1.0, 0.03)
      << "bottom " << bottom << " Pa, top " << top << " Pa, weight / area " << weight / area_z;
  // ServoedStresses: the top wall's own stress on the weight's axis.
  EXPECT_NEAR(ServoedStresses(s).z(), top, 1e-9 * top);
}

// A whole small job under gravity runs to the end, and the samples' mean axial stress
// carries half the weight per unit area above the lateral ones during compaction.
TEST(GravityJobTest, AJobUnderGravityCompletesAndItsSpecIsValidated) {
  v1::JobSpec s = Small(150, 2e3, 20.0, 0.02);
  s.mutable_gravity_m_s2()->set_z(-9.81);
  Recorded r = RunSpec(s);
  ASSERT_EQ(r.outcome.state, v1::JOB_STATE_COMPLETED) << r.outcome.message;
  const v1::Sample* last = nullptr;
  for (const auto& x : r.samples)
    if (x.phase() == v1::PHASE_COMPACTION) last = &x;
  ASSERT_NE(last, nullptr);
  const double lateral = 0.5 * (last->sigma_x_pa() + last->sigma_y_pa());
  EXPECT_GT(last->sigma_z_pa(), lateral * 1.02);  // the weight shows
  // Bad values are named.
  v1::JobSpec bad = s;
  bad.mutable_gravity_m_s2()->set_x(1.0);
  bad.mutable_gravity_m_s2()->set_z(5.0);
  const Status st = ValidateJobSpec(WithDefaults(bad));
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("gravity_m_s2.x"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("gravity_m_s2.z"), std::string::npos) << st.message();
}

}  // namespace
}  // namespace triax::protocol
