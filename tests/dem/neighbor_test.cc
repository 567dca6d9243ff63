// Neighbour lists: rebuilt only when needed, never missing a contact, histories kept.
#include <gtest/gtest.h>

#include "dem/simulation.h"
#include "testutil/scenes.h"

namespace triax::dem {
namespace {

std::unique_ptr<Simulation> FrictionalGas(double skin_factor, int threads, uint64_t seed = 3) {
  Material m = testutil::FixedMaterial(30.0, 0.7, 0.7);
  m.particle_wall.friction_deg = {10.0, 10.0};
  EngineOptions opt;
  opt.skin_factor = skin_factor;
  opt.threads = threads;
  auto sim = testutil::MakeGas(64, 0.05, ClumpTemplate::Tetrahedral(), m, opt, 1.0, 300.0, seed);
  EXPECT_TRUE(sim->Initialize().ok());
  return sim;
}

// Touching sphere pairs of different bodies by brute force over all pairs.
int64_t BruteForceContacts(const Simulation& sim) {
  int64_t n = 0;
  for (int a = 0; a < sim.num_spheres(); ++a) {
    for (int b = a + 1; b < sim.num_spheres(); ++b) {
      if (sim.sphere_body(a) == sim.sphere_body(b)) continue;
      const double rs = sim.sphere_radius(a) + sim.sphere_radius(b);
      if ((sim.sphere_position(a) - sim.sphere_position(b)).squaredNorm() < rs * rs) ++n;
    }
    for (int w = 0; w < sim.num_walls(); ++w)
      if (sim.wall(w).Distance(sim.sphere_position(a)) < sim.sphere_radius(a)) ++n;
  }
  return n;
}

TEST(NeighborTest, ListNeverMissesAContact) {
  auto sim = FrictionalGas(0.3, 1);
  int64_t seen = 0;
  for (int k = 0; k < 40; ++k) {
    ASSERT_TRUE(sim->Step(250).ok());
    const int64_t brute = BruteForceContacts(*sim);
    EXPECT_EQ(sim->Contacts().sphere_contacts, brute) << "after " << sim->step_count() << " steps";
    seen += brute;
  }
  EXPECT_GT(seen, 20);
  EXPECT_GT(sim->neighbor_rebuilds(), 5);  // the test exercised rebuilds
}

TEST(NeighborTest, SkinChangesRebuildsButNotTheTrajectory) {
  // With one thread the force sum runs over touching pairs in (a, b) order whatever the
  // candidate list holds, so any skin must give bit-identical trajectories: this proves that
  // rebuilds lose no contact and carry every tangential history over.
  auto fine = FrictionalGas(0.02, 1);
  auto coarse = FrictionalGas(1.5, 1);
  ASSERT_TRUE(fine->Step(6000).ok());
  ASSERT_TRUE(coarse->Step(6000).ok());
  EXPECT_GT(fine->neighbor_rebuilds(), 10 * coarse->neighbor_rebuilds());
  for (int b = 0; b < fine->num_bodies(); ++b) {
    ASSERT_EQ(fine->position(b), coarse->position(b)) << "body " << b;
    ASSERT_EQ(fine->angular_momentum(b), coarse->angular_momentum(b)) << "body " << b;
  }
  EXPECT_GT(fine->Energy().slip_j, 0.0);  // friction was at work
}

// The near list (neighbor_list.h) visits only the candidates close to touching; the pairs it
// leaves out cannot touch before it is rebuilt, so the trajectory, the energies and the
// contact count must be bit-identical to the whole list's, at one thread and at two.
TEST(NeighborTest, NearListChangesNothingButTheWork) {
  for (int threads : {1, 2}) {
    auto whole = FrictionalGas(0.6, threads);
    auto near = FrictionalGas(0.6, threads);
    whole->set_near_fraction(1.0);
    near->set_near_fraction(0.05);
    for (int k = 0; k < 16; ++k) {
      ASSERT_TRUE(whole->Step(250).ok());
      ASSERT_TRUE(near->Step(250).ok());
      EXPECT_EQ(near->Contacts().sphere_contacts, whole->Contacts().sphere_contacts);
      EXPECT_EQ(near->Contacts().sphere_contacts, BruteForceContacts(*near));
      // The histories as the analyses read them (the near list keeps its own copy).
      EXPECT_EQ(near->Contacts().mean_contact_force_n, whole->Contacts().mean_contact_force_n);
      EXPECT_EQ(near->UnbalancedForce(), whole->UnbalancedForce());
      // And as the checkpoint stores them: a restored copy (near list not yet built) reads
      // the same contact forces.
      auto restored = Simulation::DeserializeState(near->SerializeState());
      ASSERT_TRUE(restored.ok()) << restored.status().ToString();
      const auto tc = near->TouchingContacts(), rc = (*restored)->TouchingContacts();
      ASSERT_EQ(tc.size(), rc.size());
      for (size_t i = 0; i < tc.size(); ++i)
        EXPECT_EQ(tc[i].normal_force_n, rc[i].normal_force_n) << i;
    }
    EXPECT_LT(near->near_pairs(), whole->near_pairs());  // it did leave pairs out
    EXPECT_EQ(whole->near_pairs(), whole->candidate_pairs());
    EXPECT_GT(near->near_rebuilds(), 3 * near->neighbor_rebuilds());  // and was rebuilt
    EXPECT_EQ(near->neighbor_rebuilds(), whole->neighbor_rebuilds());
    for (int b = 0; b < whole->num_bodies(); ++b) {
      ASSERT_EQ(near->position(b), whole->position(b)) << threads << " threads, body " << b;
      ASSERT_EQ(near->velocity(b), whole->velocity(b)) << threads << " threads, body " << b;
      ASSERT_EQ(near->angular_momentum(b), whole->angular_momentum(b)) << "body " << b;
    }
    EXPECT_EQ(near->Energy().damping_j, whole->Energy().damping_j);
    EXPECT_EQ(near->Energy().slip_j, whole->Energy().slip_j);
    EXPECT_EQ(near->Energy().elastic_j, whole->Energy().elastic_j);
    EXPECT_GT(near->Energy().slip_j, 0.0);
  }
}

}  // namespace
}  // namespace triax::dem
