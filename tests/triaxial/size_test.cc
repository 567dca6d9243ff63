// Mixed sizes (JobSpec.size, sample.h DrawScales and GenerateCloud's scales):
// - a scaled template against the quadrature of the scaled spheres (volume, inertia, bounding
//   radius: lengths x s, volume x s^3, inertia x s^5);
// - the draws against their distributions: a linear grading curve by volume, a discrete mix
//   by volume fractions;
// - a polydisperse cloud without overlapping bounding spheres, inside its box, with the
//   largest and the smallest clump where the draws put them;
// - a small job of size ratio 3 completes, its time step set by the lightest clump, its e_WOR
//   from each rattler's own volume.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>

#include "dem/clump_template.h"
#include "triaxial/runner.h"
#include "triaxial/sample.h"

namespace triax::protocol {
namespace {

TEST(SizeTest, AScaledTemplateMatchesTheQuadratureOfItsScaledSpheres) {
  const dem::ClumpTemplate t = dem::ClumpTemplate::Tetrahedral();
  for (double s : {0.5, 2.0, 3.7}) {
    const dem::ClumpTemplate scaled = t.Scaled(s);
    std::vector<dem::SphereSpec> spheres = t.spheres();
    for (auto& sp : spheres) {
      sp.center_m *= s;
      sp.radius_m *= s;
    }
    auto direct = dem::ClumpTemplate::Create(spheres, t.density_kg_m3());
    ASSERT_TRUE(direct.ok());
    EXPECT_NEAR(scaled.volume_m3() / direct->volume_m3(), 1.0, 1e-6) << s;
    EXPECT_NEAR(scaled.mass_kg() / (t.mass_kg() * s * s * s), 1.0, 1e-12);
    for (int k = 0; k < 3; ++k)
      EXPECT_NEAR(scaled.principal_moments_kgm2()[k] / direct->principal_moments_kgm2()[k], 1.0,
                  1e-6)
          << s;
    EXPECT_NEAR(scaled.bounding_radius_m() / direct->bounding_radius_m(), 1.0, 1e-12);
  }
}

TEST(SizeTest, DrawsFollowTheirDistributionsByVolume) {
  // A linear grading curve: the volume share of clumps below s is (s - 1) / (ratio - 1).
  v1::SizeSpec u;
  u.set_distribution(v1::SIZE_DISTRIBUTION_UNIFORM_BY_VOLUME);
  u.set_size_ratio(3.0);
  const std::vector<double> s = DrawScales(u, 40000, 1);
  ASSERT_EQ(s.size(), 40000u);
  EXPECT_EQ(*std::min_element(s.begin(), s.end()), 1.0);
  EXPECT_NEAR(*std::max_element(s.begin(), s.end()), 3.0, 1e-12);
  double total = 0.0;
  for (double x : s) total += x * x * x;
  for (double cut : {1.5, 2.0, 2.5}) {
    double below = 0.0;
    for (double x : s)
      if (x < cut) below += x * x * x;
    // 64 classes 1.7 % wide and 40,000 draws: within 0.02 of the curve.
    EXPECT_NEAR(below / total, (cut - 1.0) / 2.0, 0.02) << "cut " << cut;
  }
  EXPECT_NE(s, DrawScales(u, 40000, 2));  // seeded
  EXPECT_EQ(s, DrawScales(u, 40000, 1));
  // A discrete mix by volume: 70 % of the volume in s = 1, 30 % in s = 2.
  v1::SizeSpec d;
  d.set_distribution(v1::SIZE_DISTRIBUTION_DISCRETE);
  d.add_sizes(1.0);
  d.add_sizes(2.0);
  d.add_volume_fractions(0.7);
  d.add_volume_fractions(0.3);
  const std::vector<double> m = DrawScales(d, 3000, 1);
  double v1 = 0.0, v2 = 0.0;
  for (double x : m) (x == 1.0 ? v1 : v2) += x * x * x;
  EXPECT_NEAR(v1 / (v1 + v2), 0.7, 0.005);
  EXPECT_TRUE(DrawScales(v1::SizeSpec{}, 100, 1).empty());  // one size
}

TEST(SizeTest, APolydisperseCloudHasNoOverlapsAndStaysInItsBox) {
  v1::SizeSpec u;
  u.set_distribution(v1::SIZE_DISTRIBUTION_UNIFORM_BY_VOLUME);
  u.set_size_ratio(4.0);
  CloudSpec cloud;
  cloud.n = 300;
  cloud.bounding_fraction = 0.25;
  cloud.scales = DrawScales(u, cloud.n, 9);
  auto sim = GenerateCloud(dem::ClumpTemplate::Tetrahedral(), dem::Material{}, dem::EngineOptions{},
                           cloud);
  ASSERT_TRUE(sim.ok()) << sim.status().ToString();
  dem::Simulation& s = **sim;
  ASSERT_EQ(s.num_bodies(), 300);
  const double side = s.box().Lengths().x();
  double r_min = 1e300, r_max = 0.0;
  for (int a = 0; a < s.num_bodies(); ++a) {
    const double ra = s.body_template(a).bounding_radius_m();
    r_min = std::min(r_min, ra);
    r_max = std::max(r_max, ra);
    for (int k = 0; k < 3; ++k) {
      EXPECT_GE(s.position(a)[k], ra * (1 - 1e-12));
      EXPECT_LE(s.position(a)[k], side - ra * (1 - 1e-12));
    }
    for (int b = a + 1; b < s.num_bodies(); ++b) {
      const double rb = s.body_template(b).bounding_radius_m();
      ASSERT_GE((s.position(a) - s.position(b)).norm(), ra + rb) << a << " " << b;
    }
  }
  EXPECT_GT(r_max / r_min, 3.0);                   // the draws reached both ends
  EXPECT_LT(s.particles().templates.size(), 65u);  // classes, not one template per clump
  ASSERT_TRUE(s.Initialize().ok());
  // The time step is the lightest clump's: the same as a cloud of the smallest size alone.
  CloudSpec mono;
  mono.n = 50;
  auto small =
      GenerateCloud(dem::ClumpTemplate::Tetrahedral(), dem::Material{}, dem::EngineOptions{}, mono);
  ASSERT_TRUE(small.ok());
  ASSERT_TRUE((*small)->Initialize().ok());
  EXPECT_EQ(s.dt(), (*small)->dt());  // the smallest class is s = 1 exactly
}

TEST(SizeTest, ASmallJobOfSizeRatioThreeCompletes) {
  v1::JobSpec spec;
  spec.set_num_clumps(200);
  spec.set_confining_pressure_pa(50e3);
  spec.mutable_compaction()->set_friction_deg(5.0);
  spec.mutable_compaction()->set_max_wall_speed_m_s(1.0);
  spec.mutable_shear()->set_inertial_number(1e-3);
  spec.mutable_shear()->set_stop_strain(0.02);
  spec.mutable_shear()->set_critical_strain_min(0.01);
  spec.mutable_size()->set_distribution(v1::SIZE_DISTRIBUTION_UNIFORM_BY_VOLUME);
  spec.mutable_size()->set_size_ratio(3.0);
  const v1::JobSpec resolved = WithDefaults(spec);
  ASSERT_TRUE(ValidateJobSpec(resolved).ok()) << ValidateJobSpec(resolved).ToString();
  std::vector<v1::Sample> samples;
  RunCallbacks cb;
  cb.on_sample = [&](const v1::Sample& s) { samples.push_back(s); };
  const JobOutcome o = RunTriaxialTest(resolved, cb);
  ASSERT_EQ(o.state, v1::JOB_STATE_COMPLETED) << o.message;
  ASSERT_FALSE(samples.empty());
  const v1::Sample& last = samples.back();
  EXPECT_GT(last.e(), 0.2);
  EXPECT_LT(last.e(), 1.5);
  if (last.rattlers() > 0 && last.has_e_wor()) {
    EXPECT_GT(last.e_wor(), last.e());
  }
  // Bad sizes are named.
  v1::JobSpec bad = spec;
  bad.mutable_size()->set_size_ratio(20.0);
  bad.mutable_size()->add_sizes(1.0);
  const Status st = ValidateJobSpec(WithDefaults(bad));
  EXPECT_NE(st.message().find("size.size_ratio"), std::string::npos) << st.message();
  EXPECT_NE(st.message().find("size.sizes"), std::string::npos) << st.message();
  v1::JobSpec frac = spec;
  frac.mutable_size()->set_distribution(v1::SIZE_DISTRIBUTION_DISCRETE);
  frac.mutable_size()->add_sizes(1.0);
  frac.mutable_size()->add_sizes(2.0);
  frac.mutable_size()->add_volume_fractions(0.5);
  frac.mutable_size()->add_volume_fractions(0.4);
  EXPECT_NE(ValidateJobSpec(WithDefaults(frac)).message().find("sum to 0.9"), std::string::npos)
      << ValidateJobSpec(WithDefaults(frac)).message();
}

}  // namespace
}  // namespace triax::protocol
