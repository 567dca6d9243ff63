// Determinism, checkpoints and failure detection (SPEC §6).
#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <fstream>

#include "dem/simulation.h"
#include "testutil/scenes.h"

namespace triax::dem {
namespace {

std::unique_ptr<Simulation> Gas(int threads, uint64_t seed = 5, double factor = 0.1,
                                bool allow = false) {
  Material m;  // the study's intervals: per-body draws
  EngineOptions opt;
  opt.threads = threads;
  opt.seed = seed;
  opt.time_step_factor = factor;
  opt.allow_supercritical_dt = allow;
  auto sim = testutil::MakeGas(64, 0.05, ClumpTemplate::Tetrahedral(), m, opt, 1.0, 300.0, seed);
  return sim;
}

void ExpectIdentical(const Simulation& a, const Simulation& b) {
  ASSERT_EQ(a.num_bodies(), b.num_bodies());
  EXPECT_EQ(a.step_count(), b.step_count());
  EXPECT_EQ(a.time_s(), b.time_s());
  for (int i = 0; i < a.num_bodies(); ++i) {
    ASSERT_EQ(a.position(i), b.position(i)) << "body " << i;
    ASSERT_EQ(a.velocity(i), b.velocity(i)) << "body " << i;
    ASSERT_EQ(a.orientation(i).coeffs(), b.orientation(i).coeffs()) << "body " << i;
    ASSERT_EQ(a.angular_momentum(i), b.angular_momentum(i)) << "body " << i;
  }
  for (int w = 0; w < a.num_walls(); ++w) EXPECT_EQ(a.wall(w).force_n, b.wall(w).force_n);
}

TEST(DeterminismTest, SameSeedAndThreadsGiveBitIdenticalRuns) {
  for (int threads : {1, 2}) {
    auto a = Gas(threads), b = Gas(threads);
    ASSERT_TRUE(a->Initialize().ok());
    ASSERT_TRUE(b->Initialize().ok());
    ASSERT_TRUE(a->Step(3000).ok());
    ASSERT_TRUE(b->Step(3000).ok());
    ExpectIdentical(*a, *b);
  }
}

TEST(DeterminismTest, ThreadCountChangesOnlyRounding) {
  auto a = Gas(1), b = Gas(2);
  ASSERT_TRUE(a->Initialize().ok());
  ASSERT_TRUE(b->Initialize().ok());
  ASSERT_TRUE(a->Step(200).ok());
  ASSERT_TRUE(b->Step(200).ok());
  for (int i = 0; i < a->num_bodies(); ++i)
    EXPECT_NEAR((a->position(i) - b->position(i)).norm(), 0.0, 1e-12);
}

TEST(DeterminismTest, PerBodyDrawsAreSeededAndInsideTheIntervals) {
  auto a = Gas(1, 5), b = Gas(1, 6);
  ASSERT_TRUE(a->Initialize().ok());
  ASSERT_TRUE(b->Initialize().ok());
  bool differ = false;
  for (int i = 0; i < a->num_bodies(); ++i) {
    EXPECT_GE(a->particle_friction_deg(i), 28.0);
    EXPECT_LT(a->particle_friction_deg(i), 44.0);
    EXPECT_GE(a->particle_restitution(i), 0.74);
    EXPECT_LT(a->particle_restitution(i), 0.84);
    EXPECT_GE(a->wall_restitution(i), 0.70);
    EXPECT_LT(a->wall_restitution(i), 0.82);
    differ = differ || a->particle_friction_deg(i) != b->particle_friction_deg(i);
  }
  EXPECT_TRUE(differ);
}

TEST(CheckpointTest, ContinuationIsBitIdentical) {
  for (int threads : {1, 2}) {
    auto straight = Gas(threads);
    auto stopped = Gas(threads);
    ASSERT_TRUE(straight->Initialize().ok());
    ASSERT_TRUE(stopped->Initialize().ok());
    ASSERT_TRUE(straight->Step(4000).ok());
    ASSERT_TRUE(stopped->Step(1500).ok());
    const std::string path = ::testing::TempDir() + "/triax_ckpt_test.ckpt";
    ASSERT_TRUE(stopped->SaveCheckpoint(path).ok());
    stopped.reset();
    auto resumed = Simulation::LoadCheckpoint(path);
    ASSERT_TRUE(resumed.ok()) << resumed.status().ToString();
    EXPECT_EQ((*resumed)->step_count(), 1500);
    ASSERT_TRUE((*resumed)->Step(2500).ok());
    ExpectIdentical(*straight, **resumed);
    EXPECT_EQ(straight->Energy().slip_j, (*resumed)->Energy().slip_j);
    std::remove(path.c_str());
  }
}

// The float geometry (SPEC §6's knob) travels in the checkpoint: a resumed run continues
// in float, bit for bit, and differs from the double run.
TEST(CheckpointTest, FloatGeometryContinuesExactly) {
  auto straight = Gas(1), stopped = Gas(1), dbl = Gas(1);
  for (auto* s : {&straight, &stopped}) (*s)->set_geometry_precision(GeometryPrecision::kFloat);
  for (auto* s : {&straight, &stopped, &dbl}) ASSERT_TRUE((*s)->Initialize().ok());
  ASSERT_TRUE(straight->Step(3000).ok());
  ASSERT_TRUE(dbl->Step(3000).ok());
  ASSERT_TRUE(stopped->Step(1000).ok());
  auto resumed = Simulation::DeserializeState(stopped->SerializeState());
  ASSERT_TRUE(resumed.ok()) << resumed.status().ToString();
  EXPECT_EQ((*resumed)->geometry_precision(), GeometryPrecision::kFloat);
  ASSERT_TRUE((*resumed)->Step(2000).ok());
  ExpectIdentical(*straight, **resumed);
  bool differ = false;
  for (int b = 0; b < dbl->num_bodies(); ++b) differ |= dbl->position(b) != straight->position(b);
  EXPECT_TRUE(differ);
}

TEST(CheckpointTest, CorruptTruncatedAndForeignFilesAreRefused) {
  auto sim = Gas(1);
  ASSERT_TRUE(sim->Initialize().ok());
  ASSERT_TRUE(sim->Step(100).ok());
  const std::string good = sim->SerializeState();
  ASSERT_TRUE(Simulation::DeserializeState(good).ok());

  std::string flipped = good;
  flipped[good.size() / 2] ^= 0x40;
  auto r = Simulation::DeserializeState(flipped);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);
  EXPECT_NE(r.status().message().find("hash"), std::string::npos);

