// client/report/table.h: the CLI's tables take their headers from the proto descriptors (a
// column name is spelled once, in the .proto) and their cells by reflection.
#include "client/report/table.h"

#include <gtest/gtest.h>

#include "client/report/print.h"
#include "triax/v1/triax.pb.h"

namespace triax::client {
namespace {

v1::Job AJob() {
  v1::Job j;
  j.set_id("j-0123456789ab");
  j.set_state(v1::JOB_STATE_RUNNING);
  j.mutable_spec()->set_name("a\x1b[31mname");
  j.mutable_spec()->set_num_clumps(7500);
  j.mutable_spec()->set_confining_pressure_pa(40e3);
  j.mutable_spec()->mutable_shear()->set_critical_strain_min(0.6);
  j.mutable_last_sample()->set_phase(v1::PHASE_SHEAR);
  j.set_progress(0.4219);
  j.set_eta_s(185);
  j.set_num_samples(42);
  return j;
}

TEST(TableTest, HeadersAreTheProtoFieldNames) {
  const auto* d = v1::Job::descriptor();
  EXPECT_EQ(ColumnHeader(d, "id"), "id");
  EXPECT_EQ(ColumnHeader(d, "spec.confining_pressure_pa"), "confining_pressure_pa");
  EXPECT_EQ(ColumnHeader(d, "spec.shear.critical_strain_min"), "shear.critical_strain_min");
  EXPECT_EQ(ColumnHeader(d, "last_sample.phase"), "phase");
  EXPECT_EQ(ColumnHeader(d, "result.q_crit_pa"), "q_crit_pa");
  EXPECT_DEATH(ColumnHeader(d, "spec.no_such_field"), "has no field spec.no_such_field");
}

TEST(TableTest, CellsByReflection) {
  const v1::Job j = AJob();
  EXPECT_EQ(ColumnCell(j, {"state"}), "RUNNING");  // the enum's value without JOB_STATE_
  EXPECT_EQ(ColumnCell(j, {"last_sample.phase"}), "SHEAR");
  EXPECT_EQ(ColumnCell(j, {"failure_reason"}), "-");  // UNSPECIFIED
  EXPECT_EQ(ColumnCell(j, {"spec.confining_pressure_pa"}), "40000");
  EXPECT_EQ(ColumnCell(j, {"spec.num_clumps"}), "7500");
  EXPECT_EQ(ColumnCell(j, {"spec.shear.critical_strain_max"}), "-");  // unset optional
  EXPECT_EQ(ColumnCell(j, {"result.e0"}), "-");                       // unset message
  EXPECT_EQ(ColumnCell(j, {"progress", Column::Format::kPercent}), "42.2%");
  EXPECT_EQ(ColumnCell(j, {"eta_s", Column::Format::kDuration}), "3m05s");
  EXPECT_EQ(ColumnCell(j, {"spec.name"}), "a\\x1b[31mname");  // escaped
}

TEST(TableTest, TheTableIsAlignedWithNumbersOnTheRight) {
  v1::Job a = AJob(), b = AJob();
  b.set_id("j-ffffffffffff");
  b.set_state(v1::JOB_STATE_QUEUED);
  b.mutable_spec()->set_num_clumps(30);
  b.mutable_spec()->set_name("b");
  const std::string t = MessageTable(
      v1::Job::descriptor(), {{"id"}, {"state"}, {"spec.num_clumps"}, {"spec.name"}}, {&a, &b});
  EXPECT_EQ(t,
            "id              state    num_clumps  name\n"
            "j-0123456789ab  RUNNING        7500  a\\x1b[31mname\n"
            "j-ffffffffffff  QUEUED           30  b\n");
}

// Issue 30 item 9: the bidirectional controls reorder what follows them on a terminal
// ("job-\u202eboj" shows as "job-job"); they are printed escaped like the C0/C1 controls.
TEST(TableTest, BidiControlsAreEscaped) {
  v1::Job j = AJob();
  j.mutable_spec()->set_name("a\u202e1gpj.exe \u2066x\u2069 \u200f\u061c\u2028 \u00e9\u2014");
  const std::string cell = ColumnCell(j, {"spec.name"});
  EXPECT_EQ(cell, "a\\u202e1gpj.exe \\u2066x\\u2069 \\u200f\\u061c\\u2028 \u00e9\u2014") << cell;
  const std::string t = MessageTable(v1::Job::descriptor(), {{"id"}, {"spec.name"}}, {&j});
  for (const char* raw : {"\u202e", "\u2066", "\u2069", "\u200f", "\u061c", "\u2028"})
    EXPECT_EQ(t.find(raw), std::string::npos) << "a raw bidi control in " << t;
  EXPECT_EQ(Printable("\xe2\x80"), "\xe2\x80");  // a cut sequence is left as it is
}

}  // namespace
}  // namespace triax::client
