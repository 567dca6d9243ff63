// Gravity (Simulation::set_gravity) and the contact stress (ContactStressSum), against closed
// forms:
// - free fall: velocity Verlet is exact for a constant force, so x(t) = x0 + v0 t + g t^2 / 2
//   and the booked work of gravity equals the kinetic energy gained, to rounding;
// - a column of clumps settled on the bottom wall of a box with frictionless walls: the
//   bottom wall carries the whole weight (within 0.1 %), and the Love-Weber sum closes on
//   the boundary: its zz part is the weight times the height of the centre of mass above
//   the bottom, its xx part the x-hi wall's force times the box width (at static
//   equilibrium: sum over a particle's contacts of f = -m g);
// - a frictional, damped gas under gravity: the energy balance (gravity's work included)
//   closes;
// - zero gravity adds no arithmetic (bit-identical trajectories), and a checkpoint carries
//   gravity and its work (continuation bit-identical).
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "dem/simulation.h"
#include "testutil/scenes.h"

namespace triax::dem {
namespace {

constexpr double kG = 9.81;

TEST(GravityTest, FreeFallIsExactAndItsWorkIsTheKineticEnergyGained) {
  Simulation sim(testutil::FixedMaterial(30.0, 0.8, 0.8), EngineOptions{});
  const int t = sim.AddTemplate(ClumpTemplate::Tetrahedral());
  const Vec3 x0(0.01, -0.02, 0.3), v0(0.1, 0.0, 0.5);
  sim.AddBody(t, x0, Quat::Identity(), v0);
  const Vec3 g(0.0, 0.0, -kG);
  sim.set_gravity(g);
  ASSERT_TRUE(sim.Initialize().ok());
  EXPECT_NEAR(sim.force(0).z(), -kG * sim.mass(0), 1e-15);
  const double e0 = sim.Energy().kinetic_j;
  ASSERT_TRUE(sim.Step(static_cast<int64_t>(0.3 / sim.dt())).ok());
  const double time = sim.time_s();
  const Vec3 expected = x0 + v0 * time + 0.5 * g * time * time;
  // Exact but for the rounding of ~60,000 additions (~1e-17 m each).
  EXPECT_LT((sim.position(0) - expected).norm(), 1e-10)
      << sim.position(0).transpose() << " vs " << expected.transpose();
  EXPECT_NEAR(sim.velocity(0).z(), v0.z() - kG * time, 1e-10);
  const EnergyBalance e = sim.Energy();
  EXPECT_GT(e.gravity_work_j, 0.0);  // it rose and fell below its start
  EXPECT_NEAR(e.kinetic_j - e0, e.gravity_work_j, 1e-12 * e.gravity_work_j);
  EXPECT_NEAR(e.Error(), 0.0, 1e-12 * e.gravity_work_j);
}

// 48 clumps dropped from a loose lattice into a 0.04 m x 0.04 m box (walls frictionless, the
// lid out of reach), damped (e_n 0.3) until at rest.
std::unique_ptr<Simulation> SettledColumn(int threads) {
  Material m = testutil::FixedMaterial(25.0, 0.3, 0.3);
  EngineOptions opt;
  opt.threads = threads;
  opt.time_step_factor = 0.3;
  auto sim = std::make_unique<Simulation>(m, opt);
  const int t = sim->AddTemplate(ClumpTemplate::Tetrahedral());
  sim->AddBox(Vec3::Zero(), Vec3(0.04, 0.04, 0.3));
  Rng rng(5);
  int placed = 0;
  for (int k = 0; placed < 48; ++k)
    for (int i = 0; i < 4 && placed < 48; ++i)
      for (int j = 0; j < 4 && placed < 48; ++j, ++placed)
        sim->AddBody(t, Vec3(0.005 + 0.01 * i, 0.005 + 0.01 * j, 0.006 + 0.012 * k),
                     testutil::RandomQuat(rng));
  sim->set_gravity(Vec3(0.0, 0.0, -kG));
  EXPECT_TRUE(sim->Initialize().ok());
  // ~0.6 s: the column falls and settles; then run until it is at rest.
  EXPECT_TRUE(sim->Step(static_cast<int64_t>(0.6 / sim->dt())).ok());
  for (int i = 0; i < 40 && sim->KineticEnergy() > 1e-12; ++i)
    EXPECT_TRUE(sim->Step(static_cast<int64_t>(0.05 / sim->dt())).ok());
  return sim;
}

TEST(GravityTest, AColumnAtRestPutsItsWeightOnTheBottomWall) {
  auto sim = SettledColumn(1);
  double weight = 0.0, mz = 0.0;
  for (int b = 0; b < sim->num_bodies(); ++b) {
    weight += sim->mass(b) * kG;
    mz += sim->mass(b) * kG * sim->position(b).z();
  }
  const BoxBoundary& box = sim->box();
  ASSERT_LT(sim->KineticEnergy(), 1e-10);
  const double bottom = box.NormalForce(2, Side::kLo);
  EXPECT_NEAR(bottom / weight, 1.0, 1e-3) << "bottom wall " << bottom << " N, weight " << weight;
  EXPECT_EQ(box.NormalForce(2, Side::kHi), 0.0);     // the lid is out of reach
  EXPECT_GT(sim->Contacts().particle_contacts, 48);  // a packed column, not a heap of singles
  // The contact stress closes on the boundary and the weight.
  const Mat3 s = sim->ContactStressSum();
  EXPECT_NEAR(s(2, 2) / mz, 1.0, 1e-3) << s(2, 2) << " vs M g z_cm " << mz;
  const double lx = box.Lengths().x();
  const double fx = box.NormalForce(0, Side::kHi);
  ASSERT_GT(fx, 0.0);
  EXPECT_NEAR(s(0, 0) / (fx * lx), 1.0, 2e-3) << s(0, 0) << " vs " << fx * lx;
  EXPECT_GT(s(2, 2), s(0, 0));  // the column is loaded by its weight: vertical > horizontal
}

double GasEnergyError(const Vec3& g, double* budget_out) {
  Material m = testutil::FixedMaterial(30.0, 0.8, 0.8);
  EngineOptions opt;
  opt.time_step_factor = 0.1;
  auto sim = testutil::MakeGas(27, 0.04, ClumpTemplate::Tetrahedral(), m, opt, 0.3, 50.0, 3);
  sim->set_gravity(g);
  EXPECT_TRUE(sim->Initialize().ok());
  EXPECT_TRUE(sim->Step(40000).ok());
  const EnergyBalance e = sim->Energy();
  *budget_out = e.initial_j + std::abs(e.gravity_work_j) + e.damping_j + e.slip_j;
  return e.Error();
}

// The engine's own energy error in a damped, frictional gas at dt factor 0.1 is ~0.7 % of
// the energy turned over (the dashpots' and the slip's first-order terms); gravity's work,
// booked exactly for the drift, must add nothing to it.
TEST(GravityTest, EnergyBalanceClosesInAFrictionalGasUnderGravity) {
  double budget0 = 0.0, budget = 0.0;
  const double err0 = GasEnergyError(Vec3::Zero(), &budget0);
  const double err = GasEnergyError(Vec3(0.0, 0.0, -kG), &budget);
  EXPECT_GT(budget, 1.5 * budget0);  // gravity did work worth counting
  EXPECT_LT(std::abs(err) / budget, 0.01);
  EXPECT_LT(std::abs(err) / budget, 1.25 * std::abs(err0) / budget0)
      << "relative error " << err / budget << " under gravity, " << err0 / budget0 << " without";
}

bool SameBits(double a, double b) { return std::memcmp(&a, &b, sizeof a) == 0; }

TEST(GravityTest, ZeroGravityChangesNothingAndACheckpointCarriesIt) {
  Material m = testutil::FixedMaterial(30.0, 0.8, 0.8);
  auto make = [&] {
    return testutil::MakeGas(27, 0.04, ClumpTemplate::Tetrahedral(), m, EngineOptions{}, 0.3, 50.0,
                             4);
  };
  auto plain = make(), zero = make();
  zero->set_gravity(Vec3::Zero());
  ASSERT_TRUE(plain->Initialize().ok());
  ASSERT_TRUE(zero->Initialize().ok());
  ASSERT_TRUE(plain->Step(3000).ok());
  ASSERT_TRUE(zero->Step(3000).ok());
  for (int b = 0; b < plain->num_bodies(); ++b)
    for (int k = 0; k < 3; ++k) ASSERT_TRUE(SameBits(plain->position(b)[k], zero->position(b)[k]));
  // Under gravity: save, restore, continue; the same as running on.
  auto g = make();
  g->set_gravity(Vec3(0.0, 0.0, -kG));
  ASSERT_TRUE(g->Initialize().ok());
  ASSERT_TRUE(g->Step(2000).ok());
  auto copy = Simulation::DeserializeState(g->SerializeState());
  ASSERT_TRUE(copy.ok()) << copy.status().ToString();
  EXPECT_EQ((*copy)->gravity(), g->gravity());
  ASSERT_TRUE(g->Step(2000).ok());
  ASSERT_TRUE((*copy)->Step(2000).ok());
  for (int b = 0; b < g->num_bodies(); ++b)
    for (int k = 0; k < 3; ++k) ASSERT_TRUE(SameBits(g->position(b)[k], (*copy)->position(b)[k]));
  EXPECT_TRUE(SameBits(g->Energy().gravity_work_j, (*copy)->Energy().gravity_work_j));
  EXPECT_NE(g->Energy().gravity_work_j, 0.0);
}

}  // namespace
}  // namespace triax::dem
