// JobSpec defaults and validation: every rule, with its message (issue 3).
#include <google/protobuf/util/json_util.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <limits>

#include "triaxial/runner.h"
#include "triaxial/sample.h"

namespace triax::protocol {
namespace {

TEST(JobSpecTest, DefaultsAreTheStudysAndValid) {
  v1::JobSpec s = WithDefaults(v1::JobSpec{});
  EXPECT_EQ(s.num_clumps(), 7500);
  EXPECT_EQ(s.confining_pressure_pa(), 100e3);
  EXPECT_EQ(s.compaction().friction_deg(), 0.01);
  EXPECT_EQ(s.shear().inertial_number(), 2e-4);
  EXPECT_EQ(s.shear().stop_strain(), 0.8);
  EXPECT_DOUBLE_EQ(s.shear().critical_strain_min(), 0.6);
  EXPECT_EQ(s.shear().critical_strain_max(), 0.8);
  EXPECT_EQ(s.material().particle_particle().k_n_n_per_m(), 58250.0);
  EXPECT_EQ(s.material().particle_wall().k_n_n_per_m(), 77666.0);
  EXPECT_EQ(s.material().particle_particle().friction_deg_min(), 28.0);
  EXPECT_EQ(s.material().particle_particle().friction_deg_max(), 44.0);
  EXPECT_EQ(s.material().particle_wall().restitution_min(), 0.70);
  EXPECT_EQ(s.material().restitution_law(), v1::RESTITUTION_LAW_FORCE_END);
  EXPECT_EQ(s.numerics().time_step_factor(), 0.3);
  EXPECT_EQ(s.sampling().strain_interval(), 0.002);
  EXPECT_TRUE(ValidateJobSpec(s).ok()) << ValidateJobSpec(s).message();
  // A set field is kept.
  v1::JobSpec mine;
  mine.set_num_clumps(42);
  EXPECT_EQ(WithDefaults(mine).num_clumps(), 42);
}

// The compaction servo's defaults (issue 11): YADE's steady-flow servo with the dead band in a
// cloud of 0.3; the damped servo's own gain and cap when servo_memory is 0; and a spec resolved
// before servo_memory existed keeps the servo it ran with.
TEST(JobSpecTest, CompactionServoDefaultsAndOldSpecsKeepTheirs) {
  const v1::JobSpec fresh = WithDefaults(v1::JobSpec{});
  EXPECT_EQ(fresh.compaction().servo_memory(), 0.8);
  EXPECT_TRUE(fresh.compaction().servo_memory_dead_band());
  EXPECT_EQ(fresh.compaction().servo_gain(), 1.0);
  EXPECT_EQ(fresh.compaction().max_wall_speed_m_s(), 1.0);
  // The cloud: left to the runner's N rule (one field per knob), 0.3 at the study's N; smaller
  // samples get a cloud as dense inside the box its centres can reach, one that generates (0.3
  // over the whole box ends every small job at generation).
  EXPECT_FALSE(fresh.compaction().has_bounding_fraction());
  EXPECT_EQ(DefaultCloudFraction(7500), 0.3);
  EXPECT_EQ(DefaultCloudFraction(20000), 0.3);
  EXPECT_EQ(DefaultCloudFraction(1000), 0.2662);
  EXPECT_EQ(DefaultCloudFraction(300), 0.237);
  for (int64_t n : {1, 10, 100, 1000, 5000})
    EXPECT_LT(DefaultCloudFraction(n), DefaultCloudFraction(2 * n)) << n;
  // Resolving a resolved spec again changes nothing (a stored job resumed, an archive re-run).
  EXPECT_EQ(WithDefaults(fresh).SerializeAsString(), fresh.SerializeAsString());

  v1::JobSpec damped;
  damped.mutable_compaction()->set_servo_memory(0.0);
  const v1::JobSpec d = WithDefaults(damped);
  EXPECT_EQ(d.compaction().servo_gain(), 0.5);
  EXPECT_EQ(d.compaction().max_wall_speed_m_s(), 0.5);
  EXPECT_TRUE(ValidateJobSpec(d).ok()) << ValidateJobSpec(d).message();

  // The compaction, numerics, sampling and limits of a job the daemon stored on 2026-12-16
  // (docs/data/archives/s2_n7500_ends.json, job #0).
  const char* kStored = R"({"compaction": {"friction_deg": 0.01, "friction_deg_start": 27,
      "max_wall_speed_m_s": 0.5, "servo_gain": 0.5, "pressure_tolerance": 0.005,
      "unbalanced_max": 0.01, "bounding_fraction": 0.2},
      "numerics": {"time_step_factor": 0.3, "skin_factor": 0.3, "threads": 1,
      "allow_supercritical_dt": false},
      "sampling": {"strain_interval": 0.002, "compaction_interval_steps": "2000"},
      "limits": {"max_steps": "50000000"}, "num_clumps": 7500,
      "confining_pressure_pa": 400000, "seed": "1"})";
  v1::JobSpec stored;
  ASSERT_TRUE(google::protobuf::util::JsonStringToMessage(kStored, &stored).ok());
  const v1::JobSpec old = WithDefaults(stored);
  EXPECT_EQ(old.compaction().servo_memory(), 0.0);
  EXPECT_FALSE(old.compaction().servo_memory_dead_band());
  EXPECT_EQ(old.compaction().servo_gain(), 0.5);
  EXPECT_EQ(old.compaction().max_wall_speed_m_s(), 0.5);
  EXPECT_EQ(old.compaction().bounding_fraction(), 0.2);
  // The same fields without the resolved markers are a new submission: the new servo.
  stored.mutable_limits()->clear_max_steps();
  EXPECT_EQ(WithDefaults(stored).compaction().servo_memory(), 0.8);
}

