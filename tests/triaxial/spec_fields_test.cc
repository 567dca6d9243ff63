// spec_fields.h: the JobSpec's settable fields by reflection, their one flag rule, values
// parsed by type, pressures with units, the sweep allow-list; and report.h's one CSV writer.
#include "triaxial/spec_fields.h"

#include <gtest/gtest.h>

#include <set>

#include "triax/v1/json.h"
#include "triaxial/campaign.h"
#include "triaxial/report.h"

namespace triax::protocol {
namespace {

TEST(SpecFields, EveryScalarFieldHasOneFlagByTheRuleAndFlagsAreUnique) {
  std::set<std::string> names;
  bool saw_phi = false, saw_threads = false, saw_law = false;
  for (const SpecField& f : SpecFields()) {
    std::string want = f.path;
    for (char& c : want)
      if (c == '.' || c == '_') c = '-';
    EXPECT_EQ(f.flag, want);
    EXPECT_TRUE(names.insert(f.flag).second) << "duplicate flag " << f.flag;
    for (const auto& a : f.aliases) EXPECT_TRUE(names.insert(a).second) << "duplicate " << a;
    EXPECT_EQ(FindSpecField(f.path), &f);
    EXPECT_EQ(FindSpecField("--" + f.flag), &f);
    saw_phi |= f.path == "compaction.friction_deg";
    saw_threads |= f.path == "numerics.threads";
    saw_law |= f.path == "material.restitution_law";
    EXPECT_NE(f.path, "campaign_id");  // the daemon's
  }
  EXPECT_TRUE(saw_phi && saw_threads && saw_law);
  EXPECT_GT(SpecFields().size(), 30u);
  EXPECT_EQ(FindSpecField("clumps")->path, "num_clumps");
  EXPECT_EQ(FindSpecField("--pc")->path, "confining_pressure_pa");
  EXPECT_EQ(FindSpecField("inertial-number")->path, "shear.inertial_number");
  EXPECT_EQ(FindSpecField("no-such"), nullptr);
}

TEST(SpecFields, ValuesAreParsedByTypeAndSetOnTheMessage) {
  v1::JobSpec s;
  ASSERT_TRUE(SetSpecField(&s, "num-clumps", "30").ok());
  ASSERT_TRUE(SetSpecField(&s, "pressure", "0.25kPa").ok());
  ASSERT_TRUE(SetSpecField(&s, "phi-comp", "27").ok());
  ASSERT_TRUE(SetSpecField(&s, "seed", "18446744073709551615").ok());
  ASSERT_TRUE(SetSpecField(&s, "numerics.allow_supercritical_dt", "true").ok());
  ASSERT_TRUE(SetSpecField(&s, "material.restitution_law", "overlap-end").ok());
  ASSERT_TRUE(SetSpecField(&s, "material-effective-mass", "EFFECTIVE_MASS_MEMBER_SPHERE").ok());
  ASSERT_TRUE(SetSpecField(&s, "limits.max_steps", "1000").ok());
  EXPECT_EQ(s.num_clumps(), 30);
  EXPECT_DOUBLE_EQ(s.confining_pressure_pa(), 250.0);
  EXPECT_DOUBLE_EQ(s.compaction().friction_deg(), 27.0);
  EXPECT_EQ(s.seed(), 18446744073709551615ull);
  EXPECT_TRUE(s.numerics().allow_supercritical_dt());
  EXPECT_EQ(s.material().restitution_law(), v1::RESTITUTION_LAW_OVERLAP_END);
  EXPECT_EQ(s.material().effective_mass(), v1::EFFECTIVE_MASS_MEMBER_SPHERE);
  EXPECT_EQ(s.limits().max_steps(), 1000);

  // Bad values name the field and change nothing.
  const std::string before = s.SerializeAsString();
  for (auto [name, value] :
       std::vector<std::pair<std::string, std::string>>{{"num_clumps", "3.5"},
                                                        {"num_clumps", "3000000000"},
                                                        {"seed", "-1"},
                                                        {"shear.stop_strain", "abc"},
                                                        {"confining_pressure_pa", "100kpsi"},
                                                        {"numerics.allow_supercritical_dt", "yes"},
                                                        {"material.restitution_law", "bouncy"}}) {
    Status st = SetSpecField(&s, name, value);
    EXPECT_FALSE(st.ok()) << name << "=" << value;
    EXPECT_NE(st.message().find(FindSpecField(name)->path), std::string::npos) << st.message();
  }
  EXPECT_EQ(s.SerializeAsString(), before);
  // An enum as a campaign axis, by number (SetSpecNumber): a known one is set, another named.
  const SpecField* prec = FindSpecField("numerics.contact_precision");
  ASSERT_NE(prec, nullptr);
  ASSERT_TRUE(SetSpecNumber(&s, *prec, 2).ok());
  EXPECT_EQ(s.numerics().contact_precision(), v1::CONTACT_PRECISION_FLOAT_GEOMETRY);
  EXPECT_EQ(GetSpecNumber(s, *prec), 2.0);
  const std::string set = s.SerializeAsString();
  for (double bad : {3.0, 1.5}) {
    Status e = SetSpecNumber(&s, *prec, bad);
    EXPECT_FALSE(e.ok()) << bad;
    EXPECT_NE(e.message().find("numerics.contact_precision"), std::string::npos) << e.message();
  }
  EXPECT_EQ(s.SerializeAsString(), set);
  Status st = SetSpecField(&s, "shear.inertial_numbr", "1");
  EXPECT_NE(st.message().find("did you mean shear.inertial_number"), std::string::npos)
      << st.message();
}

// Issue 10's sub-item: --set built JSON by pasting the value, so a quote in a name set other
// fields. The value is now a string on the message, whatever it holds.
TEST(SpecFields, AStringValueIsNeverJson) {
  v1::JobSpec s;
  const std::string evil = "a\",\"campaign_id\":\"c-1";
  ASSERT_TRUE(SetSpecField(&s, "name", evil).ok());
  EXPECT_EQ(s.name(), evil);
  EXPECT_EQ(s.campaign_id(), "");
  EXPECT_FALSE(SetSpecField(&s, "campaign_id", "c-1").ok());
}

TEST(SpecFields, PressuresTakeUnitsAndABareNumberIsPaFrom1kPa) {
  EXPECT_DOUBLE_EQ(*ParsePressure("100kPa"), 1e5);
  EXPECT_DOUBLE_EQ(*ParsePressure("0.25kPa"), 250);
  EXPECT_DOUBLE_EQ(*ParsePressure("1e5Pa"), 1e5);
  EXPECT_DOUBLE_EQ(*ParsePressure("0.4MPa"), 4e5);
  EXPECT_DOUBLE_EQ(*ParsePressure("100 kpa"), 1e5);
  EXPECT_DOUBLE_EQ(*ParsePressure("100Pa"), 100);  // written: taken
  EXPECT_DOUBLE_EQ(*ParsePressure("1000"), 1000);  // bare from 1 kPa: Pa
  EXPECT_DOUBLE_EQ(*ParsePressure("1e5"), 1e5);
  EXPECT_DOUBLE_EQ(*ParsePressure("0"), 0);
  // `--pressure 100` meant 100 kPa nine times out of ten: refused with the hint.
  auto bare = ParsePressure("100", "--pressure");
  ASSERT_FALSE(bare.ok());
  EXPECT_NE(bare.status().message().find("--pressure: 100 has no unit"), std::string::npos)
      << bare.status().message();
  EXPECT_NE(bare.status().message().find("write 100kPa, or 100Pa"), std::string::npos);
  EXPECT_FALSE(ParsePressure("999.9").ok());
  EXPECT_FALSE(ParsePressure("-5").ok());
  for (const char* bad : {"", "kPa", "100 psi", "1e5 Pa Pa", "nan", "100kPa5"})
    EXPECT_FALSE(ParsePressure(bad, "--pressure").ok()) << bad;
  EXPECT_NE(ParsePressure("x", "--pressure").status().message().find("--pressure"),
            std::string::npos);
}

TEST(SpecFields, SweepsAreAnAllowListWithTwoCompositeFields) {
  v1::JobSpec s;
  ASSERT_TRUE(SetSweepField(s, "material.restitution", 0.5).ok());
  EXPECT_EQ(s.material().particle_particle().restitution_min(), 0.5);
  EXPECT_EQ(s.material().particle_wall().restitution_max(), 0.5);
  ASSERT_TRUE(SetSweepField(s, "servo_gain", 0.25).ok());
  EXPECT_EQ(s.compaction().servo_gain(), 0.25);
  EXPECT_EQ(s.shear().servo_gain(), 0.25);
  // The compaction's own knobs, for the loose-end study (issue 11): each alone.
  ASSERT_TRUE(SetSweepField(s, "compaction.unbalanced_max", 1e-3).ok());
  EXPECT_EQ(s.compaction().unbalanced_max(), 1e-3);
  ASSERT_TRUE(SetSweepField(s, "compaction.bounding_fraction", 0.1).ok());
  EXPECT_EQ(s.compaction().bounding_fraction(), 0.1);
  ASSERT_TRUE(SetSweepField(s, "compaction.servo_gain", 0.1).ok());
  EXPECT_EQ(s.compaction().servo_gain(), 0.1);
  EXPECT_EQ(s.shear().servo_gain(), 0.25);                            // untouched
  ASSERT_TRUE(SetSweepField(s, "shear-inertial-number", 1e-3).ok());  // the flag spelling
  EXPECT_EQ(s.shear().inertial_number(), 1e-3);
  EXPECT_FALSE(SetSweepField(s, "num_clumps", 10.5).ok());
  Status st = SetSweepField(s, "shear.stop_strain", 0.1);  // a field, but not sweepable
  EXPECT_FALSE(st.ok());
  EXPECT_NE(st.message().find("not sweepable"), std::string::npos);
  for (const auto& f : SweepableFields()) EXPECT_FALSE(SweepTargets(f).empty()) << f;
}

TEST(SampleCsv, ColumnsFromTheDescriptorSeventeenDigitsAndUndefinedEmpty) {
  EXPECT_EQ(SampleCsvHeader(),
            "seq,phase,step,time_s,eps_ax,q_pa,p_pa,eps_v,e,e_wor,rattlers,z,z_m,unbalanced,"
            "sigma_x_pa,sigma_y_pa,sigma_z_pa,p_contact_pa,q_contact_pa,rattler_volume_fraction,"
            "wall_time_s");
  v1::Sample s;
  s.set_seq(7);
  s.set_phase(v1::PHASE_COMPACTION);
  s.set_e(0.1);
  s.set_rattlers(30);
  const std::string row = SampleCsvRow(s);
  EXPECT_EQ(row, "7,PHASE_COMPACTION,0,0,0,0,0,0,0.10000000000000001,,30,0,,0,0,0,0,,,,0");
  s.set_e_wor(0.0);  // defined and zero: printed
  EXPECT_NE(SampleCsvRow(s).find(",0.10000000000000001,0,30,"), std::string::npos);
  // JSON: the same names; the undefined value left out, 64-bit integers as strings.
  s.clear_e_wor();
  const std::string json = v1::ToJson(s);
  EXPECT_EQ(json.find("e_wor"), std::string::npos) << json;
  EXPECT_NE(json.find("\"seq\":\"7\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"phase\":\"PHASE_COMPACTION\""), std::string::npos) << json;
  EXPECT_NE(json.find("\"q_pa\":0"), std::string::npos) << json;
}

// One rule for a file and the flags: an enum value as a flag takes it ("hertz-mindlin" works
// in both; it used to fail in a file), and what protobuf's JSON parser takes but the flags
// and outputs never spell is refused with the fix: a camelCase key (json_name), a trailing
// comma.
TEST(SpecFields, JsonFilesFollowTheFlagsRule) {
  for (const char* spelling :
       {"hertz-mindlin", "HERTZ_MINDLIN", "Hertz_Mindlin", "CONTACT_MODEL_HERTZ_MINDLIN"}) {
    std::string text = std::string(R"({"num_clumps": 30, "seed": "12", "material":
        {"contact_model": ")") +
                       spelling + R"(", "restitution_law": "overlap-end"},
        "campaign_id": "hertz-mindlin"})";
    ASSERT_TRUE(ApplySpecRulesInJson(&text, v1::JobSpec::descriptor()).ok()) << spelling;
    v1::JobSpec file;
    ASSERT_EQ(v1::FromJson(text, &file), "") << text;
    v1::JobSpec flags;
    ASSERT_TRUE(SetSpecField(&flags, "material.contact_model", spelling).ok());
    EXPECT_EQ(file.material().contact_model(), flags.material().contact_model()) << spelling;
    EXPECT_EQ(file.material().contact_model(), v1::CONTACT_MODEL_HERTZ_MINDLIN);
    EXPECT_EQ(file.material().restitution_law(), v1::RESTITUTION_LAW_OVERLAP_END);
    EXPECT_EQ(file.campaign_id(), "hertz-mindlin");  // a string stays as written
    EXPECT_EQ(file.seed(), 12u);
  }
  // camelCase keys: refused, naming the proto name, nested too.
  std::string camel = R"({"numClumps": 30})";
  Status st = ApplySpecRulesInJson(&camel, v1::JobSpec::descriptor());
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("numClumps: not a field name; write num_clumps"), std::string::npos)
      << st.message();
  camel = R"({"base": {"compaction": {"frictionDeg": 5}}})";
  st = ApplySpecRulesInJson(&camel, v1::SubmitCampaignRequest::descriptor());
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("base.compaction.frictionDeg: not a field name; write "
                              "base.compaction.friction_deg"),
            std::string::npos)
      << st.message();
  // Trailing commas, in an object and a list, with the line; not inside a string.
  std::string comma = "{\"num_clumps\": 30,\n \"shear\": {\"stop_strain\": 0.05,}\n}";
  st = ApplySpecRulesInJson(&comma, v1::JobSpec::descriptor());
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("line 2: a trailing comma before '}'"), std::string::npos)
      << st.message();
  comma = R"({"axes": [{"field": "seed", "values": [1, 2,]}]})";
  EXPECT_FALSE(ApplySpecRulesInJson(&comma, v1::SubmitCampaignRequest::descriptor()).ok());
  std::string fine = R"({"name": "a,}", "num_clumps": 30})";
  const std::string before = fine;
  ASSERT_TRUE(ApplySpecRulesInJson(&fine, v1::JobSpec::descriptor()).ok());
  EXPECT_EQ(fine, before);  // nothing to change: the text as written
  // protobuf's parser did take both silently: the reason for the rule.
  v1::JobSpec lax;
  EXPECT_EQ(v1::FromJson(R"({"numClumps": 30})", &lax), "");
}