  r = Simulation::DeserializeState(good.substr(0, good.size() - 100));
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kDataLoss);

  r = Simulation::DeserializeState(
      "PK\x03\x04 this is a zip file, not a checkpoint at all........");
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("magic"), std::string::npos);

  std::string future = good;
  future[8] = 99;  // version
  r = Simulation::DeserializeState(future);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("version"), std::string::npos);

  auto missing = Simulation::LoadCheckpoint(::testing::TempDir() + "/no/such/file.ckpt");
  EXPECT_EQ(missing.status().code(), StatusCode::kNotFound);
}

TEST(TimeStepTest, StudyClumpCriticalStepMatchesHandValue) {
  // Hand value: particle-particle contact, K = 58250 N/m, m* = m/2, I* = I/2, arm 5 mm:
  // omega^2 = K (2/m + 2 r^2/I) with m = 3.6994e-4 kg, I = 2.8694e-9 kg m^2
  //         = 58250 (5406.3 + 17425.2) = 1.32994e9 -> 2/omega = 5.4842e-5 s; the smallest
  // e_n = 0.74 (force law, xi = 0.101977) scales it by sqrt(1 + xi^2) - xi = 0.90320.
  auto sim = Gas(1);
  ASSERT_TRUE(sim->Initialize().ok());
  const TimeStepInfo& ts = sim->time_step();
  EXPECT_NEAR(ts.dt_crit_s, 5.4842e-5 * 0.90320, 2e-3 * 5.4842e-5);
  EXPECT_LT(ts.dt_crit_rotation_s, ts.dt_crit_translation_s);  // rotation is the faster mode
  EXPECT_DOUBLE_EQ(sim->dt(), 0.1 * ts.dt_crit_s);
  // The dense-packing bound (time_step.h): xi_p = 6.9 / sqrt(1.8) x 0.101977 = 0.52448,
  // 2/omega / sqrt(1.8) x (sqrt(1 + xi_p^2) - xi_p) = 5.4842e-5 x 0.74536 x 0.60472.
  EXPECT_NEAR(ts.dt_crit_packing_s, 5.4842e-5 * 0.74536 * 0.60472, 2e-3 * 2.47e-5);
  EXPECT_NEAR(ts.dt_crit_packing_s / ts.dt_crit_s, 0.499, 0.003);
}

