// The contact law (contact_law.h) and its use by the engine, against hand values.
#include "dem/contact_law.h"

#include <gtest/gtest.h>

#include <cmath>

#include "core/units.h"
#include "dem/simulation.h"
#include "testutil/scenes.h"

namespace triax::dem {
namespace {

constexpr double kR = 3.101e-3;

TEST(ContactLawTest, StaticOverlapGivesKnDeltaAndNewtonsThirdLaw) {
  // Two spheres at rest overlapping by delta: F_n = K_n delta exactly (no velocity, so no
  // dashpot); rel 1e-12 (rounding of the distance).
  Material m = testutil::FixedMaterial(30.0, 0.8, 0.8);
  Simulation sim(m, EngineOptions{});
  const int t = sim.AddTemplate(ClumpTemplate::Sphere(kR, 1111.0));
  const double delta = 1e-4;
  sim.AddBody(t, Vec3(0, 0, 0), Quat::Identity());
  sim.AddBody(t, Vec3(2 * kR - delta, 0, 0), Quat::Identity());
  ASSERT_TRUE(sim.Initialize().ok());
  EXPECT_NEAR(sim.force(1).x() / (58250.0 * delta), 1.0, 1e-10);
  EXPECT_EQ(sim.force(0).x(), -sim.force(1).x());
  EXPECT_EQ(sim.force(0).y(), 0.0);
  EXPECT_NEAR(sim.torque(0).norm(), 0.0, 1e-15);  // |F| r ~ 2e-2 N m: rounding only
  // Unbalanced force: each body carries exactly the one contact force -> u_F = 1.
  EXPECT_NEAR(sim.UnbalancedForce(), 1.0, 1e-12);
}

TEST(ContactLawTest, NeverAttractive) {
  // Separating fast at small overlap: K_n delta + c_n d(delta)/dt < 0 is clamped to 0.
  LawParams p{1000.0, 370.0, 5.0, 0.5};
  Vec3 ft = Vec3::Zero();
  ContactResult r =
      EvaluateLinearContact(Vec3::UnitX(), 1e-6, Vec3(10.0, 0, 0), 10.0, 0.0, p, 1e-6, ft);
  EXPECT_EQ(r.f_n, 0.0);
  EXPECT_EQ(r.force.norm(), 0.0);
}

TEST(ContactLawTest, SlidingStartsAtTanPhiTimesFn) {
  // Constant overlap, constant tangential velocity v: |F_t| = K_t v dt k after k steps until
  // it reaches tan(phi) F_n, then stays there (Coulomb). Hand values, rel 1e-12.
  const double k_n = 58250.0, k_t = 0.37 * k_n, delta = 1e-4, v = 0.1, dt = 1e-4;
  const double tan_phi = std::tan(DegToRad(30.0));
  LawParams p{k_n, k_t, 0.0, tan_phi};
  Vec3 ft = Vec3::Zero();
  const double limit = tan_phi * k_n * delta;
  bool slipped = false;
  for (int k = 1; k <= 200; ++k) {
    ContactResult r =
        EvaluateLinearContact(Vec3::UnitZ(), delta, Vec3(v, 0, 0), 0.0, 0.0, p, dt, ft);
    const double expected = std::min(k_t * v * dt * k, limit);
    EXPECT_NEAR(ft.norm(), expected, 1e-12 * limit) << "step " << k;
    EXPECT_LE(ft.norm(), limit * (1 + 1e-15));
    EXPECT_LT(ft.x(), 0.0);  // opposes the sliding of A
    if (k_t * v * dt * k > limit) {
      slipped = true;
      EXPECT_GT(r.e_slip, 0.0);
    } else {
      EXPECT_EQ(r.e_slip, 0.0);
    }
  }
  EXPECT_TRUE(slipped);
}

// A stuck pair rotated rigidly: the normal turns at angular velocity Omega, the relative
// velocity at the contact is zero, the spin of both bodies along n is Omega . n. The
// tangential force must keep its magnitude and turn with the pair: after turning by angle a
// it equals R(a) ft0. Checked over a quarter turn in 2000 steps, for a tilt (Omega normal to
// n), a twist (Omega along n) and an oblique axis; tolerance 1e-3 rad on direction (the
// per-step projection is first order in the step angle), 1e-12 on magnitude.
TEST(ContactLawTest, TangentialForceTurnsWithRigidlyRotatedPair) {
  const Vec3 axes[] = {Vec3::UnitY(), Vec3::UnitZ(), Vec3(1, 1, 1).normalized()};
  for (const Vec3& axis : axes) {
    const double total = 0.5 * kPi;
    const int steps = 2000;
    const double dt = 1e-5;
    const double omega = total / (steps * dt);
    const Vec3 n0 = Vec3::UnitZ();
    Vec3 ft(0.3, 0.4, 0.0);  // in the plane normal to n0
    const Vec3 ft0 = ft;
    LawParams p{58250.0, 21552.5, 0.0, 10.0};  // friction high: never slips
    for (int k = 1; k <= steps; ++k) {
      const Quat q(Eigen::AngleAxisd(omega * dt * k, axis));
      const Vec3 n = q * n0;
      EvaluateLinearContact(n, 1e-4, Vec3::Zero(), 0.0, omega * axis.dot(n), p, dt, ft);
    }
    const Vec3 expected = Quat(Eigen::AngleAxisd(total, axis)) * ft0;
    EXPECT_NEAR(ft.norm(), ft0.norm(), 1e-12);
    const double angle =
        std::acos(std::clamp(ft.normalized().dot(expected.normalized()), -1.0, 1.0));
    EXPECT_LT(angle, 1e-3) << "axis " << axis.transpose();
  }
}

TEST(ContactLawTest, TangentialHistoryResetsWhenContactOpens) {
  // A sphere sliding on a frictional wall, then lifted off: its history is cleared.
  Material m = testutil::FixedMaterial(30.0, 0.9, 0.9);
  m.particle_wall.friction_deg = {20.0, 20.0};
  EngineOptions opt;
  opt.time_step_factor = 0.1;
  Simulation sim(m, opt);
  const int t = sim.AddTemplate(ClumpTemplate::Sphere(kR, 1111.0));
  Wall w;
  w.normal = Vec3::UnitZ();
  sim.AddWall(w);
  sim.AddBody(t, Vec3(0, 0, kR - 1e-5), Quat::Identity(), Vec3(0.1, 0, -0.01));
  ASSERT_TRUE(sim.Initialize().ok());
  ASSERT_TRUE(sim.Step(5).ok());
  EXPECT_LT(sim.force(0).x(), 0.0);  // friction opposes the sliding
  sim.SetVelocity(0, Vec3(0.1, 0, 1.0));
  ASSERT_TRUE(sim.Step(200).ok());
  EXPECT_EQ(sim.force(0).norm(), 0.0);
  EXPECT_EQ(sim.Contacts().sphere_contacts, 0);
}

}  // namespace
}  // namespace triax::dem
