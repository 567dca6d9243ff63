// Energy conservation and second order of the integrator (e_n = 1, no friction).
//
// With e_n = 1 and phi = 0 the contact force derives from the potential 1/2 K_n delta^2 per
// sphere pair, so kinetic + elastic energy is conserved by the exact dynamics; velocity
// Verlet keeps its error bounded and O(dt^2). The gas: 27 tetrahedral clumps in a box of
// six walls at solid fraction ~0.2, speeds ~0.3 m/s and spins ~100 rad/s, so each clump
// collides many times over the run.
#include <gtest/gtest.h>

#include <cmath>

#include "dem/simulation.h"
#include "testutil/scenes.h"

namespace triax::dem {
namespace {

// RMS over the run of (E(t) - E(0)) / E(0), sampled every 10 steps, mean over two seeds.
// (The largest deviation is a noisier figure: it catches the O(dt^2) shadow-energy swing of
// whichever contact is deepest at that sample.)
double RmsEnergyError(double factor, int64_t steps, int64_t* collisions = nullptr) {
  double sum = 0.0;
  int64_t touching = 0;
  for (uint64_t seed : {11u, 12u}) {
    Material m = testutil::FixedMaterial(0.0, 1.0, 1.0);
    EngineOptions opt;
    opt.time_step_factor = factor;
    const ClumpTemplate t = ClumpTemplate::Tetrahedral();
    auto sim = testutil::MakeGas(27, 0.04, t, m, opt, 0.3, 100.0, seed);
    EXPECT_TRUE(sim->Initialize().ok());
    const EnergyBalance e0 = sim->Energy();
    const double ref = e0.kinetic_j + e0.elastic_j;
    double sq = 0.0;
    int64_t samples = 0;
    for (int64_t k = 0; k < steps; k += 10) {
      EXPECT_TRUE(sim->Step(10).ok());
      const EnergyBalance e = sim->Energy();
      const double rel = (e.kinetic_j + e.elastic_j - ref) / ref;
      sq += rel * rel;
      ++samples;
      if (k % 1000 == 0) touching += sim->Contacts().sphere_contacts;
      EXPECT_EQ(e.damping_j, 0.0);
    }
    sum += std::sqrt(sq / samples);
  }
  if (collisions) *collisions = touching;
  return 0.5 * sum;
}

TEST(EnergyTest, DenseGasConservesEnergyOver1e5Steps) {
  int64_t contacts = 0;
  const double err = RmsEnergyError(EngineOptions{}.time_step_factor, 100000, &contacts);
  RecordProperty("energy_error_rms", std::to_string(err));
  EXPECT_GT(contacts, 100);  // it is a colliding gas, not free flight
  EXPECT_LT(err, 1e-3);
}

// Mean |E_after - E_before| / E_before of isolated oblique collisions of two spinning
// tetrahedral clumps (e_n = 1, no friction), over 24 impact geometries, so the phase of the
// contact onset within a step averages out. A gas is chaotic: its trajectories for dt and
// dt/2 part after a few collisions, so its error is a random walk whose ratio is too noisy
// to show the order; isolated collisions show it cleanly.
double MeanCollisionEnergyError(double factor) {
  double sum = 0.0;
  const int trials = 24;
  for (int trial = 0; trial < trials; ++trial) {
    EngineOptions opt;
    opt.time_step_factor = factor;
    Simulation sim(testutil::FixedMaterial(0.0, 1.0, 1.0), opt);
    const int id = sim.AddTemplate(ClumpTemplate::Tetrahedral());
    Rng r(100 + trial);
    sim.AddBody(id, Vec3::Zero(), testutil::RandomQuat(r), Vec3(0.3, 0, 0),
                Vec3(r.Normal(), r.Normal(), r.Normal()) * 50.0);
    sim.AddBody(id, Vec3(0.0105 + 1e-4 * r.Uniform(), 0.003 * r.Uniform(), 0.002 * r.Uniform()),
                testutil::RandomQuat(r), Vec3(-0.3, 0, 0),
                Vec3(r.Normal(), r.Normal(), r.Normal()) * 50.0);
    EXPECT_TRUE(sim.Initialize().ok());
    const double e0 = sim.Energy().kinetic_j;
    EXPECT_TRUE(sim.Step(static_cast<int64_t>(0.02 / sim.dt())).ok());
    const EnergyBalance e = sim.Energy();
    EXPECT_EQ(e.elastic_j, 0.0);  // the collision is over
    sum += std::abs(e.kinetic_j - e0) / e0;
  }
  return sum / trials;
}

TEST(EnergyTest, CollisionEnergyErrorIsSecondOrderInDt) {
  // Measured: factor 0.2 -> 1.66e-3, 0.1 -> 4.3e-4, 0.05 -> 1.3e-4, 0.025 -> 3.4e-5.
  const double f = EngineOptions{}.time_step_factor;
  const double e1 = MeanCollisionEnergyError(f);
  const double e2 = MeanCollisionEnergyError(0.5 * f);
  EXPECT_GT(e1, 0.0);
  EXPECT_GT(e1 / e2, 2.8) << e1 << " " << e2;  // 4 for exact second order
  EXPECT_LT(e1 / e2, 5.5) << e1 << " " << e2;
}

TEST(EnergyTest, TorqueFreeAsymmetricClumpKeepsAngularMomentumAndEnergy) {
  // A free clump with three unequal principal moments, spinning about a general axis:
  // L (world frame) is constant exactly (it only changes by torque), and the rotational
  // energy 1/2 omega . L is conserved to the integrator's O(dt^2) (bound 1e-6 over 2e4 steps
  // at omega dt ~ 0.02).
  auto t = ClumpTemplate::Create(
      {{Vec3(0, 0, 0), 3e-3}, {Vec3(4e-3, 0, 0), 2e-3}, {Vec3(0, 3e-3, 1e-3), 1.5e-3}}, 1111.0);
  ASSERT_TRUE(t.ok());
  const Vec3 I = t->principal_moments_kgm2();
  ASSERT_GT((I.z() - I.x()) / I.z(), 0.1);
  Simulation sim(testutil::FixedMaterial(0.0, 1.0, 1.0), EngineOptions{});
  const int id = sim.AddTemplate(*t);
  sim.AddBody(id, Vec3::Zero(), Quat(Eigen::AngleAxisd(0.3, Vec3(1, 2, 3).normalized())),
              Vec3::Zero(), Vec3(300.0, -500.0, 800.0));
  ASSERT_TRUE(sim.Initialize().ok());
  const Vec3 l0 = sim.angular_momentum(0);
  const double e0 = 0.5 * sim.angular_velocity(0).dot(l0);
  ASSERT_TRUE(sim.Step(20000).ok());
  EXPECT_EQ(sim.angular_momentum(0), l0);
  const double e1 = 0.5 * sim.angular_velocity(0).dot(sim.angular_momentum(0));
  EXPECT_NEAR(e1 / e0, 1.0, 1e-6);
  // And it did tumble: omega changed direction (not a steady spin about a principal axis).
  EXPECT_LT(sim.angular_velocity(0).normalized().dot(Vec3(300.0, -500.0, 800.0).normalized()),
            0.999);
}

}  // namespace
}  // namespace triax::dem
