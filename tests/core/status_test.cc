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
