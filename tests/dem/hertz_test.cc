// Hertz-Mindlin (contact_model.h, hertz.h) against theory.
//
// - The damping table against direct RK4 integrations, and the undamped scaled contact time
//   against its closed form (Beta functions).
// - Head-on collisions in the engine: the contact time of an elastic collision against Hertz's
//   formula t_c = 2.8683 (m*^2 / (E*^2 R* v0))^{1/5} (<= 1 %), the restitution at e_n = 0.5,
//   0.79, 0.99 (<= 0.5 %) at two impact speeds a decade apart (Tsuji's dashpot: e does not
//   depend on speed), for clump-clump, clump-wall and sphere-sphere collisions.
// - The critical step from E, nu and the reference overlap, computed here independently.
// - Energy: a colliding gas at e_n = 1 without friction conserves kinetic + elastic energy;
//   with friction the balance (slip included) closes.
#include "dem/hertz.h"

#include <gtest/gtest.h>

#include <cmath>

#include "dem/calibration.h"
#include "dem/simulation.h"
#include "testutil/scenes.h"

namespace triax::dem {
namespace {

TEST(HertzTest, UndampedScaledContactTimeMatchesClosedForm) {
  const HertzCollision c = HertzCollisionScaled(0.0, 20000);
  EXPECT_NEAR(c.restitution, 1.0, 1e-6);
  EXPECT_NEAR(c.contact_time, HertzContactTimeScaled(), 1e-4);
  EXPECT_NEAR(HertzContactTimeScaled(), 3.2184, 1e-3);
  EXPECT_NEAR(c.max_overlap, std::pow(1.25, 0.4), 1e-6);  // 1/2 = 2/5 x^{5/2}
}

TEST(HertzTest, DampingTableMatchesDirectIntegration) {
  for (double gamma : {1e-3, 0.01, 0.1, 0.3, 0.7, 1.5, 4.0}) {
    const double direct = HertzRestitutionForceEndDirect(gamma, 20000);
    EXPECT_NEAR(HertzRestitutionForceEnd(gamma) / direct, 1.0, 1e-4) << "gamma " << gamma;
  }
  for (double e : {0.05, 0.3, 0.5, 0.79, 0.9, 0.99, 0.9999}) {
    Result<double> g = HertzDampingForceEnd(e);
    ASSERT_TRUE(g.ok()) << g.status().ToString();
    EXPECT_NEAR(HertzRestitutionForceEndDirect(*g, 20000) / e, 1.0, 1e-4) << "e " << e;
  }
  EXPECT_EQ(*HertzDampingForceEnd(1.0), 0.0);
  EXPECT_FALSE(HertzDampingForceEnd(0.0).ok());
  EXPECT_FALSE(HertzDampingForceEnd(1.2).ok());
}

struct Partner {
  CollisionPartner partner;
  bool single_sphere;
  const char* name;
};
const Partner kPartners[] = {{CollisionPartner::kClump, false, "clump"},
                             {CollisionPartner::kWall, false, "wall"},
                             {CollisionPartner::kClump, true, "sphere"}};

CollisionSetup HertzSetup(const Partner& p, double e, double speed) {
  CollisionSetup s;
  s.partner = p.partner;
  if (p.single_sphere) s.body = ClumpTemplate::Sphere(3.101e-3, 1111.0);
  s.model = ContactModelKind::kHertzMindlin;
  s.restitution = e;
  s.impact_speed_m_s = speed;
  s.time_step_factor = 0.1;
  return s;
}

TEST(HertzTest, ElasticContactTimeMatchesHertzFormula) {
  for (const Partner& p : kPartners)
    for (double speed : {0.1, 1.0}) {
      const CollisionSetup s = HertzSetup(p, 1.0, speed);
      Result<CollisionResult> r = RunHeadOnCollision(s);
      ASSERT_TRUE(r.ok()) << r.status().ToString();
      // Independent of the engine's model code: E*, R*, m* from the setup.
      const double nu = s.poisson_ratio;
      const double e_star = s.youngs_modulus_pa / (2.0 * (1.0 - nu * nu));
      const double radius = s.body.spheres()[0].radius_m;
      const double r_eff = p.partner == CollisionPartner::kWall ? radius : 0.5 * radius;
      const double m_eff =
          p.partner == CollisionPartner::kWall ? s.body.mass_kg() : 0.5 * s.body.mass_kg();
      const double t_c = 2.8683 * std::pow(m_eff * m_eff / (e_star * e_star * r_eff * speed), 0.2);
      EXPECT_NEAR(r->contact_time_s / t_c, 1.0, 0.01) << p.name << " v=" << speed;
      EXPECT_NEAR(r->en_measured, 1.0, 2e-3) << p.name << " v=" << speed;  // energy conserved
      EXPECT_NEAR(r->max_overlap_m / r->max_overlap_theory_m, 1.0, 0.01) << p.name;
    }
}

TEST(HertzTest, RestitutionMatchesTargetAtTwoSpeeds) {
  for (const Partner& p : kPartners)
    for (double e : {0.5, 0.79, 0.99})
      for (double speed : {0.1, 1.0}) {
        Result<CollisionResult> r = RunHeadOnCollision(HertzSetup(p, e, speed));
        ASSERT_TRUE(r.ok()) << r.status().ToString();
        EXPECT_NEAR(r->en_measured / e, 1.0, 5e-3) << p.name << " e_n=" << e << " v=" << speed
                                                   << " steps/contact " << r->steps_per_contact;
        // The engine's contact agrees with the directly integrated oscillator too.
        EXPECT_NEAR(r->contact_time_s / r->contact_time_theory_s, 1.0, 0.01) << p.name;
      }
}

TEST(HertzTest, StandardMappingMeasuresItsOwnTheoryNotTarget) {
  // LIGGGHTS' mapping (restitution_law = overlap-end under Hertz): the engine measures what
  // the Hertz-Tsuji oscillator gives for that damping, which is not e_n.
  CollisionSetup s = HertzSetup(kPartners[0], 0.5, 0.5);
  s.law = RestitutionLaw::kOverlapEnd;
  Result<CollisionResult> r = RunHeadOnCollision(s);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r->en_measured / r->en_theory, 1.0, 5e-3);
  RecordProperty("standard_mapping_e_at_0.5", std::to_string(r->en_measured));
  EXPECT_GT(std::abs(r->en_measured / 0.5 - 1.0), 0.02);
}

TEST(HertzTest, CriticalStepFromModulusAndReferenceOverlap) {
  Material m = testutil::FixedMaterial(30.0, 0.8, 0.8);
  m.contact_model = ContactModelKind::kHertzMindlin;
  m.particle_particle.youngs_modulus_pa = 2e8;
  m.particle_particle.poisson_ratio = 0.3;
  m.particle_wall.youngs_modulus_pa = 1e12;  // a rigid wall: E*_pw = E / (1 - nu^2)
  m.particle_wall.poisson_ratio = 0.3;
  m.hertz_reference_overlap = 0.04;
  EngineOptions opt;
  opt.time_step_factor = 0.5;
  const double r = 3.101e-3, rho = 1111.0;
  Simulation sim(m, opt);
  const int t = sim.AddTemplate(ClumpTemplate::Sphere(r, rho));
  sim.AddBody(t, Vec3(0, 0, 0), Quat::Identity());
  ASSERT_TRUE(sim.Initialize().ok());
  // Independent: stiffest of k_n = 2 E* sqrt(R* d), k_t = 8 G* sqrt(R* d) at d = 0.04 r.
  const double e = 2e8, nu = 0.3, g = e / (2 * (1 + nu));
  const double mass = 4.0 / 3.0 * M_PI * r * r * r * rho;
  const double i = 0.4 * mass * r * r;
  const double d = 0.04 * r;
  auto dt_of = [&](double e_star, double g_star, double r_eff, double m_eff, double i_eff,
                   double e_n) {
    const double k = std::max(2 * e_star * std::sqrt(r_eff * d), 8 * g_star * std::sqrt(r_eff * d));
    const double gamma = *HertzDampingForceEnd(e_n);
    const double xi = gamma / (2 * std::sqrt(1.5));
    return 2 / std::sqrt(k / m_eff + k * r * r / i_eff) * (std::sqrt(1 + xi * xi) - xi);
  };
  const double e_pp = e / (2 * (1 - nu * nu)), g_pp = g / (2 * (2 - nu));
  const double dt_pp = dt_of(e_pp, g_pp, 0.5 * r, 0.5 * mass, 0.5 * i, 0.8);
  EXPECT_NEAR(sim.time_step().dt_crit_s / dt_pp, 1.0, 1e-9);  // no walls: pairs only
  EXPECT_NEAR(sim.dt(), 0.5 * dt_pp, 1e-12);
}

// RMS of (E - E0)/E0 over a colliding gas of clumps, sampled every 10 steps.
double GasEnergyError(double phi_deg, int64_t steps, double* slip_j) {
  Material m = testutil::FixedMaterial(phi_deg, 1.0, 1.0);
  m.contact_model = ContactModelKind::kHertzMindlin;
  EngineOptions opt;
  opt.time_step_factor = 0.1;
  auto sim = testutil::MakeGas(27, 0.04, ClumpTemplate::Tetrahedral(), m, opt, 0.3, 100.0, 11);
  EXPECT_TRUE(sim->Initialize().ok());
  const EnergyBalance e0 = sim->Energy();
  const double ref = e0.kinetic_j + e0.elastic_j;
  double sq = 0.0;
  int64_t samples = 0;
  for (int64_t k = 0; k < steps; k += 10) {
    EXPECT_TRUE(sim->Step(10).ok());
    const EnergyBalance e = sim->Energy();
    EXPECT_EQ(e.damping_j, 0.0);
    // The balance: kinetic + elastic + slip (dissipated) against the start.
    const double rel = (e.kinetic_j + e.elastic_j + e.slip_j - ref) / ref;
    sq += rel * rel;
    ++samples;
  }
  if (slip_j) *slip_j = sim->Energy().slip_j;
  return std::sqrt(sq / samples);
}

TEST(HertzTest, ElasticGasConservesEnergy) {
  double slip = 0.0;
  const double err = GasEnergyError(0.0, 20000, &slip);
  RecordProperty("energy_error_rms", std::to_string(err));
  EXPECT_EQ(slip, 0.0);
  EXPECT_LT(err, 1e-3);
}

TEST(HertzTest, FrictionalGasBalanceCloses) {
  // Mindlin's k_t grows with the overlap, so the incremental tangential spring is not exactly
  // conservative (its stored 1/2 F_t^2 / k_t changes as k_t does): the balance closes to a
  // few 1e-3, and slip dissipates.
  double slip = 0.0;
  const double err = GasEnergyError(30.0, 20000, &slip);
  RecordProperty("energy_error_rms", std::to_string(err));
  EXPECT_GT(slip, 0.0);
  EXPECT_LT(err, 1e-2);
}

TEST(HertzTest, BadModulusIsRefusedByName) {
  Material m;
  m.contact_model = ContactModelKind::kHertzMindlin;
  m.particle_particle.youngs_modulus_pa = -1.0;
  m.particle_wall.poisson_ratio = 0.7;
  const Status s = m.Validate();
  ASSERT_FALSE(s.ok());
  EXPECT_NE(s.message().find("material.particle_particle.youngs_modulus_pa"), std::string::npos);
  EXPECT_NE(s.message().find("material.particle_wall.poisson_ratio"), std::string::npos);
}

}  // namespace
}  // namespace triax::dem