// A JSON file follows the command line's rule: units in strings, no bare number below 1 kPa,
// in a spec, a campaign's base and a pressure axis's values; the text untouched otherwise.
TEST(SpecFields, PressuresInJsonFilesFollowTheSameRule) {
  std::string spec = R"({"num_clumps": 30, "confining_pressure_pa": "250Pa",
                         "material": {"particle_wall": {"youngsModulusPa": "0.1GPa"}}})";
  Status st = ApplyPressureUnitsInJson(&spec);
  EXPECT_FALSE(st.ok());  // GPa is not a unit here
  spec = R"({"num_clumps": 30, "confining_pressure_pa": "250Pa", "seed": "7"})";
  ASSERT_TRUE(ApplyPressureUnitsInJson(&spec).ok());
  v1::JobSpec s;
  ASSERT_EQ(v1::FromJson(spec, &s), "");
  EXPECT_DOUBLE_EQ(s.confining_pressure_pa(), 250);
  EXPECT_EQ(s.seed(), 7u);
  std::string plain = R"({"confining_pressure_pa": 40000, "seed": 12345678901234567})";
  const std::string before = plain;
  ASSERT_TRUE(ApplyPressureUnitsInJson(&plain).ok());
  EXPECT_EQ(plain, before);  // nothing to convert: left as written, the seed exact
  std::string bare = R"({"base": {"confining_pressure_pa": 100}})";
  st = ApplyPressureUnitsInJson(&bare);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("base.confining_pressure_pa: 100 has no unit"), std::string::npos)
      << st.message();
  std::string axis = R"({"axes": [{"field": "seed", "values": [1, 2]},
                                   {"field": "confining_pressure_pa", "values": ["20kPa", 500]}]})";
  st = ApplyPressureUnitsInJson(&axis);
  ASSERT_FALSE(st.ok());
  EXPECT_NE(st.message().find("axes[1].values[1]: 500 has no unit"), std::string::npos)
      << st.message();
  axis = R"({"axes": [{"field": "pressure", "values": ["20kPa", "0.1MPa"]}]})";
  ASSERT_TRUE(ApplyPressureUnitsInJson(&axis).ok());
  v1::SubmitCampaignRequest req;
  ASSERT_EQ(v1::FromJson(axis, &req), "");
  ASSERT_EQ(req.axes(0).values_size(), 2);
  EXPECT_DOUBLE_EQ(req.axes(0).values(0), 20e3);
  EXPECT_DOUBLE_EQ(req.axes(0).values(1), 1e5);
}

}  // namespace
}  // namespace triax::protocol
