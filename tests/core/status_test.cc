#include "core/status.h"

#include <gtest/gtest.h>

#include "core/rng.h"

namespace triax {
namespace {

TEST(StatusTest, OkAndErrorCarryCodeAndMessage) {
  Status ok;
  EXPECT_TRUE(ok.ok());
  EXPECT_EQ(ok.ToString(), "OK");
  Status bad = Status::InvalidArgument("n: 0 is outside [1, 1000000]");
  EXPECT_FALSE(bad.ok());
  EXPECT_EQ(static_cast<int>(bad.code()), 3);  // canonical number of INVALID_ARGUMENT
  EXPECT_EQ(bad.ToString(), "INVALID_ARGUMENT: n: 0 is outside [1, 1000000]");
}

TEST(StatusTest, FieldViolationsAreDataAndTheMessageTheirText) {
  EXPECT_TRUE(Status::Ok().violations().empty());
  EXPECT_TRUE(Status::InvalidArgument("x: y").violations().empty());  // text only: no parsing
  Status one = Status::InvalidField("seed", "-1 is not a whole number");
  EXPECT_EQ(one.code(), StatusCode::kInvalidArgument);
  EXPECT_EQ(one.message(), "seed: -1 is not a whole number");
  ASSERT_EQ(one.violations().size(), 1u);
  EXPECT_EQ(one.violations()[0], (FieldViolation{"seed", "-1 is not a whole number"}));
  Status two = Status::InvalidFields(
      {{"num_clumps", "0 is outside [1, 200000]"}, {"shear.stop_strain", "2 is outside (0, 1.5]"}});
  EXPECT_EQ(two.message(),
            "num_clumps: 0 is outside [1, 200000]; shear.stop_strain: 2 is outside (0, 1.5]");
  ASSERT_EQ(two.violations().size(), 2u);
  EXPECT_EQ(two.violations()[1].field, "shear.stop_strain");
  Status in = two.WithContext("job 3");
  EXPECT_EQ(in.message(), "job 3: " + two.message());
  EXPECT_EQ(in.violations()[0], (FieldViolation{"num_clumps", "0 is outside [1, 200000] (job 3)"}));
  EXPECT_EQ(two.violations()[0].description, "0 is outside [1, 200000]");  // a copy, not shared
  EXPECT_EQ(Status::NotFound("no").WithContext("job 1").message(), "job 1: no");
  Status copy = two;
  EXPECT_EQ(copy.violations(), two.violations());
}

TEST(ResultTest, HoldsValueOrStatus) {
  Result<int> r = 42;
  ASSERT_TRUE(r.ok());
  EXPECT_EQ(*r, 42);
  Result<int> e = Status::NotFound("job 7");
  EXPECT_FALSE(e.ok());
  EXPECT_EQ(e.status().code(), StatusCode::kNotFound);
}

TEST(RngTest, SameSeedSameSequenceAndStateRoundTrips) {
  Rng a(123), b(123), c(124);
  for (int i = 0; i < 100; ++i) EXPECT_EQ(a.NextU64(), b.NextU64());
  EXPECT_NE(a.NextU64(), c.NextU64());
  auto s = a.state();
  double x = a.Uniform();
  a.set_state(s);
  EXPECT_EQ(a.Uniform(), x);
}

TEST(RngTest, UniformMeanAndRange) {
  // Mean of U(0,1) is 1/2 with sigma 1/sqrt(12 n); 1e5 draws -> sigma 9.1e-4; allow 5 sigma.
  Rng r(7);
  double sum = 0;
  for (int i = 0; i < 100000; ++i) {
    double u = r.Uniform();
    ASSERT_GE(u, 0.0);
    ASSERT_LT(u, 1.0);
    sum += u;
  }
  EXPECT_NEAR(sum / 1e5, 0.5, 5 * 9.1e-4);
}

}  // namespace
}  // namespace triax
