// The one JSON convention's reader (proto/triax/v1/json.h): errors name the field, even for
// a number no double can hold, which protobuf's tokenizer refuses without naming it.
#include "triax/v1/json.h"

#include <gtest/gtest.h>

#include "triax/v1/triax.pb.h"

namespace triax::v1 {
namespace {

TEST(JsonTest, AnOverflowingNumberNamesItsField) {
  JobSpec spec;
  EXPECT_EQ(FromJson(R"({"confining_pressure_pa": 1e999})", &spec),
            "confining_pressure_pa: 1e999 is outside the range of a double");
  EXPECT_EQ(FromJson(R"({"seed": 2, "compaction": {"friction_deg": -1E+999}})", &spec),
            "compaction.friction_deg: -1E+999 is outside the range of a double");
  EXPECT_EQ(FromJson(R"({"num_clumps": 1e999})", &spec),
            "num_clumps: 1e999 is outside the range of a double");
  SubmitCampaignRequest req;
  EXPECT_EQ(FromJson(R"({"name": "a\"b{", "base": {"shear": {"inertialNumber": 1e-3}},
                         "axes": [{"field": "seed", "values": [1, 2]},
                                  {"field": "num_clumps", "values": [100, 2e400]}]})",
                     &req),
            "axes[1].values[1]: 2e400 is outside the range of a double");
  // Underflow is a number (0): protobuf takes it.
  EXPECT_EQ(FromJson(R"({"confining_pressure_pa": 1e-999})", &spec), "");
}

TEST(JsonTest, OtherErrorsAreProtobufsOwnAndAGoodDocumentParses) {
  JobSpec spec;
  const std::string wrong = FromJson(R"({"compaction": {"friction_deg": "x"}})", &spec);
  EXPECT_NE(wrong.find("compaction.friction_deg"), std::string::npos) << wrong;
  EXPECT_FALSE(FromJson(R"({"colour": 1})", &spec).empty());  // unknown keys refused
  EXPECT_FALSE(FromJson(R"({"seed": )", &spec).empty());
  ASSERT_EQ(FromJson(R"({"num_clumps": 500, "compaction": {"friction_deg": 10}})", &spec), "");
  EXPECT_EQ(spec.num_clumps(), 500);
  EXPECT_DOUBLE_EQ(spec.compaction().friction_deg(), 10.0);
  std::string path, token;
  EXPECT_FALSE(
      FindOverflowingNumber(R"({"a": [1, 2.5e3, -0.1], "b": {"c": 1e308}})", &path, &token));
}

}  // namespace
}  // namespace triax::v1
