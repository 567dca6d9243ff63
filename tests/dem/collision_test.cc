// Head-on collisions against the restitution theory (SPEC §2, restitution.h).
//
// Reference: the force-ended damped oscillator, e = RestitutionForceEnd(xi), with xi from the
// law's damping for the body's effective mass (restitution_test.cc checks that function
// against an independent RK4 integration). Tolerances: 0.5% (the issue's) at the default time
// step (30-80 steps per contact; measured at most 0.29%), and 1e-3 at a fifth of it (150-400
// steps per contact; measured at most 0.01%). The engine's onset correction of the dashpot
// (simulation.cc, OnsetDampingScale) is what makes this second order: without it the phase
// of the first touch within a step gave errors up to 0.9%.
#include <gtest/gtest.h>

#include "dem/calibration.h"
#include "dem/restitution.h"

namespace triax::dem {
namespace {

struct Case {
  CollisionPartner partner;
  bool single_sphere;
  const char* name;
};

class RestitutionCollisionTest
    : public ::testing::TestWithParam<std::tuple<int, double, double, double>> {};

TEST_P(RestitutionCollisionTest, ForceLawMeasuresTargetOverlapLawMeasuresTheory) {
  const Case cases[] = {{CollisionPartner::kClump, false, "clump"},
                        {CollisionPartner::kWall, false, "wall"},
                        {CollisionPartner::kClump, true, "sphere"}};
  const auto [ci, e, speed, factor] = GetParam();
  const double tol = factor < 0.05 ? 1e-3 : 5e-3;
  const Case& c = cases[ci];
  CollisionSetup s;
  s.partner = c.partner;
  if (c.single_sphere) s.body = ClumpTemplate::Sphere(3.101e-3, 1111.0);
  s.restitution = e;
  s.impact_speed_m_s = speed;
  s.time_step_factor = factor;

  s.law = RestitutionLaw::kForceEnd;
  Result<CollisionResult> f = RunHeadOnCollision(s);
  ASSERT_TRUE(f.ok()) << f.status().ToString();
  EXPECT_NEAR(f->en_measured / e, 1.0, tol) << c.name << " e_n=" << e << " v=" << speed;
  // The contact lasts the damped oscillator's force-ended time, to a few steps.
  EXPECT_NEAR(f->contact_time_s, f->contact_time_theory_s, 3.0 * f->dt_s) << c.name;
  // Largest overlap: of the oscillator, to 1% (sampled at steps, O(dt) at the peak).
  EXPECT_NEAR(f->max_overlap_m / f->max_overlap_theory_m, 1.0, 1e-2) << c.name;

  s.law = RestitutionLaw::kOverlapEnd;
  Result<CollisionResult> o = RunHeadOnCollision(s);
  ASSERT_TRUE(o.ok()) << o.status().ToString();
  const double predicted = RestitutionForceEnd(*DampingRatioOverlapEnd(e));
  EXPECT_NEAR(o->en_measured / predicted, 1.0, tol) << c.name << " e_n=" << e;
  if (e < 0.999) {
    EXPECT_GT(predicted, e);  // the force-ended contact of the closed-form c_n restitutes more
  }
}

INSTANTIATE_TEST_SUITE_P(AllCases, RestitutionCollisionTest,
                         ::testing::Combine(::testing::Values(0, 1, 2),
                                            ::testing::Values(0.05, 0.5, 0.79, 0.99),
                                            ::testing::Values(0.1, 1.0),
                                            ::testing::Values(0.1, 0.02)));

TEST(CollisionTest, YadeOverlapLawValueAt079) {
  // YADE (overlap-based c_n, force-ended contacts) measures 0.7999 for e_n = 0.79.
  CollisionSetup s;
  s.law = RestitutionLaw::kOverlapEnd;
  s.restitution = 0.79;
  s.time_step_factor = 0.02;
  Result<CollisionResult> r = RunHeadOnCollision(s);
  ASSERT_TRUE(r.ok());
  EXPECT_NEAR(r->en_measured, 0.7999, 0.005 * 0.7999);
}

TEST(CollisionTest, MemberSphereEffectiveMassDampsLess) {
  // YADE's choice, m* from member spheres (lighter than the clump), gives a smaller c_n, so a
  // clump restitutes more than e_n. Theory: xi_used = xi(e_n) sqrt(m*_sphere / m*_clump).
  CollisionSetup s;
  s.restitution = 0.5;
  s.time_step_factor = 0.02;
  s.effective_mass = EffectiveMass::kMemberSphere;
  Result<CollisionResult> r = RunHeadOnCollision(s);
  ASSERT_TRUE(r.ok());
  const double m_sphere = 4.0 / 3.0 * 3.141592653589793 * std::pow(3.101e-3, 3) * 1111.0;
  const double xi = *DampingRatioForceEnd(0.5) * std::sqrt(m_sphere / s.body.mass_kg());
  EXPECT_NEAR(r->en_measured, RestitutionForceEnd(xi), 5e-3);
  EXPECT_GT(r->en_measured, 0.52);
}

// SPEC §6's float knob: the contact geometry in single precision keeps a clump-clump
// collision's restitution within the same 0.5 % (the overlap, ~1e-5 m, is a difference of
// ~6e-3 m lengths: float leaves ~1e-9 m of it, 1e-4 relative), and it is really float (the
// result differs from double's).
TEST(CollisionTest, FloatGeometryRestitutesWithinTolerance) {
  for (double e : {0.5, 0.79, 0.99}) {
    CollisionSetup s;
    s.restitution = e;
    Result<CollisionResult> d = RunHeadOnCollision(s);
    s.precision = GeometryPrecision::kFloat;
    Result<CollisionResult> f = RunHeadOnCollision(s);
    ASSERT_TRUE(d.ok() && f.ok());
    EXPECT_NEAR(f->en_measured / e, 1.0, 5e-3) << "e_n=" << e;
    EXPECT_NEAR(f->en_measured, d->en_measured, 1e-3) << "e_n=" << e;
    EXPECT_NE(f->en_measured, d->en_measured) << "e_n=" << e << ": the float kernel did not run";
  }
}

TEST(CollisionTest, BadSetupNamesTheField) {
  CollisionSetup s;
  s.restitution = 1.5;
  Result<CollisionResult> r = RunHeadOnCollision(s);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("en"), std::string::npos);
  s.restitution = 0.5;
  s.impact_speed_m_s = -1.0;
  r = RunHeadOnCollision(s);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("speed"), std::string::npos);
}

}  // namespace
}  // namespace triax::dem
