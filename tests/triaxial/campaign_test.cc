// Campaign expansion and the study's presets.
#include "triaxial/campaign.h"

#include <gtest/gtest.h>

namespace triax::protocol {
namespace {

TEST(CampaignTest, CrossProductInFixedOrderWithFieldsSet) {
  v1::JobSpec base;
  base.set_num_clumps(300);
  auto jobs = ExpandCampaign(
      base, {{"confining_pressure_pa", {1e3, 2e3}}, {"compaction.friction_deg", {0.01, 10, 27}}});
  ASSERT_TRUE(jobs.ok()) << jobs.status().ToString();
  ASSERT_EQ(jobs->size(), 6u);
  // The last axis varies fastest.
  EXPECT_EQ((*jobs)[0].confining_pressure_pa(), 1e3);
  EXPECT_EQ((*jobs)[0].compaction().friction_deg(), 0.01);
  EXPECT_EQ((*jobs)[2].compaction().friction_deg(), 27);
  EXPECT_EQ((*jobs)[3].confining_pressure_pa(), 2e3);
  for (const auto& j : *jobs) {
    EXPECT_EQ(j.num_clumps(), 300);           // the base is kept
    EXPECT_EQ(j.shear().stop_strain(), 0.8);  // defaults filled
  }
}

TEST(CampaignTest, OneAtATimeStartsWithTheBase) {
  v1::JobSpec base;
  auto jobs = ExpandCampaign(
      base, {{"shear.inertial_number", {1e-3, 1e-2}}, {"numerics.skin_factor", {1.0}}},
      SweepMode::kOneAtATime);
  ASSERT_TRUE(jobs.ok());
  ASSERT_EQ(jobs->size(), 4u);
  EXPECT_EQ((*jobs)[0].shear().inertial_number(), 2e-4);
  EXPECT_EQ((*jobs)[2].shear().inertial_number(), 1e-2);
  EXPECT_EQ((*jobs)[3].numerics().skin_factor(), 1.0);
  EXPECT_EQ((*jobs)[3].shear().inertial_number(), 2e-4);
}

TEST(CampaignTest, OneAtATimeRunsEverySettingAtEverySeed) {
  v1::JobSpec base;
  auto jobs =
      ExpandCampaign(base, {{"numerics.time_step_factor", {0.15, 0.2}}, {"seed", {7, 8, 9}}},
                     SweepMode::kOneAtATime);
  ASSERT_TRUE(jobs.ok()) << jobs.status().ToString();
  ASSERT_EQ(jobs->size(), 9u);  // (base + 2 knob values) x 3 seeds, seed fastest
  const double factors[] = {0.3, 0.3, 0.3, 0.15, 0.15, 0.15, 0.2, 0.2, 0.2};  // base: default
  for (size_t i = 0; i < 9; ++i) {
    EXPECT_EQ((*jobs)[i].numerics().time_step_factor(), factors[i]) << i;
    EXPECT_EQ((*jobs)[i].seed(), 7 + i % 3) << i;
  }
  // The count limit counts the replicates, and a second seed axis is refused by name.
  auto r = ExpandCampaign(base, {{"numerics.time_step_factor", {0.2, 0.3}}, {"seed", {1, 2, 3}}},
                          SweepMode::kOneAtATime, 8);
  EXPECT_EQ(r.status().code(), StatusCode::kResourceExhausted);
  r = ExpandCampaign(base, {{"seed", {1}}, {"seed", {2}}}, SweepMode::kOneAtATime);
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("axes[1].field"), std::string::npos) << r.status().message();
}

TEST(CampaignTest, BadAxesAreRefusedNamingTheFieldAndNothingIsReturned) {
  v1::JobSpec base;
  auto r = ExpandCampaign(base, {{"colour", {1}}});
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kInvalidArgument);
  EXPECT_NE(r.status().message().find("colour"), std::string::npos);
  r = ExpandCampaign(base, {{"confining_pressure_pa", {1e3, -5}}});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("axes[0].values[1]"), std::string::npos)
      << r.status().message();
  EXPECT_NE(r.status().message().find("confining_pressure_pa: -5 is outside"), std::string::npos);
  r = ExpandCampaign(base, {{"num_clumps", {}}});
  EXPECT_FALSE(r.ok());
  r = ExpandCampaign(base, {{"num_clumps", {10.5}}});
  EXPECT_FALSE(r.ok());
  std::vector<double> many(100);
  for (int i = 0; i < 100; ++i) many[i] = 1000.0 + i;
  r = ExpandCampaign(base, {{"num_clumps", many}, {"seed", many}}, SweepMode::kCrossProduct, 5000);
  ASSERT_FALSE(r.ok());
  EXPECT_EQ(r.status().code(), StatusCode::kResourceExhausted);
}

