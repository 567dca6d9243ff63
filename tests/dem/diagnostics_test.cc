// Contact counts, rattlers and coordination (SPEC §4) on hand-built scenes.
#include <gtest/gtest.h>

#include "dem/simulation.h"
#include "testutil/scenes.h"

namespace triax::dem {
namespace {

constexpr double kR = 3.101e-3;

TEST(DiagnosticsTest, CountsPerBodyPairRattlersAndCoordination) {
  // Spheres on the x axis (radius R, static overlaps): 0-1-2 a chain, 3 touching the wall
  // only, 4 isolated, and two clumps (5, 6) touching through two sphere pairs (one contact).
  Simulation sim(testutil::FixedMaterial(30.0, 0.8, 0.8), EngineOptions{});
  const int sph = sim.AddTemplate(ClumpTemplate::Sphere(kR, 1111.0));
  auto bar = ClumpTemplate::Create({{Vec3(0, -2e-3, 0), kR}, {Vec3(0, 2e-3, 0), kR}}, 1111.0);
  ASSERT_TRUE(bar.ok());
  const int dumbbell = sim.AddTemplate(*bar);
  const double d = 2 * kR - 1e-5;
  sim.AddBody(sph, Vec3(0, 0, 0.1), Quat::Identity());
  sim.AddBody(sph, Vec3(d, 0, 0.1), Quat::Identity());
  sim.AddBody(sph, Vec3(2 * d, 0, 0.1), Quat::Identity());
  Wall w;
  w.normal = Vec3::UnitZ();
  sim.AddWall(w);
  sim.AddBody(sph, Vec3(0.05, 0, kR - 1e-5), Quat::Identity());
  sim.AddBody(sph, Vec3(0.1, 0.1, 0.1), Quat::Identity());
  // Two dumbbells side by side along x: sphere pairs (lower, lower) and (upper, upper) touch.
  // The principal frame may swap axes; place them by the template's own sphere layout.
  const Vec3 axis = (bar->spheres()[1].center_m - bar->spheres()[0].center_m).normalized();
  const Quat q = Quat::FromTwoVectors(axis, Vec3::UnitY());
  sim.AddBody(dumbbell, Vec3(0.2, 0, 0.1), q);
  sim.AddBody(dumbbell, Vec3(0.2 + d, 0, 0.1), q);
  ASSERT_TRUE(sim.Initialize().ok());

  const ContactStats c = sim.Contacts();
  EXPECT_EQ(c.sphere_contacts, 2 + 1 + 2);  // chain, wall, dumbbell pairs
  EXPECT_EQ(c.particle_contacts, 2 + 1);    // the dumbbells' two pairs are one contact
  EXPECT_EQ(c.wall_contacts, 1);
  const std::vector<int> expected_per_body{1, 2, 1, 1, 0, 1, 1};
  EXPECT_EQ(c.contacts_per_body, expected_per_body);
  EXPECT_EQ(c.rattlers, 6);  // all but the chain's middle sphere
  EXPECT_DOUBLE_EQ(c.z, 2.0 * 3 / 7);
  EXPECT_DOUBLE_EQ(c.z_m, 0.0);  // no contact joins two non-rattlers
  EXPECT_GT(c.mean_contact_force_n, 0.0);
}

TEST(DiagnosticsTest, ZmCountsOnlyContactsBetweenNonRattlers) {
  // A closed triangle of three spheres (each 2 contacts) plus a fourth touching one corner:
  // contacts 4, Z = 8/4; rattler: the fourth (1 contact); Z_m = 2*3/3 = 2.
  Simulation sim(testutil::FixedMaterial(30.0, 0.8, 0.8), EngineOptions{});
  const int sph = sim.AddTemplate(ClumpTemplate::Sphere(kR, 1111.0));
  const double d = 2 * kR - 1e-5;
  sim.AddBody(sph, Vec3(0, 0, 0), Quat::Identity());
  sim.AddBody(sph, Vec3(d, 0, 0), Quat::Identity());
  sim.AddBody(sph, Vec3(0.5 * d, std::sqrt(0.75) * d, 0), Quat::Identity());
  sim.AddBody(sph, Vec3(-d, 0, 0), Quat::Identity());
  ASSERT_TRUE(sim.Initialize().ok());
  const ContactStats c = sim.Contacts();
  EXPECT_EQ(c.particle_contacts, 4);
  EXPECT_EQ(c.rattlers, 1);
  EXPECT_DOUBLE_EQ(c.z, 2.0);
  EXPECT_DOUBLE_EQ(c.z_m, 2.0);
}

TEST(DiagnosticsTest, WallForceAndStiffnessReported) {
  // One sphere pressed on a wall by delta: the wall feels K_n delta outwards and reports
  // the stiffness of its one contact.
  Simulation sim(testutil::FixedMaterial(30.0, 0.8, 0.8), EngineOptions{});
  const int sph = sim.AddTemplate(ClumpTemplate::Sphere(kR, 1111.0));
  Wall w;
  w.normal = Vec3::UnitZ();
  sim.AddWall(w);
  sim.AddBody(sph, Vec3(0, 0, kR - 2e-5), Quat::Identity());
  ASSERT_TRUE(sim.Initialize().ok());
  EXPECT_NEAR(sim.wall(0).NormalForce(), 77666.0 * 2e-5, 1e-9);
  EXPECT_EQ(sim.wall(0).stiffness_n_per_m, 77666.0);  // Initialize evaluates without a step
  // After a step: K_n plus the dashpot's one-step response c_n / dt, c_n = 2 xi sqrt(m K_n)
  // for e_n 0.8.
  ASSERT_TRUE(sim.Step(1).ok());
  EXPECT_EQ(sim.wall(0).contacts, 1);
  const double m = 1111.0 * 4.0 / 3.0 * M_PI * kR * kR * kR;
  const double xi = DampingRatio(RestitutionLaw::kForceEnd, 0.8).value();
  const double c_n = 2.0 * xi * std::sqrt(m * 77666.0);
  EXPECT_NEAR(sim.wall(0).stiffness_n_per_m, 77666.0 + c_n / sim.dt(), 1e-6 * 77666.0);
  EXPECT_GT(sim.wall(0).stiffness_n_per_m, 77666.0 * 1.1);
  EXPECT_EQ(sim.wall(0).contacts, 1);
}

}  // namespace
}  // namespace triax::dem