TEST(TimeStepTest, FactorAboveOneIsRefused) {
  auto sim = Gas(1, 5, 1.5);
  Status s = sim->Initialize();
  EXPECT_EQ(s.code(), StatusCode::kFailedPrecondition);
  EXPECT_EQ(sim->failure(), EngineFailure::kTimeStepTooLarge);
  EXPECT_NE(s.message().find("time_step_factor"), std::string::npos);
}

TEST(TimeStepTest, SupercriticalStepEndsWithAReasonNotNaN) {
  // Allowed past critical (a stability study): a dense, fast gas blows up; the engine stops
  // at a failing step with a named reason and every reported value finite.
  auto sim = Gas(1, 5, 4.0, /*allow=*/true);
  ASSERT_TRUE(sim->Initialize().ok());
  Status s = sim->Step(200000);
  ASSERT_EQ(s.code(), StatusCode::kAborted) << s.ToString();
  EXPECT_NE(sim->failure(), EngineFailure::kNone);
  EXPECT_FALSE(sim->failure_message().empty());
  EXPECT_LT(sim->step_count(), 200000);
  // A failed engine refuses to go on.
  EXPECT_EQ(sim->Step(1).code(), StatusCode::kAborted);
}

TEST(TimeStepTest, StopRequestEndsStepCleanly) {
  auto sim = Gas(1);
  ASSERT_TRUE(sim->Initialize().ok());
  sim->RequestStop();
  EXPECT_EQ(sim->Step(100).code(), StatusCode::kCancelled);
  EXPECT_EQ(sim->step_count(), 0);
  EXPECT_TRUE(sim->Step(10).ok());
  EXPECT_EQ(sim->step_count(), 10);
}

}  // namespace
}  // namespace triax::dem

namespace triax::dem {
namespace {

TEST(BlowUpTest, ParticleThroughAWallIsCaught) {
  // A sphere fired at a wall so fast that one step carries its centre behind the plane
  // (v dt > R): the engine stops with kThroughWall, never a NaN.
  Material m = testutil::FixedMaterial(0.0, 0.9, 0.9);
  Simulation sim(m, EngineOptions{});
  const int t = sim.AddTemplate(ClumpTemplate::Sphere(3.101e-3, 1111.0));
  Wall w;
  w.normal = Vec3::UnitZ();
  sim.AddWall(w);
  sim.AddBody(t, Vec3(0, 0, 4e-3), Quat::Identity(), Vec3(0, 0, -2000.0));
  ASSERT_TRUE(sim.Initialize().ok());
  Status s = sim.Step(100);
  ASSERT_EQ(s.code(), StatusCode::kAborted);
  EXPECT_EQ(sim.failure(), EngineFailure::kThroughWall) << EngineFailureName(sim.failure());
  EXPECT_TRUE(std::isfinite(sim.position(0).z()));
}

TEST(BlowUpTest, ExcessiveOverlapIsCaught) {
  // Two spheres driven into each other at 500 m/s: the overlap passes the radius.
  Simulation sim(testutil::FixedMaterial(0.0, 0.9, 0.9), EngineOptions{});
  const int t = sim.AddTemplate(ClumpTemplate::Sphere(3.101e-3, 1111.0));
  sim.AddBody(t, Vec3(0, 0, 0), Quat::Identity(), Vec3(500, 0, 0));
  sim.AddBody(t, Vec3(6.3e-3, 0, 0), Quat::Identity(), Vec3(-500, 0, 0));
  ASSERT_TRUE(sim.Initialize().ok());
  EXPECT_EQ(sim.Step(1000).code(), StatusCode::kAborted);
  EXPECT_EQ(sim.failure(), EngineFailure::kExcessiveOverlap);
}

}  // namespace
}  // namespace triax::dem