struct Case {
  const char* expected;  // substring of the message: field, value and range
  std::function<void(v1::JobSpec&)> mutate;
};

TEST(JobSpecTest, EveryRuleNamesItsFieldValueAndRange) {
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const std::vector<Case> cases = {
      {"num_clumps: 0 is outside [1, 200000]", [](auto& s) { s.set_num_clumps(0); }},
      {"num_clumps: 200001 is outside [1, 200000]", [](auto& s) { s.set_num_clumps(200001); }},
      {"confining_pressure_pa: 0 is outside (0, 100000000]",
       [](auto& s) { s.set_confining_pressure_pa(0); }},
      {"confining_pressure_pa: nan is outside",
       [nan](auto& s) { s.set_confining_pressure_pa(nan); }},
      {"name: 201 characters exceed 200", [](auto& s) { s.set_name(std::string(201, 'x')); }},
      {"compaction.friction_deg: 90 is outside [0, 90)",
       [](auto& s) { s.mutable_compaction()->set_friction_deg(90); }},
      {"compaction.friction_deg: -1 is outside",
       [](auto& s) { s.mutable_compaction()->set_friction_deg(-1); }},
      {"compaction.target_e0: 0.2 is outside (0.3, 1.5)",
       [](auto& s) { s.mutable_compaction()->set_target_e0(0.2); }},
      {"compaction.friction_deg_start: 95 is outside",
       [](auto& s) { s.mutable_compaction()->set_friction_deg_start(95); }},
      {"compaction.max_wall_speed_m_s: 0 is outside (0, 10]",
       [](auto& s) { s.mutable_compaction()->set_max_wall_speed_m_s(0); }},
      {"compaction.servo_gain: 1.5 is outside (0, 1]",
       [](auto& s) { s.mutable_compaction()->set_servo_gain(1.5); }},
      {"compaction.pressure_tolerance: 0 is outside (0, 0.5]",
       [](auto& s) { s.mutable_compaction()->set_pressure_tolerance(0); }},
      {"compaction.unbalanced_max: 2 is outside (0, 1]",
       [](auto& s) { s.mutable_compaction()->set_unbalanced_max(2); }},
      {"compaction.bounding_fraction: 0.5 is outside (0, 0.3]",
       [](auto& s) { s.mutable_compaction()->set_bounding_fraction(0.5); }},
      {"compaction.servo_memory: 1 is outside [0, 1)",
       [](auto& s) { s.mutable_compaction()->set_servo_memory(1.0); }},
      {"compaction.servo_memory: -0.1 is outside [0, 1)",
       [](auto& s) { s.mutable_compaction()->set_servo_memory(-0.1); }},
      {"shear.inertial_number: 0 is outside (0, 0.1]",
       [](auto& s) { s.mutable_shear()->set_inertial_number(0); }},
      {"shear.inertial_number: -0.001 is outside",
       [](auto& s) { s.mutable_shear()->set_inertial_number(-1e-3); }},
      {"shear.stop_strain: 2 is outside (0, 1.5]",
       [](auto& s) { s.mutable_shear()->set_stop_strain(2); }},
      {"shear.critical_strain_max: 0.9 is outside (0, 0.8]",
       [](auto& s) { s.mutable_shear()->set_critical_strain_max(0.9); }},
      {"shear.critical_strain_min: 0.7 is outside [0, 0.7)",
       [](auto& s) {
         s.mutable_shear()->set_critical_strain_max(0.7);
         s.mutable_shear()->set_critical_strain_min(0.7);
       }},
      {"shear.servo_gain: 0 is outside (0, 1]",
       [](auto& s) { s.mutable_shear()->set_servo_gain(0); }},
      {"material.particle_particle.k_n_n_per_m: -5 is outside",
       [](auto& s) { s.mutable_material()->mutable_particle_particle()->set_k_n_n_per_m(-5); }},
      {"material.particle_wall.kt_over_kn: 11 is outside [0, 10]",
       [](auto& s) { s.mutable_material()->mutable_particle_wall()->set_kt_over_kn(11); }},
      {"material.particle_particle.friction_deg_max: 95 is outside [0, 90)",
       [](auto& s) {
         s.mutable_material()->mutable_particle_particle()->set_friction_deg_max(95);
       }},
      {"material.particle_particle.friction_deg_min: 40 exceeds friction_deg_max 30",
       [](auto& s) {
         auto* c = s.mutable_material()->mutable_particle_particle();
         c->set_friction_deg_min(40);
         c->set_friction_deg_max(30);
       }},
      {"material.particle_wall.restitution_min: 0 is outside (0, 1]",
       [](auto& s) { s.mutable_material()->mutable_particle_wall()->set_restitution_min(0); }},
      {"material.particle_particle.restitution_max: 1.2 is outside (0, 1]",
       [](auto& s) {
         s.mutable_material()->mutable_particle_particle()->set_restitution_max(1.2);
       }},
      {"material.particle_particle.restitution_min: 0.9 exceeds restitution_max 0.8",
       [](auto& s) {
         auto* c = s.mutable_material()->mutable_particle_particle();
         c->set_restitution_min(0.9);
         c->set_restitution_max(0.8);
       }},
      {"material.restitution_law: 7 is not a known law",
       [](auto& s) {
         s.mutable_material()->set_restitution_law(static_cast<v1::RestitutionLaw>(7));
       }},
      {"numerics.time_step_factor: 0 is outside (0, 10]",
       [](auto& s) { s.mutable_numerics()->set_time_step_factor(0); }},
      {"numerics.skin_factor: 20 is outside (0, 10]",
       [](auto& s) { s.mutable_numerics()->set_skin_factor(20); }},
      {"numerics.contact_precision: 9 is not a known precision",
       [](auto& s) {
         s.mutable_numerics()->set_contact_precision(static_cast<v1::ContactPrecision>(9));
       }},
      {"numerics.threads: 0 is outside [1, 64]",
       [](auto& s) { s.mutable_numerics()->set_threads(0); }},
      {"sampling.strain_interval: 0 is outside [1e-05, 0.1]",
       [](auto& s) { s.mutable_sampling()->set_strain_interval(0); }},
      {"sampling.compaction_interval_steps: 5 is outside [10, 100000000]",
       [](auto& s) { s.mutable_sampling()->set_compaction_interval_steps(5); }},
      {"limits.wall_time_s: -1 is outside (0, 1000000000]",
       [](auto& s) { s.mutable_limits()->set_wall_time_s(-1); }},
      {"limits.max_steps: 10 is outside [100, 10000000000]",
       [](auto& s) { s.mutable_limits()->set_max_steps(10); }},
  };
  for (const Case& c : cases) {
    v1::JobSpec s;
    c.mutate(s);
    s = WithDefaults(s);
    Status st = ValidateJobSpec(s);
    ASSERT_FALSE(st.ok()) << c.expected;
    EXPECT_EQ(st.code(), StatusCode::kInvalidArgument);
    EXPECT_NE(st.message().find(c.expected), std::string::npos) << "got: " << st.message();
  }
}

TEST(JobSpecTest, AllViolationsAreListedAndNothingRuns) {
  v1::JobSpec s;
  s.set_num_clumps(0);
  s.set_confining_pressure_pa(-1);
  s.mutable_shear()->set_inertial_number(5);
  Status st = ValidateJobSpec(WithDefaults(s));
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("num_clumps"), std::string::npos);
  EXPECT_NE(st.message().find("confining_pressure_pa"), std::string::npos);
  EXPECT_NE(st.message().find("shear.inertial_number"), std::string::npos);
  // The runner refuses it without running: no sample is emitted.
  int samples = 0;
  RunCallbacks cb;
  cb.on_sample = [&](const v1::Sample&) { ++samples; };
  JobOutcome o = RunTriaxialTest(s, cb);
  EXPECT_EQ(o.state, v1::JOB_STATE_FAILED);
  EXPECT_EQ(samples, 0);
  EXPECT_NE(o.message.find("num_clumps"), std::string::npos);
}

}  // namespace
}  // namespace triax::protocol