TEST(CampaignTest, RepeatedAxesValuesAndHugeSeedsAreRefused) {
  v1::JobSpec base;
  base.set_num_clumps(20);
  auto r = ExpandCampaign(base, {{"seed", {1, 2}}, {"seed", {3}}});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("axes[1].field: seed is already axes[0]"), std::string::npos)
      << r.status().message();
  r = ExpandCampaign(base, {{"seed", {1, 2, 1}}});
  ASSERT_FALSE(r.ok());
  EXPECT_NE(r.status().message().find("axes[0].values[2]: seed = 1 repeats values[0]"),
            std::string::npos)
      << r.status().message();
  for (double bad : {1e30, 1.8446744073709552e19, -1.0, 0.5}) {
    r = ExpandCampaign(base, {{"seed", {bad}}});
    ASSERT_FALSE(r.ok()) << bad;
    EXPECT_NE(r.status().message().find("seed:"), std::string::npos) << r.status().message();
  }
  r = ExpandCampaign(base, {{"seed", {0, 9007199254740992.0}}});
  ASSERT_TRUE(r.ok()) << r.status().message();
  EXPECT_EQ((*r)[1].seed(), 9007199254740992ull);
}

TEST(PresetTest, StudyPresetsAtFullScale) {
  auto s2 = MakePreset("s2");
  ASSERT_TRUE(s2.ok());
  auto jobs = ExpandCampaign(s2->base, s2->axes, s2->mode);
  ASSERT_TRUE(jobs.ok()) << jobs.status().ToString();
  EXPECT_EQ(jobs->size(), 105u);  // 7 P_c x 15 phi_comp
  EXPECT_EQ((*jobs)[0].num_clumps(), 7500);
  EXPECT_EQ((*jobs)[0].confining_pressure_pa(), 250);
  EXPECT_NEAR((*jobs)[14].compaction().friction_deg(), 27.0, 1e-12);
  EXPECT_NEAR((*jobs)[0].compaction().friction_deg(), 0.01, 1e-12);
  auto s1 = MakePreset("s1");
  ASSERT_TRUE(s1.ok());
  jobs = ExpandCampaign(s1->base, s1->axes, s1->mode);
  ASSERT_TRUE(jobs.ok());
  ASSERT_EQ(jobs->size(), 40u);  // N = 500 .. 20000 step 500
  EXPECT_EQ(jobs->front().num_clumps(), 500);
  EXPECT_EQ(jobs->back().num_clumps(), 20000);
  EXPECT_EQ(jobs->front().compaction().target_e0(), 0.60);
  for (const char* name : {"speed-accuracy", "stability"}) {
    auto p = MakePreset(name);
    ASSERT_TRUE(p.ok()) << name;
    EXPECT_TRUE(ExpandCampaign(p->base, p->axes, p->mode).ok()) << name;
  }
}

// The speed-accuracy preset varies the compaction's servo and the shear's apart (their
// defaults differ: gain 1.0 with the memory servo against 0.5), each alone, at 5 seeds.
TEST(PresetTest, SpeedAccuracyVariesEachServoAlone) {
  auto p = MakePreset("speed-accuracy");
  ASSERT_TRUE(p.ok());
  auto jobs = ExpandCampaign(p->base, p->axes, p->mode);
  ASSERT_TRUE(jobs.ok());
  ASSERT_EQ(jobs->size(), 110u);  // 22 settings x 5 seeds
  EXPECT_NE(p->description.find("110 jobs"), std::string::npos) << p->description;
  int compaction_gain = 0, shear_gain = 0, float_geometry = 0;
  for (const auto& j : *jobs) {
    if (j.numerics().contact_precision() == v1::CONTACT_PRECISION_FLOAT_GEOMETRY) {
      ++float_geometry;
      EXPECT_EQ(j.numerics().time_step_factor(), 0.05);  // alone: at the reference's factor
    }
    const bool c = j.compaction().has_servo_gain() && j.compaction().servo_gain() != 1.0;
    const bool s = j.shear().has_servo_gain() && j.shear().servo_gain() != 0.5;
    EXPECT_FALSE(c && s) << "both servos varied in one job";
    compaction_gain += c;
    shear_gain += s;
  }
  EXPECT_EQ(compaction_gain, 10);  // {0.5, 0.75} x 5 seeds
  EXPECT_EQ(shear_gain, 10);       // {0.25, 1.0} x 5 seeds
  EXPECT_EQ(float_geometry, 5);    // SPEC §6's float-vs-double knob, 5 seeds
}

TEST(PresetTest, ScaledPresetsShrinkAndSaySo) {
  auto s2 = MakePreset("s2", 0.2);
  ASSERT_TRUE(s2.ok());
  auto jobs = ExpandCampaign(s2->base, s2->axes, s2->mode);
  ASSERT_TRUE(jobs.ok());
  EXPECT_EQ(jobs->size(), 21u);  // 7 x 3
  EXPECT_EQ((*jobs)[0].num_clumps(), 1500);
  EXPECT_NEAR((*jobs)[0].shear().inertial_number(), 1e-3, 1e-15);  // 2e-4 / 0.2, under the 2e-3 cap
  EXPECT_NE(s2->description.find("N = 1500"), std::string::npos) << s2->description;
  EXPECT_FALSE(MakePreset("s3").ok());
  EXPECT_FALSE(MakePreset("s2", 0.0).ok());
  EXPECT_FALSE(MakePreset("s2", 2.0).ok());
}

}  // namespace
}  // namespace triax::protocol
